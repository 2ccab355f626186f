"""A model package is entered only through its ``__init__``.

Each model (``stabmap/models/<model>/``) and each numerics package (e.g.
``stabmap/numerics/periodic_orbits/``) keeps its concept modules private to
itself: the rest of ``stabmap`` imports the package and only the names its
``__init__`` lists in ``__all__`` (for a model: its ``Analysis`` objects).
Tests may import the concept modules directly; this checks ``stabmap/`` only.
The sources are parsed with ``ast``, nothing is imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from stabmap.models import ANALYSES

from .test_layers import PACKAGE, _imports, _is_under, _package_name

PACKAGES = sorted(path.parent for path in PACKAGE.glob("*/*/__init__.py"))
SOURCES = sorted(PACKAGE.rglob("*.py"))


def _dotted(directory: Path) -> str:
    return ".".join(directory.relative_to(PACKAGE.parent).parts)


def _exports(directory: Path) -> set[str]:
    """The names in the package's ``__all__`` (a literal list or tuple of strings)."""
    tree = ast.parse((directory / "__init__.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(target, ast.Name) and target.id == "__all__"
                for target in node.targets):
            return {str(element.value) for element in node.value.elts}  # type: ignore[attr-defined]
    raise AssertionError(f"{directory}/__init__.py has no __all__")


def _violations(source: str, own: str) -> list[str]:
    """Imports in ``source`` (a module of package ``own``) that reach into the
    internals of a package other than its own."""
    tree = ast.parse(source)
    bad = []
    for line, name in _imports(tree, own):
        for directory in PACKAGES:
            package = _dotted(directory)
            if _is_under(own, package) or not _is_under(name, package) or name == package:
                continue
            # ``from package import NAME`` appears as package.NAME: NAME must be exported
            rest = name[len(package) + 1:].split(".")[0]
            if rest not in _exports(directory):
                bad.append(f"line {line}: {name}")
    return bad


def test_model_and_numerics_packages_found() -> None:
    names = {directory.name for directory in PACKAGES}
    assert {"beam_thrust", "wing_rock", "spinning_rocket", "periodic_orbits"} <= names


@pytest.mark.parametrize("directory", [d for d in PACKAGES if d.parent.name == "models"],
                         ids=lambda d: d.name)
def test_a_model_package_exports_only_its_analyses(directory: Path) -> None:
    registered = {entry.split(":")[1] for entry in ANALYSES.values()
                  if entry.split(":")[0] == _dotted(directory)}
    assert registered, f"no analysis of {directory.name} is registered through its package"
    assert _exports(directory) == registered


def test_the_registry_names_packages_not_their_modules() -> None:
    for entry in ANALYSES.values():
        module, attribute = entry.split(":")
        assert (PACKAGE.parent / module.replace(".", "/") / "__init__.py").exists(), entry


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_imports_another_packages_internals(path: Path) -> None:
    bad = _violations(path.read_text(), _package_name(path))
    assert not bad, f"{path} imports the internals of a package: {bad}"


def test_the_scan_catches_an_internal_import() -> None:
    """The check can fail: a module outside the packages reaching into them is caught."""
    source = ("from stabmap.models.wing_rock.mts import mts_coefficients\n"
              "from stabmap.models.wing_rock import cubic\n"
              "from stabmap.models.wing_rock import AMPLITUDE\n"
              "import stabmap.numerics.periodic_orbits.shooting\n"
              "from stabmap.numerics.periodic_orbits import find_periodic_orbit\n")
    bad = " ".join(_violations(source, "stabmap.plots"))
    assert "stabmap.models.wing_rock.mts" in bad
    assert "stabmap.models.wing_rock.cubic" in bad
    assert "wing_rock.AMPLITUDE" not in bad
    assert "stabmap.numerics.periodic_orbits.shooting" in bad
    assert "find_periodic_orbit" not in bad
    # inside its own package a module may import its siblings; other packages stay closed
    inside = " ".join(_violations(source, "stabmap.models.wing_rock"))
    assert "wing_rock" not in inside
    assert "stabmap.numerics.periodic_orbits.shooting" in inside

"""One-way layers: models and numerics import no I/O, CLI or engine modules.

``cli -> sweep/store/plots -> models -> numerics``.  The source of every
module under ``stabmap/models`` and ``stabmap/numerics`` is parsed with
``ast`` (nothing is imported or run), so the test also holds for a module
that does not import yet.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "stabmap"
LOWER_LAYERS = ("models", "numerics")
FORBIDDEN = ("h5py", "matplotlib", "typer", "yaml", "rich", "joblib", "stabmap.case",
             "stabmap.sweep", "stabmap.store", "stabmap.cli", "stabmap.plots",
             "stabmap.compare")
# numerics is below models: it must not reach up either
FORBIDDEN_FOR = {"numerics": FORBIDDEN + ("stabmap.models",)}
SOURCES = sorted(path for layer in LOWER_LAYERS for path in (PACKAGE / layer).rglob("*.py"))


def _imports(tree: ast.AST, package: str) -> list[tuple[int, str]]:
    """Every module name imported anywhere in the tree (also inside functions);
    relative imports resolved against ``package``, the module's package."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the module's package
                base = package.split(".")
                base = base[:len(base) - node.level + 1]  # level 1 is the package
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            found.append((node.lineno, name))
            found += [(node.lineno, f"{name}.{alias.name}") for alias in node.names]
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(
                node.func, "id", None)) in ("import_module", "__import__"):
            if node.args and isinstance(node.args[0], ast.Constant):
                found.append((node.lineno, str(node.args[0].value)))
    return found


def _package_name(path: Path) -> str:
    """The package a module's relative imports start from."""
    return ".".join(path.relative_to(PACKAGE.parent).parent.parts)


def _is_under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def test_sources_found() -> None:
    assert any(path.parent.name == "models" for path in SOURCES)
    assert any(path.parent.name == "numerics" for path in SOURCES)
    # the concept modules inside the model and numerics packages are scanned too
    for package in ("wing_rock", "beam_thrust", "spinning_rocket", "periodic_orbits"):
        assert sum(path.parent.name == package for path in SOURCES) > 2, package


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_no_upward_or_io_imports(path: Path) -> None:
    layer = path.relative_to(PACKAGE).parts[0]
    forbidden = FORBIDDEN_FOR.get(layer, FORBIDDEN)
    tree = ast.parse(path.read_text(), filename=str(path))
    bad = [f"line {line}: {name}" for line, name in _imports(tree, _package_name(path))
           if any(_is_under(name, prefix) for prefix in forbidden)]
    assert not bad, f"{path} imports from a higher layer or I/O: {bad}"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_no_files_or_environment(path: Path) -> None:
    """Models and numerics never read files or the environment."""
    tree = ast.parse(path.read_text(), filename=str(path))
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id == "open":
            bad.append(f"line {node.lineno}: open()")
        if isinstance(node, ast.Attribute) and node.attr in (
                "environ", "getenv", "read_text", "read_bytes", "loadtxt", "genfromtxt"):
            bad.append(f"line {node.lineno}: .{node.attr}")
    assert not bad, f"{path.name} reads files or the environment: {bad}"


def test_the_scan_catches_what_it_forbids() -> None:
    """The checks above can fail: a module written to break them is caught."""
    source = ("import h5py\nfrom ..case import load_case\nfrom stabmap.sweep import engine\n"
              "def f():\n    import matplotlib.pyplot as plt\n"
              "    importlib.import_module('typer')\n")
    names = [name for _, name in _imports(ast.parse(source), "stabmap.models")]
    for prefix in ("h5py", "stabmap.case", "stabmap.sweep", "matplotlib", "typer"):
        assert any(_is_under(name, prefix) for name in names), prefix


# Above the engine: the CLI runs sweeps only through the Python API, the API
# knows nothing of the command line, and the executors nothing of either.
UPPER_FORBIDDEN = {
    "cli.py": ("stabmap.sweep", "joblib", "distributed", "dask"),
    # the console entry point's fast path: typer only through stabmap.cli
    "cli_run.py": ("typer", "click", "stabmap.sweep", "joblib", "distributed", "dask"),
    "api.py": ("stabmap.cli", "typer", "rich"),
    "sweep/backends.py": ("stabmap.cli", "stabmap.api", "typer", "h5py", "matplotlib"),
}


@pytest.mark.parametrize("name", sorted(UPPER_FORBIDDEN))
def test_cli_over_api_over_sweep(name: str) -> None:
    path = PACKAGE / name
    tree = ast.parse(path.read_text(), filename=str(path))
    bad = [f"line {line}: {imported}" for line, imported in
           _imports(tree, _package_name(path))
           if any(_is_under(imported, prefix) for prefix in UPPER_FORBIDDEN[name])]
    assert not bad, f"{name} imports across the layers: {bad}"


def test_core_install_needs_no_dask() -> None:
    """dask/distributed are an optional extra: no module imports them at import time."""
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in tree.body:  # module level only; imports inside functions are lazy
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""])
                bad += [f"{path.name}:{node.lineno}: {n}" for n in names
                        if _is_under(n, "distributed") or _is_under(n, "dask")]
    assert not bad, bad

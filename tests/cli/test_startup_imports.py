"""A plain run imports only what it uses (start-up time, docs/performance.md).

Start-up is paid by every ``stabmap run``: on the 12,000-point Floquet chart
it was a third of the whole run.  Plotting, the worker-process pool, the
Python API's xarray and the dask backend are imported where they are used,
never by a pulsating ``--no-plot`` run; through the console entry point
(``stabmap``, :func:`stabmap.cli_run.main`) not typer either, nor pydantic's
plugin loader.  The run is a subprocess, so that nothing this test session
imported counts.
"""

from __future__ import annotations

import functools
import json
import subprocess
import sys
from pathlib import Path

import pytest

CASE = """\
model: beam-thrust
analysis: pulsating
parameters: {modes: 2, control_gain: 1.0, sensor_station: 0.5, thrust_ratio: 0.1,
             longitudinal_frequency: 100.0}
sweep:
  thrust: {start: 0.5, stop: 26.5, num: 4}
  forcing_frequency: {start: 0.05, stop: 7.0, num: 6}
solver: {method: floquet}
"""

# What a --no-plot run of a Floquet chart must not load (each costs tens of
# milliseconds to a second of start-up).
NOT_IMPORTED = ("matplotlib", "joblib", "xarray", "h5netcdf", "pandas", "dask",
                "distributed", "rich", "scipy", "numba", "numpy.ma",
                # 17-24 ms: the once-per-process kernel checks use sines instead
                "numpy.random",
                "stabmap.models.beam_thrust.constant", "stabmap.models.beam_thrust.critical",
                # a structure's finite elements (15 ms) and Hill's method: other cases'
                "stabmap.models.structure", "stabmap.numerics.beam_elements",
                "stabmap.numerics.hill")

# ... and what the console entry point's fast path does without: typer (and
# its click) 50-80 ms, importlib.metadata 17-26 ms (pydantic's plugin loader),
# zipfile 2-5 ms (the checkpoint's chunks are built by stabmap.sweep.archive;
# importlib.metadata would import it)
NOT_IMPORTED_BY_CONSOLE = NOT_IMPORTED + ("typer", "click", "importlib.metadata", "zipfile")

# The 12,000-point chart's thrust rows at 20 frequencies: its edge search runs
# the golden-section lane at the Mettler loci (models/beam_thrust/edges.py,
# _golden_receive), which the small chart above never reaches.
LOCI_CASE = CASE.replace("thrust: {start: 0.5, stop: 26.5, num: 4}",
                         "thrust: {start: 0.5, stop: 26.5, num: 60}").replace(
    "forcing_frequency: {start: 0.05, stop: 7.0, num: 6}",
    "forcing_frequency: {start: 0.05, stop: 7.0, num: 20}").replace(
    "solver: {method: floquet}", "solver: {method: floquet, edge_tolerance: 1.0e-8}")

# The modules are listed by an atexit handler: a finished console run ends
# with os._exit after its handlers (cli_run.exit_without_teardown).
RUN = """\
import atexit, json, sys
atexit.register(lambda: print(json.dumps({"modules": sorted(sys.modules)}), flush=True))
if sys.argv[1] == "console":
    from stabmap.cli_run import main
    sys.argv[1:2] = []
    main()
else:
    from stabmap.cli import app
    app(sys.argv[2:])
"""


@functools.cache
def _imported_by_numpy() -> frozenset[str]:
    """What ``import numpy`` loads by itself in this interpreter: numpy 1.26 imports
    numpy.ma and numpy.random there (numpy 2 on first use), which no run can avoid."""
    done = subprocess.run([sys.executable, "-c", "import json, sys, numpy\n"
                           "print(json.dumps(sorted(sys.modules)))"],
                          capture_output=True, text=True, check=True)
    return frozenset(json.loads(done.stdout.splitlines()[-1]))


def _imported(tmp_path: Path, case_text: str, route: str, jobs: str,
              forbidden: tuple[str, ...]) -> list[str]:
    """What of ``forbidden`` a ``--no-plot --quiet`` run of ``case_text`` imported
    (beyond what ``import numpy`` itself imports)."""
    case = tmp_path / "chart.yaml"
    case.write_text(case_text)
    done = subprocess.run([sys.executable, "-c", RUN, route, "run", str(case), "-o",
                           str(tmp_path / "chart.h5"), "--jobs", jobs, "--no-plot",
                           "--quiet"], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode in (0, 3), done.stderr
    report = json.loads(done.stdout.splitlines()[-1])
    modules = set(report["modules"]) - _imported_by_numpy()
    return [name for name in forbidden
            if any(m == name or m.startswith(name + ".") for m in modules)]


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_pulsating_no_plot_run_imports_no_plotting_pool_or_api(tmp_path: Path,
                                                               jobs: str) -> None:
    loaded = _imported(tmp_path, CASE, "typer", jobs, NOT_IMPORTED)
    assert not loaded, f"a pulsating --no-plot run imported {loaded}"


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_console_run_imports_no_typer_nor_pydantic_plugin_loader(tmp_path: Path,
                                                                 jobs: str) -> None:
    loaded = _imported(tmp_path, CASE, "console", jobs, NOT_IMPORTED_BY_CONSOLE)
    assert not loaded, f"a pulsating --no-plot run of `stabmap` imported {loaded}"


def test_chart_reaching_the_loci_search_imports_no_masked_arrays(tmp_path: Path) -> None:
    loaded = _imported(tmp_path, LOCI_CASE, "console", "2", NOT_IMPORTED_BY_CONSOLE)
    assert not loaded, f"a pulsating --no-plot run reaching the loci search imported {loaded}"


def test_chart_reaching_the_loci_search_imports_nothing_else(tmp_path: Path) -> None:
    forbidden = tuple(name for name in NOT_IMPORTED_BY_CONSOLE if name != "numpy.ma")
    loaded = _imported(tmp_path, LOCI_CASE, "console", "2", forbidden)
    assert not loaded, f"a pulsating --no-plot run reaching the loci search imported {loaded}"


def test_collector_is_on_again_after_import_and_after_a_run(tmp_path: Path) -> None:
    """The CLI pauses garbage collection while it imports (start-up) and freezes
    what it imported; a program that imports it, or runs it in-process, gets
    the collector back on."""
    import gc

    from typer.testing import CliRunner

    from stabmap.cli import app

    assert gc.isenabled()
    case = tmp_path / "chart.yaml"
    case.write_text(CASE)
    done = CliRunner().invoke(app, ["run", str(case), "-o", str(tmp_path / "chart.h5"),
                                    "--no-plot", "--quiet"])
    assert done.exit_code in (0, 3), done.output
    assert gc.isenabled()
    done = CliRunner().invoke(app, ["run", str(tmp_path / "missing.yaml")])
    assert done.exit_code == 2
    assert gc.isenabled()


PLUGINS = """\
import os, sys
os.environ.pop("PYDANTIC_DISABLE_PLUGINS", None)
from stabmap.cli_run import without_pydantic_plugins
without_pydantic_plugins()
import pydantic
from pydantic.plugin import _schema_validator
class Off(pydantic.BaseModel):
    x: int
assert Off(x=1).x == 1 and "importlib.metadata" not in sys.modules
os.environ["PYDANTIC_DISABLE_PLUGINS"] = ""  # plugins on again: the real loader
class On(pydantic.BaseModel):
    y: int
assert On(y=2).y == 2 and "importlib.metadata" in sys.modules
loader = sys.modules["pydantic.plugin._loader"]
assert loader.__file__.endswith("_loader.py") and list(loader.get_plugins()) == []
print("ok")
"""


def test_pydantic_plugin_loader_stand_in_hands_over_when_plugins_are_on() -> None:
    """With plugins off no loader (importlib.metadata) is imported; a program
    that turns them on later gets pydantic's own loader."""
    done = subprocess.run([sys.executable, "-c", PLUGINS], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr

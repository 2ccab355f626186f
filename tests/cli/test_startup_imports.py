"""A plain run imports only what it uses (start-up time, docs/performance.md).

Start-up is paid by every ``stabmap run``: on the 12,000-point Floquet chart
it was a third of the whole run.  Plotting, the worker-process pool, the
Python API's xarray and the dask backend are imported where they are used,
never by a pulsating ``--no-plot`` run.  The run is a subprocess, so that
nothing this test session imported counts.
"""

from __future__ import annotations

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
                "stabmap.models.beam_thrust.constant", "stabmap.models.beam_thrust.critical")

RUN = """\
import json, sys
from stabmap.cli import app
try:
    app(sys.argv[1:])
except SystemExit as exit:
    code = exit.code
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_pulsating_no_plot_run_imports_no_plotting_pool_or_api(tmp_path: Path,
                                                               jobs: str) -> None:
    case = tmp_path / "chart.yaml"
    case.write_text(CASE)
    done = subprocess.run([sys.executable, "-c", RUN, "run", str(case), "-o",
                           str(tmp_path / "chart.h5"), "--jobs", jobs, "--no-plot",
                           "--quiet"], capture_output=True, text=True, cwd=tmp_path,
                          check=True)
    report = json.loads(done.stdout.splitlines()[-1])
    assert report["code"] in (0, 3), done.stderr
    modules = set(report["modules"])
    loaded = [name for name in NOT_IMPORTED
              if any(m == name or m.startswith(name + ".") for m in modules)]
    assert not loaded, f"a pulsating --no-plot run imported {loaded}"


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

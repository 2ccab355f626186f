"""One small real result per model x analysis, run once per session.

The cases are in ``tests/files/cases/``: one per model and analysis, a few
seconds each, and the SI variants of a ``structure`` case (``*_structure``).
The file-format tests (CF rules, the CF checker, the parts of a file and
their ``to_dataframe``) read these outputs.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from stabmap.cli import app

CASES = Path(__file__).parent / "cases"
CASE_NAMES = sorted(path.stem for path in CASES.glob("*.yaml"))
# a result with points recorded as failed is still a whole file (exit 3)
WRITTEN = (0, 3)


@pytest.fixture(scope="session")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Each case's HDF5 result, by case name."""
    work = tmp_path_factory.mktemp("files")
    paths = {}
    for name in CASE_NAMES:
        target = work / f"{name}.h5"
        outcome = CliRunner().invoke(app, ["run", str(CASES / f"{name}.yaml"), "-o",
                                           str(target), "--no-plot", "--quiet",
                                           "--jobs", "1"])
        assert outcome.exit_code in WRITTEN, outcome.output
        paths[name] = target
    return paths

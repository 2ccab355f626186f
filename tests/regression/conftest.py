"""One fresh default-chunk run per regression case, shared by the tests here.

The stored maps in ``reference/`` were written on some machine; the tests
compare a run made *here* with them at a tolerance (``test_regression.py``),
and compare runs made here with each other at zero tolerance
(``test_chunk_independence.py``).  Computing the default run once serves both.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from stabmap.case import load_case
from stabmap.result import Result
from stabmap.store import read_result, write_result
from stabmap.sweep.engine import Engine

HERE = Path(__file__).parent
CASES = sorted((HERE / "cases").glob("*.yaml"))


def run_case(case_file: Path, work: Path, chunk_size: int | None = None) -> Result:
    """Run one regression case in ``work`` (jobs=1) and read the file back."""
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(work)
        case = load_case(case_file)
        output = work / f"{case_file.stem}-{chunk_size or 'default'}.h5"
        engine = Engine(case, jobs=1, chunk_size=chunk_size)
        write_result(engine.run(output), output)
    return read_result(output)


@pytest.fixture(scope="session")
def fresh_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Result]:
    """Cache of default-chunk runs made on this machine, filled on demand."""
    return _FreshRuns(tmp_path_factory.mktemp("regression"))


class _FreshRuns(dict):  # type: ignore[type-arg]
    def __init__(self, work: Path) -> None:
        super().__init__()
        self.work = work

    def __missing__(self, stem: str) -> Result:
        self[stem] = run_case(HERE / "cases" / f"{stem}.yaml", self.work)
        return self[stem]

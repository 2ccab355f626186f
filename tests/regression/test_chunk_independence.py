"""Every regression case comes out bit for bit the same with another chunking.

The sweep promises results independent of --jobs and chunk size on one
machine; that holds only if each model's batched arithmetic is pointwise (no
sum, norm or shared step size across the points of a batch).  This runs each
regression case with 7-point chunks and compares it at zero tolerance with
the default-chunk run made in the same session on the same machine — never
with the stored reference, which was written on another machine
(``test_regression.py`` compares with that at a tolerance).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from stabmap.compare import compare_results
from stabmap.result import Result

from .conftest import CASES, run_case


@pytest.mark.parametrize("case_file", CASES, ids=[case.stem for case in CASES])
def test_other_chunking_gives_identical_map(case_file: Path, tmp_path: Path,
                                            fresh_runs: dict[str, Result]) -> None:
    rechunked = run_case(case_file, tmp_path, chunk_size=7)
    report = compare_results(rechunked, fresh_runs[case_file.stem], 0.0, 0.0)
    assert report.equal, report.text()

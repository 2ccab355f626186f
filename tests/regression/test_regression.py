"""Recompute every stored reference map and compare it with the stored file.

Each ``tests/regression/cases/<name>.yaml`` has a reference
``tests/regression/reference/<name>.h5`` made by ``make update-reference``.
A difference means the numbers changed: either a regression, or an intended
change whose commit must say why the reference was regenerated.

The references were written on another machine (another CPU, another BLAS
kernel), so the comparison is never at zero tolerance; what is bitwise on one
machine is held by ``test_chunk_independence.py`` against a run made here.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from stabmap.compare import compare_results
from stabmap.result import Result
from stabmap.store import read_result

from .conftest import CASES, HERE

# Why 1e-9 relative / 1e-12 absolute is the right width for a map written on
# another machine:
# - eigenvalues of the small (<= 10 x 10) matrices here and Floquet multipliers
#   differ between BLAS kernels (FMA or not, SIMD width, summation order) at
#   ~1e-13 relative (measured: 5.3e-14 in omega_sq_real, 1.5e-16 in z_error
#   between Intel/Haswell-FMA and AMD/Prescott runs);
# - located edges stop at the case's bracket tolerance, chosen 1e-11 in the
#   pulsating case, so rounding can move an edge by <= 2e-11, not by 1e-9
#   (measured across kernels: 4.6e-12 in unstable_hi); the spinning-rocket
#   edges are Brent roots of a smooth indicator located to 1e-12;
# - the wing-rock simulation runs DOP853 at rtol 1e-8 on a *stable* limit
#   cycle: round-off differences of 1e-16 in the right-hand side stay at the
#   1e-15 level in the measured amplitudes (measured: 5.5e-15), far below the
#   integrator's own error, which is the same on every machine because the
#   step sequence is;
# while any change of model, solver setting or algorithm moves these values
# by orders of magnitude more than 1e-9.  Integer variables (status, stable,
# region and instability types) must agree exactly.
RTOL, ATOL = 1e-9, 1e-12


def test_every_case_has_a_reference() -> None:
    missing = [case.stem for case in CASES
               if not (HERE / "reference" / f"{case.stem}.h5").is_file()]
    assert not missing, f"run `make update-reference` for: {missing}"


@pytest.mark.parametrize("case_file", CASES, ids=[case.stem for case in CASES])
def test_reference_map_reproduces(case_file: Path, fresh_runs: dict[str, Result]) -> None:
    reference = HERE / "reference" / f"{case_file.stem}.h5"
    if not reference.is_file():
        pytest.fail(f"no reference for {case_file.stem}; run `make update-reference`")
    report = compare_results(fresh_runs[case_file.stem], read_result(reference), RTOL, ATOL)
    assert report.equal, report.text()

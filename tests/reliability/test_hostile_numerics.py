"""Hostile numerics: extreme values, descending axes, failed integrations.

Each case is one the hostile test of issue 10 found giving a wrong number
with status 0, a finalize that raises, or a refusal that came after the work.
Results on odd axes are compared with a fresh run of the same grid on the
ordinary (ascending) axis in the same test, so no stored number is involved.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from stabmap.case import load_case
from stabmap.models.base import STATUS_NOT_CONVERGED, STATUS_OK
from stabmap.sweep.engine import Engine, SweepResult


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # outputs must lie inside the working directory


def run_case(tmp_path: Path, case: dict[str, Any], name: str = "case") -> SweepResult:
    """Run ``case`` (a case-file mapping) in-process, one job."""
    case = {**case, "output": {"file": f"{name}.h5", "figure": f"{name}.png"}}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(case))
    loaded = load_case(path)
    return Engine(loaded, jobs=1).run(tmp_path / f"{name}.h5")


def pulsating(thrust: list[float], forcing: list[float], **solver: Any) -> dict[str, Any]:
    return {
        "model": "beam-thrust", "analysis": "pulsating",
        "parameters": {"modes": 2, "control_gain": 1.0, "sensor_station": 0.5,
                       "thrust_ratio": 0.1, "longitudinal_frequency": 100.0},
        "sweep": {"thrust": {"values": thrust}, "forcing_frequency": {"values": forcing}},
        "solver": solver,
    }


# --------------------------------------------------------------------------
# 1. the Floquet step count and the Hill matrix have a budget
# --------------------------------------------------------------------------

@pytest.mark.parametrize(("thrust", "forcing"), [
    (1.0e40, 1.0), (1.0e38, 1.0), (10.0, 1.0e-19),   # used to wrap past 2^63: status 0
    (1.0e10, 1.0), (10.0, 1.0e-4), (10.0, 1.0e-17),  # used to take 17 s to minutes
])
@pytest.mark.parametrize("method", ["floquet", "hill"])
def test_pulsating_point_over_budget_is_not_converged_quickly(
        tmp_path: Path, thrust: float, forcing: float, method: str) -> None:
    start = time.process_time()
    result = run_case(tmp_path, pulsating([thrust], [forcing], method=method))
    elapsed = time.process_time() - start
    status = result.variables["status"].ravel()
    assert status.tolist() == [STATUS_NOT_CONVERGED]
    assert result.variables["stable"].ravel().tolist() == [0]
    assert np.isnan(result.variables["max_multiplier"]).all()
    # CPU time, not wall clock: refused points cost no integration at all
    # (the whole case, including loading, takes well under a second alone)
    assert elapsed < 10.0


def test_half_period_steps_never_wrap_around() -> None:
    from stabmap.numerics.floquet import half_period_steps
    steps = half_period_steps(np.array([2.0 * np.pi, 1e30, np.inf, np.nan]),
                              np.array([1.0, 1e300, 1.0, 1.0]), 1.5, 8, limit=1000)
    assert steps[0] == 8
    assert (steps[1:] == 1002).all()


def test_hill_harmonics_never_wrap_around() -> None:
    from stabmap.numerics.hill import hill_harmonics
    mean = np.array([np.eye(2), 1e300 * np.eye(2)])
    orders = hill_harmonics(mean, np.array([1e-300, 1.0]), 8, limit=500)
    assert (orders == 501).all()


def test_pulsating_budget_is_a_solver_option(tmp_path: Path) -> None:
    # the same point: inside the default budget it is computed, refused under a small one
    ok = run_case(tmp_path, pulsating([20.0], [0.2]), "ok")
    assert ok.variables["status"].ravel().tolist() == [STATUS_OK]
    tight = run_case(tmp_path, pulsating([20.0], [0.2], max_steps=16, refinements=0), "tight")
    assert tight.variables["status"].ravel().tolist() == [STATUS_NOT_CONVERGED]
    hill = run_case(tmp_path, pulsating([20.0], [0.2], method="hill", max_matrix_size=16),
                    "hill")
    assert hill.variables["status"].ravel().tolist() == [STATUS_NOT_CONVERGED]

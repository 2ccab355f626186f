"""Hostile numerics: extreme values, descending axes, failed integrations.

Each case is one the hostile test of issue 10 found giving a wrong number
with status 0, a finalize that raises, or a refusal that came after the work.
Results on odd axes are compared with a fresh run of the same grid on the
ordinary (ascending) axis in the same test, so no stored number is involved.
"""

from __future__ import annotations

import time
import warnings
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


# --------------------------------------------------------------------------
# 3. a failed integration is never status 0
# --------------------------------------------------------------------------

@pytest.mark.parametrize("inertia", [1.0, 0.01])
def test_wing_rock_response_failed_integration_is_not_ok(tmp_path: Path, inertia: float) -> None:
    result = run_case(tmp_path, {
        "model": "wing-rock", "analysis": "response",
        "parameters": {"Ixx": inertia},
        "sweep": {"alpha0_deg": {"values": [25.0, 31.0]}},
        "solver": {"duration": 5.0, "samples": 51},
    })
    status = result.variables["status"]
    roll = result.variables["roll_deg"]
    # the integrator stopped (step underflow) and left NaN after that time
    assert np.isnan(roll).any()
    for point in range(status.size):
        if np.isnan(roll[point]).any() or np.isnan(result.variables["pitch_deg"][point]).any():
            assert status[point] != STATUS_OK, (point, status)



def test_wing_rock_amplitude_failed_simulation_is_not_ok(tmp_path: Path) -> None:
    result = run_case(tmp_path, {
        "model": "wing-rock", "analysis": "amplitude",
        "parameters": {"Ixx": 1.0},
        "sweep": {"alpha0_deg": {"values": [25.0, 31.0]}},
        "solver": {"simulation": {"segment": 5.0, "max_duration": 10.0}},
    })
    status = result.variables["status"]
    simulated = result.variables["amplitude_simulated_deg"]
    assert np.isnan(simulated).any()
    assert (status[np.isnan(simulated)] == STATUS_NOT_CONVERGED).all(), status


# --------------------------------------------------------------------------
# 4. finalize never raises on valid input; a closed form that cannot be
#    evaluated is NaN with its reason
# --------------------------------------------------------------------------

def rocket(parameters: dict[str, Any], spin: dict[str, Any] | None = None,
           speed: dict[str, Any] | None = None) -> dict[str, Any]:
    return {
        "model": "spinning-rocket", "analysis": "boundary",
        "parameters": parameters,
        "sweep": {"spin": spin or {"start": 0.0, "stop": 1.5, "num": 7},
                  "speed": speed or {"start": 0.0, "stop": 4.0, "num": 9}},
    }


@pytest.mark.parametrize("parameters", [
    {"Cm_sum": 0.0}, {"mu": 1.0e160}, {"mu": 1.0e-300}, {"Cm_sum": 1.0e-300},
    {"Cm_sum": 1.0e300}, {"CL_sum": 0.0, "Cm_d_sum": 0.0}, {"magnus_moment": 1.0e300},
])
def test_spinning_rocket_closed_forms_never_raise(tmp_path: Path,
                                                  parameters: dict[str, Any]) -> None:
    result = run_case(tmp_path, rocket(parameters))
    for name, value in result.variables.items():
        assert np.asarray(value).size, name
    reasons = str(result.attributes.get("closed_form_failures", ""))
    if "Cm_sum" in parameters and parameters["Cm_sum"] == 0.0:
        # Eq. (29) divides by sum Cm: not evaluable, NaN with its reason
        assert np.isnan(result.attributes["divergence_speed_eq29"])
        assert "divergence_speed_eq29: ZeroDivisionError" in reasons
    # the grid itself is untouched by what the closed forms could not do
    assert result.variables["status"].size == 7 * 9


# --------------------------------------------------------------------------
# 2. a descending axis gives the result of the ascending one
# --------------------------------------------------------------------------

# Same code on the same machine, but the points fall into other chunks, and
# LAPACK may order a batch's sums differently (eigenvalues of these small
# matrices move by ~1e-13); the finalize bisection stops within its
# tolerance of the edge either way.  1e-9 relative is far below any wrong
# edge the descending axes gave (4.0 instead of 2.85).
RTOL, ATOL = 1e-9, 1e-9


def reverse(axis: dict[str, Any]) -> dict[str, Any]:
    """The same samples in the opposite order."""
    if "values" in axis:
        return {"values": list(reversed(axis["values"]))}
    return {**axis, "start": axis["stop"], "stop": axis["start"]}


def assert_same_as_ascending(ascending: SweepResult, descending: SweepResult,
                             reversed_axes: set[str]) -> None:
    axes = list(ascending.case.axes)
    assert set(ascending.variables) == set(descending.variables)
    for name, value in ascending.variables.items():
        description = ascending.descriptions.get(name)  # status has none: a grid variable
        dims = (tuple(axes) if description is None
                else tuple(axes) + tuple(description.dims) if description.grid
                else tuple(description.dims))
        expected = np.asarray(value)
        for axis in reversed_axes:
            if axis in dims:
                expected = np.flip(expected, axis=dims.index(axis))
        actual = np.asarray(descending.variables[name])
        assert actual.shape == expected.shape, name
        if expected.dtype.kind == "f":
            np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=ATOL, err_msg=name)
        else:
            np.testing.assert_array_equal(actual, expected, err_msg=name)
    for key, value in ascending.attributes.items():
        if isinstance(value, float):
            np.testing.assert_allclose(descending.attributes[key], value, rtol=RTOL, atol=ATOL,
                                       err_msg=key)


def compare_reversed(tmp_path: Path, case: dict[str, Any], axes: set[str]) -> SweepResult:
    ascending = run_case(tmp_path, case, "ascending")
    flipped = {**case, "sweep": {name: reverse(spec) if name in axes else spec
                                 for name, spec in case["sweep"].items()}}
    descending = run_case(tmp_path, flipped, "descending")
    assert_same_as_ascending(ascending, descending, axes)
    return descending


@pytest.mark.parametrize("axes", [{"spin", "speed"}, {"spin"}, {"speed"}])
def test_spinning_rocket_descending_axes(tmp_path: Path, axes: set[str]) -> None:
    case = rocket({}, spin={"start": 0.0, "stop": 1.5, "num": 31},
                  speed={"start": 0.0, "stop": 4.0, "num": 41})
    result = compare_reversed(tmp_path, case, axes)
    critical = result.variables["critical_speed"]
    spin = result.case.axes["spin"]
    # the numbers: at spin 0 the critical speed is 2.84930, not 4.0
    assert critical[np.argmin(np.abs(spin))] == pytest.approx(2.84930, abs=1e-4)
    lo, hi = result.variables["unstable_lo"], result.variables["unstable_hi"]
    assert not (lo > hi).any()


def test_beam_thrust_constant_descending_thrust(tmp_path: Path) -> None:
    case = {"model": "beam-thrust", "analysis": "constant",
            "parameters": {"modes": 2, "control_gain": 1.0, "sensor_station": 0.5},
            "sweep": {"thrust": {"start": 0.0, "stop": 30.0, "num": 61}}}
    result = compare_reversed(tmp_path, case, {"thrust"})
    assert np.isfinite(np.asarray(result.variables["critical_thrust"])).all()


def test_beam_thrust_constant_descending_values_list_and_log_axis(tmp_path: Path) -> None:
    case = {"model": "beam-thrust", "analysis": "constant",
            "parameters": {"modes": 2, "sensor_station": 0.5},
            "sweep": {"thrust": {"values": [0.5, 2.0, 5.0, 9.0, 14.0, 20.0, 27.0]},
                      "control_gain": {"start": 0.1, "stop": 10.0, "num": 5,
                                       "spacing": "log"}}}
    compare_reversed(tmp_path, case, {"thrust", "control_gain"})


def test_beam_thrust_pulsating_descending_axes(tmp_path: Path) -> None:
    case = pulsating([2.0, 6.0, 10.0], [float(v) for v in np.linspace(0.3, 3.0, 28)])
    compare_reversed(tmp_path, case, {"thrust", "forcing_frequency"})


def test_wing_rock_amplitude_descending_alpha(tmp_path: Path) -> None:
    case = {"model": "wing-rock", "analysis": "amplitude",
            "sweep": {"alpha0_deg": {"start": 20.0, "stop": 40.0, "num": 11}},
            "solver": {"simulate": False}}
    compare_reversed(tmp_path, case, {"alpha0_deg"})


# --------------------------------------------------------------------------
# 5. what finalize cannot do is refused by validation, before any work
# --------------------------------------------------------------------------

def _pulsating_longitudinal_swept() -> dict[str, Any]:
    case = pulsating([10.0], [0.5, 1.0])
    del case["parameters"]["longitudinal_frequency"]
    case["parameters"]["thrust"] = 10.0
    case["sweep"] = {"longitudinal_frequency": {"values": [50.0, 100.0]},
                     "forcing_frequency": {"values": [0.5, 1.0]}}
    return case


# (the critical analysis over thrust is already refused: thrust is not
# sweepable there)
LATE_REFUSALS = {
    "pulsating_longitudinal_swept": (
        _pulsating_longitudinal_swept(), "sweep.longitudinal_frequency",
        "expected a fixed longitudinal_frequency"),
}


@pytest.mark.parametrize("name", sorted(LATE_REFUSALS))
def test_finalize_refusals_come_from_validate(tmp_path: Path, name: str) -> None:
    from typer.testing import CliRunner

    from stabmap.cli import app
    case, where, expected = LATE_REFUSALS[name]
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({**case, "output": {"file": f"{name}.h5"}}))
    for command in ("validate", "run"):
        outcome = CliRunner().invoke(app, [command, str(path)])
        assert outcome.exit_code == 2, (command, outcome.output)
        lines = outcome.output.strip().splitlines()
        assert len(lines) == 1, outcome.output
        assert where in lines[0] and expected in lines[0], lines[0]
        assert f"{name}.yaml:" in lines[0]  # the line of the field is named
    assert not (tmp_path / f"{name}.h5").exists()
    assert not list(tmp_path.glob(f"{name}.h5*"))


def test_pulsating_frequency_ratio_beyond_quadrature_budget(tmp_path: Path) -> None:
    # σ̄ = Ω̄/ω̄L = 1e300: the quadrature order of G used to overflow (status 1)
    case = pulsating([10.0], [1.0, 2.0])
    case["parameters"]["longitudinal_frequency"] = 1.0e-300
    result = run_case(tmp_path, case)
    assert (result.variables["status"] == STATUS_NOT_CONVERGED).all()
    assert "solver_exceptions" not in result.attributes


@pytest.mark.parametrize("solver", [{"max_thrust": 1.0e300}, {"thrust_step": 1.0e-300}])
def test_critical_scan_too_long_is_refused_by_validate(tmp_path: Path,
                                                       solver: dict[str, Any]) -> None:
    from typer.testing import CliRunner

    from stabmap.cli import app
    path = tmp_path / "critical.yaml"
    path.write_text(yaml.safe_dump({
        "model": "beam-thrust", "analysis": "critical", "parameters": {"modes": 2},
        "sweep": {"control_gain": {"values": [1.0]}}, "solver": solver,
        "output": {"file": "critical.h5"}}))
    outcome = CliRunner().invoke(app, ["validate", str(path)])
    assert outcome.exit_code == 2, outcome.output
    assert "max_thrust / thrust_step <= 1e+06" in outcome.output
    assert len(outcome.output.strip().splitlines()) == 1


def test_wing_rock_overflowing_coefficients_are_not_ok(tmp_path: Path) -> None:
    # Ixx 1e-300 overflows the MTS coefficients: p1 was NaN at status 0.  The
    # overflow is recorded through status; it printed 25 numpy RuntimeWarnings
    # (50 lines on stderr of `stabmap run`) on the way.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run_case(tmp_path, {
            "model": "wing-rock", "analysis": "amplitude", "parameters": {"Ixx": 1.0e-300},
            "sweep": {"alpha0_deg": {"values": [25.0, 30.0]}}, "solver": {"simulate": False}})
    numeric = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert not numeric, numeric
    status = result.variables["status"]
    for name in ("p1", "p1_averaged", "natural_roll_frequency"):
        value = result.variables[name]
        assert (status[~np.isfinite(value)] != STATUS_OK).all(), (name, status)


# --------------------------------------------------------------------------
# 5. a large density ratio: the quartic's roots are mu apart in magnitude
# --------------------------------------------------------------------------

# Found by the verification of issue 10: at mu = 1e30 .. 1e100 Ferrari's
# closed form lost the small roots to cancellation against the ~mu ones and
# called every point with U > 0 unstable with a growth rate ~mu (status 0),
# while the state matrix's eigenvalues give growth 0.  The tolerance: both
# routes agree to ~1e-12 on ordinary cases; a growth rate off by a factor
# of mu is 40+ orders beyond any rounding.
@pytest.mark.parametrize("mu", [1.0e30, 1.0e60, 1.0e100])
def test_spinning_rocket_large_mu_quartic_agrees_with_eigenvalues(tmp_path: Path,
                                                                  mu: float) -> None:
    grid = {"start": 0.0, "stop": 1.5, "num": 4}, {"start": 0.0, "stop": 4.0, "num": 5}
    case = rocket({"mu": mu}, *grid)
    quartic = run_case(tmp_path, {**case, "solver": {"method": "quartic"}}, "quartic")
    eigen = run_case(tmp_path, {**case, "solver": {"method": "eigenvalues"}}, "eigen")
    ok = (quartic.variables["status"] == STATUS_OK) & (eigen.variables["status"] == STATUS_OK)
    np.testing.assert_allclose(quartic.variables["growth_rate"][ok],
                               eigen.variables["growth_rate"][ok], rtol=1e-6, atol=1e-9)


def test_spinning_rocket_overflow_is_silent(tmp_path: Path) -> None:
    """mu = 1e160 overflows the quartic's coefficients (the roots then come
    from the state matrix): 14 lines of RuntimeWarning on a run that exits 0
    told the user nothing they could act on."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        result = run_case(tmp_path, rocket({"mu": 1.0e160}))
    assert (result.variables["status"] == STATUS_OK).all()


# --------------------------------------------------------------------------
# Intervals and loci never pass off points that were not computed
# --------------------------------------------------------------------------


def _intervals(result: SweepResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    variables = result.variables
    return variables["unstable_lo"], variables["unstable_hi"], variables["interval_failed"]


def _by_thrust(result: SweepResult, name: str) -> np.ndarray:
    """A grid variable as (thrust, forcing_frequency) rows (the case file's keys
    are sorted: forcing_frequency is the first axis)."""
    values = result.variables[name]
    return values.T if list(result.case.axes)[0] == "forcing_frequency" else values


def test_an_interval_over_failed_points_says_so(tmp_path: Path) -> None:
    """Points over the step budget (status 3) count as unstable, so an
    interval ends where the computation stopped: it is flagged, not passed
    off as a located stability edge (hostile trial: [0.05, 0.80496] at
    T0 = 2.5 with max_steps 16, stable there by an independent check)."""
    forcing = np.linspace(0.05, 7.0, 60).tolist()
    result = run_case(tmp_path, pulsating([2.5], forcing, max_steps=16))
    status = _by_thrust(result, "status")
    failed_frequencies = np.asarray(forcing)[status[0] != STATUS_OK]
    assert failed_frequencies.size, "the case no longer fails: choose another budget"
    lower, upper, failed = _intervals(result)
    holding = [bool(((lo <= failed_frequencies) & (failed_frequencies <= hi)).any())
               for lo, hi in zip(lower[0], upper[0], strict=True)]
    assert any(holding)
    for index, holds in enumerate(holding):
        if np.isfinite(lower[0, index]):
            assert failed[0, index] == int(holds), (index, lower[0, index], upper[0, index])
        else:
            assert failed[0, index] == 0


def test_intervals_of_a_computed_chart_are_not_flagged(tmp_path: Path) -> None:
    forcing = np.linspace(0.05, 7.0, 60).tolist()
    result = run_case(tmp_path, pulsating([10.0, 20.0], forcing))
    assert (result.variables["status"] == STATUS_OK).all()
    lower, _, failed = _intervals(result)
    assert np.isfinite(lower).any()
    assert (failed == 0).all()


def test_locus_widths_of_a_row_without_stable_operation_are_not_zero(tmp_path: Path) -> None:
    """Above the critical thrust (26.577) every point of a row is unstable:
    a locus width of 0 ("no instability found") would be false; it is NaN."""
    forcing = np.linspace(0.05, 7.0, 40).tolist()
    result = run_case(tmp_path, pulsating([20.0, 27.0, 40.0], forcing))
    stable = _by_thrust(result, "stable")
    assert stable[0].any() and not stable[1].any() and not stable[2].any()
    width = result.variables["locus_width"]
    frequency = result.variables["locus_frequency"]
    assert np.isnan(width[1:]).all()
    on_chart = np.isfinite(frequency[0])
    assert np.isfinite(width[0][on_chart]).all()


# --------------------------------------------------------------------------
# 6. a located thrust is accurate relative to itself, whatever the grid
# --------------------------------------------------------------------------

def beam_constant(thrust: list[float]) -> dict[str, Any]:
    return {"model": "beam-thrust", "analysis": "constant",
            "parameters": {"modes": 2, "control_gain": 1.0, "sensor_station": 0.5},
            "sweep": {"thrust": {"values": thrust}}}


# The bisection's width was rtol times the smallest non-zero sample, so one
# grid step from 0 gave 2.9e297 (to 1e308), 291.04 (1e13), NaN with mechanism
# "none" though the grid flips stable -> unstable (1e12), 25.068 below the
# onset (1e11), 26.576995 (1e5), all with status 0.  The ordinary grid's
# value in the same test is the reference; 1e-9 relative: finalize locates to
# 1e-10, the midpoint is within half of it, and both runs do.
@pytest.mark.parametrize("upper", [1.0e5, 1.0e11, 1.0e12, 1.0e13, 1.0e308])
def test_beam_thrust_constant_critical_thrust_across_one_huge_step(tmp_path: Path,
                                                                   upper: float) -> None:
    ordinary = run_case(tmp_path, beam_constant([0.0, 20.0, 40.0]), "ordinary")
    huge = run_case(tmp_path, beam_constant([0.0, upper]), "huge")
    assert (huge.variables["status"] == STATUS_OK).all()
    assert int(np.ravel(huge.variables["mechanism"])[0]) == 2
    reference = float(np.ravel(ordinary.variables["critical_thrust"])[0])
    assert 26.57 < reference < 26.58
    assert float(np.ravel(huge.variables["critical_thrust"])[0]) == pytest.approx(reference,
                                                                                rel=1e-9)


# max_thrust 1e12 with thrust_step 1e11 gave 372.53 "divergence" at Kθ = 0 and
# Kθ = 1; the first instabilities are the coalescence at 116.097 (a region
# closing at 623.5, inside the first step) and the zero crossing at 26.577.
def test_beam_thrust_critical_huge_thrust_step(tmp_path: Path) -> None:
    case = {"model": "beam-thrust", "analysis": "critical",
            "parameters": {"modes": 2, "sensor_station": 0.5},
            "sweep": {"control_gain": {"values": [0.0, 1.0]}}}
    ordinary = run_case(tmp_path, {**case, "solver": {"max_thrust": 700.0}}, "ordinary")
    huge = run_case(tmp_path, {**case, "solver": {"max_thrust": 1.0e12, "thrust_step": 1.0e11}},
                    "huge")
    assert (huge.variables["status"] == STATUS_OK).all()
    np.testing.assert_array_equal(huge.variables["mechanism"], [1, 2])
    np.testing.assert_array_equal(ordinary.variables["mechanism"], [1, 2])
    # rtol 1e-8 (the analysis's default) at both: 2e-8 apart at most
    np.testing.assert_allclose(huge.variables["critical_thrust"],
                               ordinary.variables["critical_thrust"], rtol=2e-8)
    np.testing.assert_allclose(ordinary.variables["critical_thrust"], [116.0969, 26.5770],
                               atol=1e-4)


def test_no_onset_without_an_oscillatory_roll_mode(tmp_path: Path) -> None:
    """A huge C_l_beta makes the roll mode statically divergent (omega^2 <= 0,
    status 11 at every point): the sign change of the roll damping is then no
    Hopf onset, and onset_alpha0_deg said 26.79 deg all the same."""
    case = {
        "model": "wing-rock", "analysis": "amplitude",
        "parameters": {"aero": {
            "rolling_moment": [
                {"coefficients": [1.0e308, -0.295, 0.1975], "powers": {"sideslip": 1}},
                {"coefficients": [-0.22, 0.63, -0.797, 0.975], "powers": {"roll_rate": 1}}],
            "pitching_moment": [{"coefficients": [-0.68], "powers": {"alpha": 1}}]}},
        "sweep": {"alpha0_deg": {"values": [25.0, 30.0]}},
        "solver": {"simulate": False, "continuation": {"enabled": False}},
    }
    result = run_case(tmp_path, case)
    assert (result.variables["status"] == 11).all()
    assert np.isnan(result.attributes["onset_alpha0_deg"])
    assert result.attributes["onset_alpha0_deg_all"].size == 0

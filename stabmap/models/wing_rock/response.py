"""The ``response`` analysis: time histories, simulated and by the MTS theory."""

from __future__ import annotations

from typing import Any

import numpy as np

from stabmap.models.base import (
    STATUS_DIVERGED,
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    Analysis,
    Coordinate,
    Variable,
)
from stabmap.models.wing_rock.amplitude import AMPLITUDE_VARIABLES
from stabmap.models.wing_rock.cubic import cubic_model
from stabmap.models.wing_rock.equations import exact_system
from stabmap.models.wing_rock.mts import mts_amplitude, mts_coefficients, mts_response
from stabmap.models.wing_rock.parameters import (
    PARAMETERS,
    STATUS_CODES,
    STATUS_NO_ROLL_OSCILLATION,
    ResponseOptions,
    _inputs,
    _v,
    prepare,
)
from stabmap.models.wing_rock.simulation import integrate

# The time histories' dimension: elapsed simulated time in s.  Not ``time``:
# CF reserves that name for a time axis with a reference epoch ("s since ...").
TIME = "elapsed_time"


def _response_time(solver: ResponseOptions) -> np.ndarray:
    return np.linspace(0.0, solver.duration, solver.samples)


def _response_outputs(fixed: Any, axes: Any, solver: Any) -> list[Variable]:
    time = (TIME,)
    return [
        _v(
            "roll_deg",
            "degree",
            "roll angle phi, numerical integration",
            dims=time,
        ),
        _v(
            "pitch_deg",
            "degree",
            "pitch angle theta, numerical integration",
            dims=time,
        ),
        _v(
            "roll_mts_deg",
            "degree",
            "roll angle phi, MTS transient solution (Eqs. 28, 69)",
            dims=time,
            allow_nonfinite=True,
        ),
        _v(
            "pitch_mts_deg",
            "degree",
            "pitch angle theta, MTS solution (Eqs. 29, 59)",
            dims=time,
            allow_nonfinite=True,
        ),
        _v(
            "roll_amplitude_mts_deg",
            "degree",
            "MTS roll amplitude A1(t) (Eq. 69)",
            dims=time,
            allow_nonfinite=True,
        ),
        *(
            v
            for v in AMPLITUDE_VARIABLES
            if v.name in ("roll_damping", "p1", "natural_roll_frequency", "amplitude_mts_deg")
        ),
    ]


def _response_coordinates(fixed: Any, axes: Any, solver: ResponseOptions) -> list[Coordinate]:
    return [Coordinate(TIME, _response_time(solver), "s",
                       "time elapsed since the initial condition")]


def evaluate_response(points: dict[str, Any], solver: ResponseOptions) -> dict[str, np.ndarray]:
    """Numerical and MTS time histories from the case's initial condition."""
    aero, vehicle, alpha0, initial = _inputs(points)
    time = _response_time(solver)
    model = cubic_model(aero, vehicle, alpha0)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        mts = mts_coefficients(model)
        analytic = mts_response(model, mts, time, initial)
        amplitude = mts_amplitude(model.roll_damping, mts.p1)
    states, diverged, failed = integrate(
        exact_system(aero, vehicle, alpha0),
        initial,
        time,
        solver.rtol,
        solver.atol,
        np.radians(solver.divergence_bound_deg),
    )
    status = np.full(alpha0.size, STATUS_OK, dtype=np.int8)
    status[diverged] = STATUS_DIVERGED
    status[failed] = STATUS_NOT_CONVERGED
    status[~(model.omega_sq > 0)] = STATUS_NO_ROLL_OSCILLATION
    return {
        "roll_deg": np.degrees(states[0]),
        "pitch_deg": np.degrees(states[2]),
        "roll_mts_deg": np.degrees(analytic.roll),
        "pitch_mts_deg": np.degrees(analytic.pitch),
        "roll_amplitude_mts_deg": np.degrees(analytic.roll_amplitude),
        "roll_damping": model.roll_damping,
        "p1": mts.p1,
        "natural_roll_frequency": model.omega,
        "amplitude_mts_deg": np.degrees(amplitude),
        "status": status,
    }


RESPONSE = Analysis(
    model="wing-rock",
    name="response",
    parameters=PARAMETERS,
    outputs=_response_outputs,
    evaluate=evaluate_response,
    solver_options=ResponseOptions,
    coordinates=_response_coordinates,
    prepare=prepare,
    status_codes=STATUS_CODES,
    description="wing-rock time histories: numerical integration vs MTS transient solution",
)

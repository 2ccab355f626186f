"""Case-file interface of the wing-rock analyses: parameters, status codes, solver options."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
import pydantic
from pydantic_core import PydanticCustomError

from stabmap.models.base import (
    STATUS_SINGULAR,
    Parameter,
    Variable,
)
from stabmap.models.wing_rock.aero import (
    DEFAULT_PRESET,
    AeroModel,
    AeroSpecification,
    resolve_aero,
)
from stabmap.models.wing_rock.cubic import constant_terms
from stabmap.models.wing_rock.equations import Vehicle

STATUS_NOT_SETTLED = 10
STATUS_NO_ROLL_OSCILLATION = 11
STATUS_INTERNAL_RESONANCE = STATUS_SINGULAR

STATUS_CODES: dict[int, str] = {
    STATUS_NOT_SETTLED: "simulation had not settled at solver.max_duration (values are "
    "those of the last segment)",
    STATUS_NO_ROLL_OSCILLATION: "omega^2 <= 0: no oscillatory roll mode (static roll "
    "divergence); MTS not applicable",
}

PARAMETERS: tuple[Parameter, ...] = (
    Parameter(
        "alpha0_deg",
        31.0,
        "degree",
        "nominal angle of attack",
        minimum=0.0,
        maximum=90.0,
        exclusive_minimum=True,
        exclusive_maximum=True,
        valid_minimum=20.0,
        valid_maximum=40.0,
        validity_note="the paper's Appendix B aerodynamic fit",
        validity_applies=lambda fixed: isinstance(fixed.get("aero"), str),
    ),
    Parameter(
        "Ixx", 36_610.0, "kg m2", "roll moment of inertia", minimum=0.0, exclusive_minimum=True
    ),
    Parameter(
        "Iyy", 162_700.0, "kg m2", "pitch moment of inertia", minimum=0.0, exclusive_minimum=True
    ),
    Parameter(
        "Izz", 183_000.0, "kg m2", "yaw moment of inertia", minimum=0.0, exclusive_minimum=True
    ),
    Parameter("Ixz", 6_780.0, "kg m2", "product of inertia"),
    Parameter("span", 12.0, "m", "wing span b", minimum=0.0, exclusive_minimum=True),
    Parameter("chord", 4.8, "m", "wing chord c", minimum=0.0, exclusive_minimum=True),
    Parameter("area", 164.6, "m2", "wing area S", minimum=0.0, exclusive_minimum=True),
    Parameter("density", 1.225, "kg m-3", "air density", minimum=0.0, exclusive_minimum=True),
    Parameter("airspeed", 100.0, "m s-1", "airspeed V", minimum=0.0, exclusive_minimum=True),
    Parameter(
        "aero",
        DEFAULT_PRESET,
        "1",
        "C_l and C_m polynomial models (preset name or term lists)",
        kind=object,
        sweepable=False,
        schema=AeroSpecification,
    ),
    Parameter(
        "initial_roll_deg",
        float(np.degrees(0.04)),
        "degree",
        "initial roll angle",
        minimum=-90.0,
        maximum=90.0,
    ),
    Parameter(
        "initial_pitch_deg",
        float(np.degrees(-0.02)),
        "degree",
        "initial pitch angle",
        minimum=-90.0,
        maximum=90.0,
    ),
)


def prepare(fixed: dict[str, Any]) -> dict[str, Any]:
    """Reject aerodynamic models whose nominal attitude is not an equilibrium."""
    if "aero" in fixed:
        problems = constant_terms(resolve_aero(fixed["aero"]))
        if problems:
            raise ValueError("; ".join(problems))
    return fixed


# strict: `yes`, 0 or 'off' is not a switch and a quoted number not a number
# (an integer is a float: YAML writes 1 for 1.0); finite: inf or NaN is no
# tolerance or duration
_CONFIG = pydantic.ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

#: Longest simulated time [s]: wing rock builds up over tens of seconds
#: (Fig. 6: 40 s); an hour is far past any transient.
MAX_SIMULATED_SECONDS = 3600.0


class SimulationOptions(pydantic.BaseModel):
    """Numerics of the long-time simulation (DOP853, per-point step control)."""

    model_config = _CONFIG

    rtol: float = pydantic.Field(default=1e-10, gt=0, lt=1e-3)
    atol: float = pydantic.Field(default=1e-12, gt=0, lt=1e-3)
    segment: float = pydantic.Field(default=20.0, gt=0, le=MAX_SIMULATED_SECONDS,
                                    description="settling check interval [s]")
    max_duration: float = pydantic.Field(default=600.0, gt=0, le=MAX_SIMULATED_SECONDS,
                                         description="longest simulation [s]")
    sample_interval: float = pydantic.Field(default=0.02, gt=0, le=0.1, description="[s]")
    settle_tolerance: float = pydantic.Field(default=1e-4, gt=0, lt=1)
    # the settling test is settle_tolerance * max(A, floor): a floor of
    # degrees would call any small cycle settled at once
    settle_floor_deg: float = pydantic.Field(default=0.01, gt=0, le=1.0)
    divergence_bound_deg: float = pydantic.Field(default=60.0, gt=0, le=180)


class ContinuationOptions(pydantic.BaseModel):
    """Periodic-orbit continuation in α0 from the Hopf point (shooting + Floquet)."""

    model_config = _CONFIG

    enabled: bool = True
    step_deg: float = pydantic.Field(default=0.25, gt=0, le=2.0)
    max_points: int = pydantic.Field(default=200, ge=2, le=5000)
    rtol: float = pydantic.Field(default=1e-9, gt=0, lt=1e-4, description="shooting integrator")
    atol: float = pydantic.Field(default=1e-11, gt=0, lt=1e-4)
    tolerance: float = pydantic.Field(default=1e-8, gt=0, lt=1e-3, description="Newton residual")
    period_doubled_branch: bool = pydantic.Field(
        default=True, description="continue the period-doubled cycles for 1 deg"
    )
    asymmetric_branch: bool = pydantic.Field(
        default=True, description="also continue the branch of the first simulated asymmetric cycle"
    )


class AmplitudeOptions(pydantic.BaseModel):
    """Solver options of the ``amplitude`` analysis."""

    model_config = _CONFIG

    simulate: bool = True
    p1_by_normal_form: bool = pydantic.Field(
        default=False, description="also compute p1_normal_form (Hopf l1 route, ~0.1 s per point)"
    )
    simulation: SimulationOptions = SimulationOptions()
    continuation: ContinuationOptions = ContinuationOptions()
    # the pair itself is lax (YAML gives a list), its numbers strict
    onset_search_deg: Annotated[tuple[float, float], pydantic.Strict(False)] = pydantic.Field(
        default=(20.0, 40.0),
        description="α0 range [deg] scanned for the Hopf onset: two finite ascending angles "
                    "inside alpha0_deg's (0, 90)",
    )

    @pydantic.field_validator("onset_search_deg")
    @classmethod
    def _ascending_angles(cls, value: tuple[float, float]) -> tuple[float, float]:
        # reversed, NaN or infinite ends scanned nothing (or NaN angles) and
        # the file said "no onset" with status 0; 0 and 90 deg are the ends of
        # alpha0_deg's own range, where the model's equilibrium is not defined
        lower, upper = value
        if not (np.isfinite(lower) and np.isfinite(upper) and 0.0 < lower < upper < 90.0):
            # the case loader's message reads "expected <this>; got <the value>"
            raise PydanticCustomError(
                "onset_search", "two finite ascending angles [lower, upper] in degree with "
                "0 < lower < upper < 90 (the range of alpha0_deg)")
        return value


class ResponseOptions(pydantic.BaseModel):
    """Solver options of the ``response`` analysis."""

    model_config = _CONFIG

    duration: float = pydantic.Field(default=40.0, gt=0, le=3600, description="[s]")
    samples: int = pydantic.Field(default=2001, ge=2, le=200_001)
    rtol: float = pydantic.Field(default=1e-10, gt=0, lt=1e-3)
    atol: float = pydantic.Field(default=1e-12, gt=0, lt=1e-3)
    divergence_bound_deg: float = pydantic.Field(default=60.0, gt=0, le=180)


def _inputs(points: dict[str, Any]) -> tuple[AeroModel, Vehicle, np.ndarray, np.ndarray]:
    aero = resolve_aero(points["aero"])
    alpha0 = np.radians(np.asarray(points["alpha0_deg"], dtype=float))
    vehicle = Vehicle.from_parameters(points)
    initial = np.zeros((4, alpha0.size))
    initial[0] = np.radians(points["initial_roll_deg"])
    initial[2] = np.radians(points["initial_pitch_deg"])
    return aero, vehicle, alpha0, initial


def _v(name: str, units: str, long_name: str, **kwargs: Any) -> Variable:
    return Variable(name, units, long_name, **kwargs)

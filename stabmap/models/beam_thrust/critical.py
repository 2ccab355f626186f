"""The ``critical`` analysis: critical thrusts and stability intervals (Beal 1965, Figs. 6–8)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import pydantic

from stabmap.models.base import (
    Analysis,
    Coordinate,
    Finalized,
    Variable,
)
from stabmap.models.beam_thrust.basis import _group_by_modes, basis_of
from stabmap.models.beam_thrust.events import EVENT_FLAGS, MECHANISM_FLAGS
from stabmap.models.beam_thrust.intervals import STATUS_TRUNCATED, stability_intervals
from stabmap.models.beam_thrust.parameters import CRITICAL_PARAMETERS, MODEL, prepare
from stabmap.models.beam_thrust.units import (
    reference_attributes,
    structure_model,
    thrust_to_newton,
)

CRITICAL_STATUS_CODES: dict[int, str] = {
    STATUS_TRUNCATED: "more unstable intervals or events below max_thrust than "
                      "max_intervals / max_events; the lists are truncated",
}


MAX_THRUST_SAMPLES = 1.0e6
"""Most scan samples of the critical analysis (``max_thrust / thrust_step``)."""


class CriticalOptions(pydantic.BaseModel):
    """Solver options of the ``critical`` analysis.

    Attributes
    ----------
    max_thrust
        Upper end of the thrust scan, T̄0 = T0 l²/EI (with a structure too:
        T̄0 = T0 l²/EI_ref, so the defaults suit any vehicle).
    thrust_step
        Sampling step of the scan.  Every change of the spectrum's type between
        neighbouring samples is a bracket; regions that open and close within
        one step are hunted from the slopes of the root gaps
        (:func:`locate_events`) where an end's slope points at them; keep the
        step below the thrust scale on which the roots curve.  Measured
        (docs/models/beam_thrust.md): steps up to a single one 0-2000 find
        the critical thrust and every unstable interval of N = 2..24.
    rtol
        Relative width to which each located thrust is refined (relative to
        that thrust itself, not to the step).
    max_intervals, max_events
        Sizes of the ``interval`` and ``event`` dimensions.
    """

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, strict=True,
                                       allow_inf_nan=False)

    max_thrust: float = pydantic.Field(1000.0, gt=0.0)
    thrust_step: float = pydantic.Field(0.5, gt=0.0)
    rtol: float = pydantic.Field(1e-8, gt=0.0, le=1e-3)
    max_intervals: int = pydantic.Field(8, ge=1, le=1000)
    max_events: int = pydantic.Field(16, ge=1, le=1000)

    @pydantic.model_validator(mode="after")
    def _step_below_maximum(self) -> CriticalOptions:
        if self.thrust_step >= self.max_thrust:
            raise ValueError("thrust_step must be smaller than max_thrust")
        # the scan evaluates every sample at every point: 1e6 samples is
        # already minutes per point; 1e300 / 0.5 could not even be allocated
        if not self.max_thrust / self.thrust_step <= MAX_THRUST_SAMPLES:
            raise ValueError(f"expected max_thrust / thrust_step <= {MAX_THRUST_SAMPLES:.0e}; "
                             f"got {self.max_thrust / self.thrust_step:.3g}")
        return self


def thrust_samples(options: CriticalOptions) -> np.ndarray:
    """Scan abscissae 0..max_thrust with spacing at most ``thrust_step``."""
    count = int(np.ceil(options.max_thrust / options.thrust_step - 1e-9)) + 1
    return np.linspace(0.0, options.max_thrust, count)


def _critical_outputs(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                      solver: Any) -> list[Variable]:
    if "thrust" in axes:
        raise ValueError(
            "sweep.thrust: the critical analysis scans thrust itself up to solver.max_thrust; "
            "sweep modes, control_gain or sensor_station instead"
        )
    if fixed.get("structure") is not None:
        return _structure_outputs(_uniform_outputs())
    return _uniform_outputs()


#: outputs in thrust units: N with a structure (the nondimensional
#: critical thrust is written too, as critical_thrust_nondimensional)
_THRUST_OUTPUTS = ("critical_thrust", "unstable_lo", "unstable_hi", "event_thrust")


def _structure_outputs(uniform: list[Variable]) -> list[Variable]:
    out = [replace(v, units="N", long_name=v.long_name.replace(" T0 l^2/EI", " T0"))
           if v.name in _THRUST_OUTPUTS else v for v in uniform]
    return out + [Variable("critical_thrust_nondimensional", "1",
                           "critical thrust T0 l^2/EI_ref (lowest onset of instability)",
                           allow_nonfinite=True)]


def _uniform_outputs() -> list[Variable]:
    return [
        Variable("critical_thrust", "1", "critical thrust T0 l^2/EI (lowest onset of instability)",
                 allow_nonfinite=True),
        Variable("mechanism", "1", "mechanism at the critical thrust",
                 dtype="int8", fill=0, flags=MECHANISM_FLAGS),
        Variable("critical_omega_sq", "1",
                 "(omega/omega_1)^2 of the destabilising root at the critical thrust",
                 allow_nonfinite=True),
        Variable("unstable_lo", "1", "lower end of each unstable thrust interval",
                 dims=("interval",), allow_nonfinite=True),
        Variable("unstable_hi", "1",
                 "upper end of each unstable thrust interval (max_thrust if still unstable)",
                 dims=("interval",), allow_nonfinite=True),
        Variable("onset_mechanism", "1", "mechanism at the lower end of each interval",
                 dims=("interval",), dtype="int8", fill=0, flags=MECHANISM_FLAGS),
        Variable("end_mechanism", "1",
                 "mechanism at the upper end of each interval (none: open at max_thrust)",
                 dims=("interval",), dtype="int8", fill=0, flags=MECHANISM_FLAGS),
        Variable("event_thrust", "1",
                 "thrust of each change of the spectrum's type (coalescence, zero crossing)",
                 dims=("event",), allow_nonfinite=True),
        Variable("event_kind", "1", "kind of each change of the spectrum's type",
                 dims=("event",), dtype="int8", fill=0, flags=EVENT_FLAGS),
    ]


def _critical_coordinates(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                          solver: CriticalOptions) -> list[Coordinate]:
    return [
        Coordinate("interval", np.arange(solver.max_intervals, dtype=np.int32), "1",
                   "unstable thrust interval index from 0, ascending thrust"),
        Coordinate("event", np.arange(solver.max_events, dtype=np.int32), "1",
                   "spectrum event index from 0, ascending thrust"),
    ]


def _critical_evaluate(points: Mapping[str, np.ndarray],
                       solver: CriticalOptions) -> dict[str, np.ndarray]:
    gain = np.asarray(points["control_gain"], dtype=float)
    station = np.asarray(points["sensor_station"], dtype=float)
    basis = basis_of(points)
    samples = thrust_samples(solver)
    pieces = []
    for modes, index in _group_by_modes(points["modes"]):
        pieces.append((index, stability_intervals(
            modes, gain[index], station[index], samples, solver.rtol,
            solver.max_intervals, solver.max_events, basis=basis)))
    out: dict[str, np.ndarray] = {}
    for name, first in pieces[0][1].items():
        out[name] = np.empty((gain.shape[0], *first.shape[1:]), dtype=first.dtype)
        for index, piece in pieces:
            out[name][index] = piece[name]
    model = structure_model(points)
    if model is not None:
        out["critical_thrust_nondimensional"] = out["critical_thrust"].copy()
        for name in _THRUST_OUTPUTS:
            out[name] = thrust_to_newton(model, out[name])
    return out


def _critical_finalize(axes: Mapping[str, np.ndarray], fixed: Mapping[str, Any],
                       solver: CriticalOptions, grid: Mapping[str, np.ndarray],
                       evaluate: Any) -> Finalized:
    attributes: dict[str, Any] = {
        "euler_load": float(np.pi**2),
        "silverberg_limit": silverberg_limit(),
    }
    model = structure_model(fixed)
    if model is not None:
        # the uniform beam's limits do not apply to a structure
        del attributes["euler_load"], attributes["silverberg_limit"]
        attributes.update(reference_attributes(model))
    return Finalized(attributes=attributes)


def silverberg_limit() -> float:
    """N → ∞ zero-frequency thrust with control: first root of J_{2/3}(⅔√T̄) = 0.

    Silverberg's buckling condition for a free-free beam whose end thrust stays
    parallel to a fixed line (Beal 1965, Eq. 23, which prints 25.67); the
    zero-frequency shape of the controlled beam is that one rotated (Fig. 5).
    Returns 25.6382, the limit the Galerkin crossing converges to.
    """
    # imported here: scipy costs ~0.5 s of start-up that case validation
    # (which imports this module for its parameters) should not pay
    from scipy.optimize import brentq
    from scipy.special import jv

    return float(brentq(lambda t: jv(2.0 / 3.0, 2.0 / 3.0 * np.sqrt(t)), 10.0, 40.0,
                        xtol=1e-13))


CRITICAL = Analysis(
    model=MODEL,
    name="critical",
    parameters=CRITICAL_PARAMETERS,
    prepare=prepare,
    outputs=_critical_outputs,
    coordinates=_critical_coordinates,
    evaluate=_critical_evaluate,
    solver_options=CriticalOptions,
    finalize=_critical_finalize,
    finalize_stage="collecting critical thrusts",
    status_codes=CRITICAL_STATUS_CODES,
    description=(
        "Critical thrust and its mechanism (coalescence or frequency through zero), every "
        "unstable thrust interval and every spectrum event up to solver.max_thrust."
    ),
)

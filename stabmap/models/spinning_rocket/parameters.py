"""Case-file interface of the ``boundary`` analysis: stations, parameters, solver options.

The aerodynamic station data are reduced to Tomita's sums (``CL_sum`` ...) by
:func:`station_sums`; :func:`prepare` derives or cross-checks them.

References
----------
B. Tomita, "On the dynamic stability of rockets", Aeronautical Research
Institute, University of Tokyo (1964), Eqs. (23)-(85).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
import pydantic

from stabmap.models.base import (
    Parameter,
)
from stabmap.models.spinning_rocket.vehicle import Aerodynamics, prepare_vehicle
from stabmap.models.structure import Structure

#: ``equations`` parameter values: Eqs. (23) as printed, or with the whirl
#: velocity j P zeta restored in the aerodynamic terms (see the module notes)
EQUATIONS_PRINTED = "tomita-printed"
EQUATIONS_WHIRL_CORRECTED = "whirl-corrected"
Equations = Literal["tomita-printed", "whirl-corrected"]

#: structured (non-scalar, never swept) parameters
STRUCTURED_NAMES: tuple[str, ...] = ("stations", "equations", "structure", "aerodynamics")

SUM_NAMES: tuple[str, ...] = (
    "CL_sum", "Cm_sum", "Cm_d_sum", "CL_f_sum", "CL_fp_sum", "CL_ffp_sum",
    "CL_f2_sum", "Cm_f_sum", "Cm_fp_sum",
)


# strict: a boolean or a quoted number is not a coefficient (YAML's `yes`
# would become 1.0; an integer is a float, as YAML writes 1 for 1.0); finite:
# a NaN or inf coefficient makes every sum NaN and the map meaningless
_CONFIG = pydantic.ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

#: Largest ``stability_tolerance``: ten orders above the ~1e-16 round-off of
#: the exactly neutral modes it exists for; at the shallowest growth-rate
#: slope (~1e-4 per unit speed) it moves an edge by 1e-2.  A larger one
#: counts growing modes stable (inf called every point of a map stable).
MAX_STABILITY_TOLERANCE = 1e-6

#: Largest ``eq85_constant`` K: five times the paper's 0.1-0.2.
MAX_EQ85_CONSTANT = 1.0


class Station(pydantic.BaseModel):
    """One lifting station (nose, tail, ...) of the station description.

    ``CL`` lift coefficient; ``Cm`` its restoring-moment coefficient about
    the C.G., or ``arm`` d its distance ahead of the C.G. over l
    (``Cm = CL d``; give one, or both if consistent); ``mode`` f and
    ``mode_slope`` f' the bending mode and its slope d f/d(x/l) there.
    """

    model_config = _CONFIG

    name: str | None = None
    CL: float
    Cm: float | None = None
    arm: float | None = None
    mode: float
    mode_slope: float


def _parameters() -> tuple[Parameter, ...]:
    # Defaults: Tomita's Example 1 / Eq. (82); Magnus terms off (the paper
    # gives no values), slender body i0 = 0 (the paper's Eq. 42 limit).
    def sum_(name: str, default: float, long_name: str) -> Parameter:
        return Parameter(name, default, "1", long_name)

    return (
        Parameter("mu", 1.0e-3, "1", "density ratio rho S l / (2 M)", minimum=0.0,
                  exclusive_minimum=True),
        sum_("CL_sum", 10.0, "sum of lift coefficients, sum CL_i"),
        sum_("Cm_sum", -1.9, "sum of restoring-moment coefficients, sum Cm_i"),
        sum_("Cm_d_sum", 1.39, "sum Cm_i d_i"),
        sum_("CL_f_sum", 7.2, "sum CL_i f_i"),
        sum_("CL_fp_sum", -55.4, "sum CL_i f'_i"),
        sum_("CL_ffp_sum", -19.4, "sum CL_i f_i f'_i"),
        sum_("CL_f2_sum", 5.76, "sum CL_i f_i^2"),
        sum_("Cm_f_sum", -0.6, "sum Cm_i f_i"),
        sum_("Cm_fp_sum", 37.8, "sum Cm_i f'_i"),
        Parameter("gyration_sq", 0.1, "1", "squared radius of gyration k^2 = I0/(M l^2)",
                  minimum=0.0, exclusive_minimum=True),
        Parameter("magnus_force", 0.0, "1", "Magnus force coefficient k_f"),
        Parameter("magnus_moment", 0.0, "1", "Magnus moment coefficient k_m"),
        Parameter("magnus_mode", 0.0, "1",
                  "bending mode value f at the Magnus centre of pressure (Eq. 23c)"),
        Parameter("inertia_ratio", 0.0, "1", "inertia ratio i0 = I_x / I_0", minimum=0.0),
        Parameter("spin", 0.0, "1", "spin rate P / omega_B"),
        Parameter("speed", 1.0, "1", "flight speed U / (omega_B l)", minimum=0.0),
        Parameter("stations", None, "1",
                  "lifting stations (CL, Cm or arm, mode, mode_slope) forming the sums",
                  kind=object, sweepable=False, schema=list[Station] | None),
        Parameter("equations", EQUATIONS_PRINTED, "1",
                  "form of Eqs. (23): tomita-printed, or whirl-corrected (the aerodynamic "
                  "bending terms act on (d/dT + j P) zeta, Eqs. 17-18 restored)",
                  kind=object, sweepable=False, schema=Equations),
        Parameter("structure", None, "1",
                  "non-uniform vehicle in SI units: gives omega_B, f, f', C.G. and k^2; "
                  "speed in m/s and spin in rad/s with it",
                  kind=object, sweepable=False, schema=Structure | None),
        Parameter("aerodynamics", None, "1",
                  "air density, reference area and lifting stations (position in m, CL, Cm) "
                  "of a structure case: give mu and the sums",
                  kind=object, sweepable=False, schema=Aerodynamics | None),
    )


PARAMETERS = _parameters()
_DEFAULTS = {parameter.name: parameter.default for parameter in PARAMETERS}


class BoundarySolver(pydantic.BaseModel):
    """Solver options of the ``boundary`` analysis.

    method
        ``quartic``: determinant-expanded quartic solved in closed form
        (Ferrari, Newton-polished, companion eigenvalues near multiple
        roots); ``eigenvalues``: LAPACK eigenvalues of the 4x4 state matrix.
        The two routes agree to ~1e-11 (tests hold them together).
    stability_tolerance
        Largest real part (per unit omega_B-time) still counted stable, at
        most :data:`MAX_STABILITY_TOLERANCE`: the
        U = 0 line and decoupled bending modes are exactly neutral, and their
        computed real parts are ~1e-16; an edge moves by this tolerance over
        the slope of the growth rate (~1e-4 per unit speed at the least).
    boundary_tolerance
        Width in ``speed`` (and ``spin``) to which every edge is bisected:
        below the grid step of each (:func:`check_sweep`), else nothing is
        bisected and grid values would pass for located edges.
    overlay_points
        Number of points of each closed-form overlay curve.
    eq85_constant
        The constant K of Eq. (85) (the paper: 0.1-0.2), 0 to
        :data:`MAX_EQ85_CONSTANT`.
    """

    model_config = _CONFIG

    method: Literal["quartic", "eigenvalues"] = "quartic"
    stability_tolerance: float = pydantic.Field(1e-12, ge=0.0, le=MAX_STABILITY_TOLERANCE)
    boundary_tolerance: float = pydantic.Field(1e-8, gt=0.0)
    overlay_points: int = pydantic.Field(201, ge=2, le=100_000)
    eq85_constant: float = pydantic.Field(0.15, ge=0.0, le=MAX_EQ85_CONSTANT)


#: The axes whose edges finalize bisects to ``boundary_tolerance``.
BISECTED_AXES: tuple[str, ...] = ("speed", "spin")


def check_sweep(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                solver: BoundarySolver) -> None:
    """Refuse a ``boundary_tolerance`` not below the grid step of a bisected axis.

    A bracket already narrower than the tolerance is not bisected: the edges
    would be the midpoints of grid steps, stored as located ones.

    Raises
    ------
    ValueError
        ``"solver.boundary_tolerance: ..."`` naming each axis's smallest step.
    """
    steps = {name: float(np.min(np.abs(np.diff(np.asarray(axes[name], dtype=float)))))
             for name in BISECTED_AXES if name in axes and len(axes[name]) > 1}
    if steps and not solver.boundary_tolerance < min(steps.values()):
        shown = " and ".join(f"{name} ({step:g})" for name, step in steps.items())
        raise ValueError(f"solver.boundary_tolerance: expected less than the smallest grid "
                         f"step of {shown}; got {solver.boundary_tolerance!r}")


def station_sums(stations: list[Station]) -> dict[str, float]:
    """Force and moment sums of Eqs. (23) from a list of lifting stations.

    ``Cm_i = CL_i d_i``; ``Cm_d_sum = sum Cm_i d_i``; the mode sums use
    ``f_i`` and ``f'_i`` (Tomita's Example 1: CL_N = 2, CL_T = 8,
    Cm_N = 0.9, Cm_T = -2.8 give sum CL = 10, sum Cm = -1.9).

    Raises
    ------
    ValueError
        ``"parameters.stations[i].Cm: ..."`` when a station's Cm and arm
        disagree or neither can give the arm.
    """
    sums = dict.fromkeys(SUM_NAMES, 0.0)
    for index, station in enumerate(stations):
        where = f"parameters.stations[{index}]"
        if station.Cm is None and station.arm is None:
            raise ValueError(f"{where}: expected Cm or arm; got neither")
        if station.arm is not None:
            arm = station.arm
            moment = station.CL * arm
            if station.Cm is not None and not np.isclose(station.Cm, moment,
                                                         rtol=1e-9, atol=1e-12):
                raise ValueError(f"{where}.Cm: {station.Cm!r} disagrees with CL*arm = "
                                 f"{moment!r}; expected one of them or consistent values")
        else:
            moment = float(station.Cm)  # type: ignore[arg-type]
            if station.CL == 0.0 and moment != 0.0:
                raise ValueError(f"{where}.arm: needed for a pure moment (CL = 0); "
                                 "expected arm")
            arm = moment / station.CL if station.CL != 0.0 else 0.0
        f, fp = station.mode, station.mode_slope
        sums["CL_sum"] += station.CL
        sums["Cm_sum"] += moment
        sums["Cm_d_sum"] += moment * arm
        sums["CL_f_sum"] += station.CL * f
        sums["CL_fp_sum"] += station.CL * fp
        sums["CL_ffp_sum"] += station.CL * f * fp
        sums["CL_f2_sum"] += station.CL * f * f
        sums["Cm_f_sum"] += moment * f
        sums["Cm_fp_sum"] += moment * fp
    return sums


def prepare(fixed: dict[str, Any]) -> dict[str, Any]:
    """Form the sums from ``stations`` when given (the engine's prepare hook).

    With ``structure`` and ``aerodynamics`` the mode, μ, k² and the sums come
    from the vehicle instead (:func:`~stabmap.models.spinning_rocket.vehicle.
    prepare_vehicle`).

    Rule: with ``stations`` the nine sums come from the stations.  A sum also
    written in the case must equal the station value (relative 1e-9) unless
    it is at its default, and no sum may be a sweep axis.  Errors name the
    station or parameter path.
    """
    if fixed.get("structure") is not None or fixed.get("aerodynamics") is not None:
        return prepare_vehicle(fixed, _DEFAULTS)
    stations = fixed.get("stations")
    if not stations:
        return fixed
    sums = station_sums(list(stations))
    for name, value in sums.items():
        if name not in fixed:
            raise ValueError(f"parameters.stations: {name} is swept; expected the sums "
                             "from the stations or a sweep without stations")
        given = fixed[name]
        if given != _DEFAULTS[name] and not np.isclose(given, value, rtol=1e-9, atol=1e-12):
            raise ValueError(f"parameters.{name}: {given!r} conflicts with the stations, "
                             f"which give {value!r}; expected one description")
        fixed[name] = value
    return fixed

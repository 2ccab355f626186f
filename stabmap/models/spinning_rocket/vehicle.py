"""A real vehicle for Tomita's equations: a ``structure`` and its ``aerodynamics``.

From the structure (:mod:`stabmap.models.structure`): the first free-free
bending mode ω_B with f and f' normalised as Tomita's Eq. (14), the C.G. and
k² = I_cg/(M l²); from ``aerodynamics`` (air density, reference area, lifting
stations at positions in m): μ = ρ S l/(2M) and the nine station sums.  With a
structure the ``speed`` axis is U in m/s and ``spin`` P in rad/s; the
equations still run in U/(ω_B l) and P/ω_B (docs/models/structure.md).

References
----------
B. Tomita, "On the dynamic stability of rockets", Aeronautical Research
Institute, University of Tokyo (1964), Eqs. (14)-(23).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pydantic

from stabmap.models.base import Coordinate
from stabmap.models.structure import (
    MAX_STATIONS,
    MAX_VALUE,
    BendingMode,
    density_ratio,
    first_bending_mode,
    structure_of,
    tomita_station_sums,
)


class AerodynamicStation(pydantic.BaseModel):
    """A lifting station of a real vehicle: where it is and what it lifts.

    ``position`` x from the nose [m]; ``CL`` its lift coefficient; ``Cm`` its
    restoring-moment coefficient about the C.G. (default CL·d with the arm
    d = (x_cg − x)/l ahead of the C.G.).
    """

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                                       strict=True)

    name: str | None = None
    position: float
    CL: float
    Cm: float | None = None


class Aerodynamics(pydantic.BaseModel):
    """Flight condition and lifting stations of a structure case.

    ``air_density`` ρ [kg/m³] and ``reference_area`` S [m²] give μ = ρ S l/(2M).
    """

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                                       strict=True)

    air_density: float = pydantic.Field(gt=0.0, le=MAX_VALUE)
    reference_area: float = pydantic.Field(gt=0.0, le=MAX_VALUE)
    stations: list[AerodynamicStation] = pydantic.Field(min_length=1, max_length=MAX_STATIONS)


def bending_mode(values: Mapping[str, Any]) -> BendingMode | None:
    """The case's first bending mode (cached per structure), or None without one."""
    structure = structure_of(values)
    return first_bending_mode(structure) if structure is not None else None


#: parameters a structure case derives (they must stay at their defaults)
DERIVED = ("mu", "gyration_sq", "CL_sum", "Cm_sum", "Cm_d_sum", "CL_f_sum", "CL_fp_sum",
           "CL_ffp_sum", "CL_f2_sum", "Cm_f_sum", "Cm_fp_sum")


def prepare_vehicle(fixed: dict[str, Any], defaults: Mapping[str, Any]) -> dict[str, Any]:
    """Derive μ, k² and the sums from ``structure`` and ``aerodynamics`` (in place).

    Rules: ``structure`` and ``aerodynamics`` go together; ``stations`` (the
    paper's nondimensional description) is refused with them; every derived
    parameter must be left out (neither set nor swept).  Errors name the path.
    """
    structure = structure_of(fixed)
    aerodynamics = fixed.get("aerodynamics")
    if structure is None and aerodynamics is None:
        return fixed
    if structure is None:
        raise ValueError("parameters.aerodynamics: needs parameters.structure; expected both "
                         "or neither")
    if aerodynamics is None:
        raise ValueError("parameters.structure: needs parameters.aerodynamics (air_density, "
                         "reference_area, stations) for spinning-rocket; expected both")
    if fixed.get("stations"):
        raise ValueError("parameters.stations: the structure and aerodynamics give the mode "
                         "and the sums; expected no stations")
    for name in DERIVED:
        if name not in fixed:
            raise ValueError(f"sweep.{name}: derived from the structure; expected no sweep of "
                             "it with a structure")
        if fixed[name] != defaults[name]:
            raise ValueError(f"parameters.{name}: derived from the structure and aerodynamics; "
                             "expected it left out")
    mode = first_bending_mode(structure)
    for index, station in enumerate(aerodynamics.stations):
        if not 0.0 <= station.position <= structure.length:
            raise ValueError(f"parameters.aerodynamics.stations[{index}].position: expected a "
                             f"station on the body, 0 .. {structure.length!r}; got "
                             f"{station.position!r}")
    positions = np.array([s.position for s in aerodynamics.stations])
    lift = np.array([s.CL for s in aerodynamics.stations])
    arm = (mode.centre_of_mass - positions) / mode.length
    moment = np.array([s.CL * d if s.Cm is None else s.Cm
                       for s, d in zip(aerodynamics.stations, arm, strict=True)])
    fixed.update(tomita_station_sums(mode, positions, lift, moment))
    fixed["mu"] = density_ratio(mode, aerodynamics.air_density, aerodynamics.reference_area)
    fixed["gyration_sq"] = mode.gyration_sq
    return fixed


def nondimensional_points(points: Mapping[str, Any]) -> Mapping[str, Any]:
    """``points`` with speed [m/s] -> U/(ω_B l) and spin [rad/s] -> P/ω_B (copies)."""
    mode = bending_mode(points)
    if mode is None:
        return points
    out = dict(points)
    if "speed" in out:
        out["speed"] = np.asarray(out["speed"], dtype=float) / speed_scale(mode)
    if "spin" in out:
        out["spin"] = np.asarray(out["spin"], dtype=float) / mode.angular_frequency
    return out


def speed_scale(mode: BendingMode) -> float:
    """ω_B l [m/s]: the unit of the nondimensional speed."""
    return mode.angular_frequency * mode.length


def axis_coordinates(values: Mapping[str, Any], axes: Mapping[str, np.ndarray]
                     ) -> list[Coordinate]:
    """Unit-bearing coordinates for the speed and spin axes (structure only)."""
    if bending_mode(values) is None:
        return []
    described = {"speed": ("m s-1", "flight speed U"), "spin": ("rad s-1", "spin rate P")}
    return [Coordinate(name, np.asarray(axes[name]), *described[name])
            for name in described if name in axes]


def vehicle_attributes(mode: BendingMode) -> dict[str, float]:
    """Root attributes of a structure case: the mode and the scales of the axes."""
    return {
        "bending_frequency": mode.angular_frequency,  # ω_B [rad/s]
        "speed_scale": speed_scale(mode),  # ω_B l [m/s]
        "spin_scale": mode.angular_frequency,  # ω_B [rad/s]
        "generalised_mass": mode.generalised_mass,  # [kg], = M (Tomita Eq. 14)
        "centre_of_mass": mode.centre_of_mass,  # [m] from the nose
        "reference_length": mode.length,  # [m]
    }

"""SI units of a ``structure`` case: conversions at the analyses' boundaries.

With a ``structure`` the case file speaks SI — ``thrust`` in N,
``forcing_frequency`` in Hz — while every routine below the analyses works in
the nondimensional quantities of the uniform model with the structure's
references (``docs/models/structure.md``): T̄ = T l²/EI_ref, Ω̄ = 2πf/ω_ref.
Without a structure nothing is converted.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from stabmap.models.base import Coordinate
from stabmap.models.beam_thrust.parameters import STRUCTURE_MODULE

if TYPE_CHECKING:
    from stabmap.models.structure import StructureModel


def structure_model(values: Mapping[str, Any]) -> StructureModel | None:
    """The finite-element model of the case's structure, or None (uniform beam)."""
    module = sys.modules.get(STRUCTURE_MODULE)
    if module is None:  # no structure was validated: a uniform beam
        return None
    structure = module.structure_of(values)
    return module.build(structure) if structure is not None else None


def nondimensional_points(points: Mapping[str, Any]) -> Mapping[str, Any]:
    """``points`` with thrust [N] -> T̄ and forcing_frequency [Hz] -> Ω̄ (copies)."""
    model = structure_model(points)
    if model is None:
        return points
    out = dict(points)
    if "thrust" in out:
        out["thrust"] = np.asarray(out["thrust"], dtype=float) / model.reference_thrust
    if "forcing_frequency" in out:
        out["forcing_frequency"] = (2.0 * np.pi * np.asarray(out["forcing_frequency"],
                                                             dtype=float)
                                    / model.reference_frequency)
    return out


def thrust_to_newton(model: StructureModel, thrust: np.ndarray) -> np.ndarray:
    """T = T̄ EI_ref/l² [N]."""
    return np.asarray(thrust, dtype=float) * model.reference_thrust


def frequency_to_hertz(model: StructureModel, frequency: np.ndarray) -> np.ndarray:
    """f = Ω̄ ω_ref/2π [Hz] from a frequency in units of ω_ref."""
    return np.asarray(frequency, dtype=float) * model.reference_frequency / (2.0 * np.pi)


def axis_coordinates(values: Mapping[str, Any], axes: Mapping[str, np.ndarray]
                     ) -> list[Coordinate]:
    """Unit-bearing coordinates for the thrust and forcing_frequency axes (structure only)."""
    if structure_model(values) is None:
        return []
    described = {"thrust": ("N", "constant thrust T0"),
                 "forcing_frequency": ("Hz", "thrust pulsation frequency f = Omega/(2 pi)")}
    return [Coordinate(name, np.asarray(axes[name]), *described[name])
            for name in described if name in axes]


def reference_attributes(model: StructureModel) -> dict[str, float]:
    """Root attributes naming the references of the nondimensional outputs."""
    return {
        "reference_bending_stiffness": model.reference_stiffness,  # N m^2
        "reference_mass_per_length": model.reference_mass,  # kg/m
        "reference_length": model.length,  # m
        "reference_thrust": model.reference_thrust,  # N, EI_ref/l^2
        "reference_frequency": model.reference_frequency,  # rad/s
        "total_mass": model.total_mass,  # kg
        "centre_of_mass": model.centre_of_mass,  # m from the nose
    }


def root_frequency(model: StructureModel, omega_sq: np.ndarray) -> np.ndarray:
    """ω_ref |Re √(ω̄²)| / 2π [Hz]: the oscillation frequency of each root (0 if divergent)."""
    with np.errstate(invalid="ignore"):
        root = np.sqrt(np.asarray(omega_sq, dtype=complex))
    return model.reference_frequency * np.abs(root.real) / (2.0 * np.pi)

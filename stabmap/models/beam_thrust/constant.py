"""The ``constant`` analysis: frequencies ω̄² against thrust (Beal 1965, Part I, Figs. 2–5)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from stabmap.models.base import (
    STABLE_FLAGS,
    STATUS_NONFINITE,
    STATUS_OK,
    Analysis,
    Coordinate,
    Finalized,
    Variable,
)
from stabmap.models.beam_thrust.basis import _group_by_modes, basis_of, coordinate_count
from stabmap.models.beam_thrust.events import MECHANISM_FLAGS
from stabmap.models.beam_thrust.intervals import stability_intervals
from stabmap.models.beam_thrust.parameters import CONSTANT_PARAMETERS, MAX_MODES, MODEL, prepare
from stabmap.models.beam_thrust.spectrum import constant_thrust_spectrum
from stabmap.models.beam_thrust.units import (
    axis_coordinates,
    nondimensional_points,
    reference_attributes,
    root_frequency,
    structure_model,
    thrust_to_newton,
)
from stabmap.numerics.eigen import track_modes


def _mode_count(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray]) -> int:
    """Largest m = N + 1 (+1 shear-enriched) over the grid."""
    modes = int(np.max(axes["modes"])) if "modes" in axes else int(fixed["modes"])
    return coordinate_count(modes, basis_of(fixed))


def _constant_outputs(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                      solver: Any) -> list[Variable]:
    # with a structure the unit is omega_ref (docs/models/structure.md)
    unit = "omega_ref" if fixed.get("structure") is not None else "omega_1"
    return [
        Variable("omega_sq_real", "1", f"real part of squared frequency (omega/{unit})^2",
                 dims=("mode",), allow_nonfinite=True),
        Variable("omega_sq_imag", "1", f"imaginary part of squared frequency (omega/{unit})^2",
                 dims=("mode",), allow_nonfinite=True),
        Variable("stable", "1", f"every vibratory (omega/{unit})^2 real and positive",
                 dtype="int8", fill=0, flags=STABLE_FLAGS),
    ]


def _mode_coordinate(count: int) -> Coordinate:
    return Coordinate("mode", np.arange(count, dtype=np.int32), "1",
                      "eigenvalue curve index from 0 (ascending at the first thrust sample)")


def _constant_coordinates(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                          solver: Any) -> list[Coordinate]:
    # Chunks cannot know the grid's largest N, so evaluate pads every point to
    # MAX_MODES + 1 (+1 shear-enriched) slots and finalize trims to the grid's
    # largest m.
    return [_mode_coordinate(coordinate_count(MAX_MODES, basis_of(fixed))),
            *axis_coordinates(fixed, axes)]


def _constant_evaluate(points: Mapping[str, np.ndarray], solver: Any) -> dict[str, np.ndarray]:
    points = nondimensional_points(points)  # a structure's thrust in N -> T̄
    thrust = np.asarray(points["thrust"], dtype=float)
    n = thrust.shape[0]
    basis = basis_of(points)
    values = np.full((n, coordinate_count(MAX_MODES, basis)), np.nan + 0j)
    stable = np.zeros(n, dtype=np.int8)
    for modes, index in _group_by_modes(points["modes"]):
        spectrum = constant_thrust_spectrum(
            modes, thrust[index], points["control_gain"][index], points["sensor_station"][index],
            basis=basis,
        )
        values[index, : coordinate_count(modes, basis)] = spectrum.values
        stable[index] = spectrum.stable
    status = np.where(np.isfinite(values[:, 0]), STATUS_OK, STATUS_NONFINITE).astype(np.int8)
    return {
        "omega_sq_real": values.real,
        "omega_sq_imag": values.imag,
        "stable": stable,
        "status": status,
    }


def _constant_finalize(axes: Mapping[str, np.ndarray], fixed: Mapping[str, Any], solver: Any,
                       grid: Mapping[str, np.ndarray], evaluate: Any) -> Finalized:
    count = _mode_count(fixed, axes)
    values = (grid["omega_sq_real"] + 1j * grid["omega_sq_imag"])[..., :count]
    names = list(axes)
    if "thrust" in names and len(axes["thrust"]) > 1:
        values = track_modes(values, axis=names.index("thrust"))
    descriptions = [d for d in _constant_outputs(fixed, axes, solver) if d.dims == ("mode",)]
    variables = {"omega_sq_real": np.ascontiguousarray(values.real),
                 "omega_sq_imag": np.ascontiguousarray(values.imag)}
    attributes: dict[str, Any] = {
        "euler_load": float(np.pi**2),
    }
    model = structure_model(fixed)
    thrust = np.asarray(axes.get("thrust", []), dtype=float)
    if model is not None:
        # SI outputs beside the nondimensional ones (docs/models/structure.md)
        del attributes["euler_load"]  # the uniform beam's π² is no limit of a structure
        attributes.update(reference_attributes(model))
        variables["frequency"] = root_frequency(model, values)
        descriptions.append(Variable(
            "frequency", "Hz", "frequency of each root, omega_ref Re sqrt((omega/omega_ref)^2)"
            "/(2 pi) (0: divergent)", dims=("mode",), allow_nonfinite=True))
        thrust = thrust / model.reference_thrust
    if thrust.size > 1 and np.all(np.diff(thrust) > 0):
        others = [name for name in names if name != "thrust"]
        critical, mechanism = _critical_along_thrust(axes, fixed, others, thrust)
        variables.update({"critical_thrust": critical, "mechanism": mechanism})
        descriptions += [
            Variable("critical_thrust", "1",
                     "critical thrust T0 l^2/EI located within the thrust axis (NaN: none)",
                     dims=tuple(others), grid=False, allow_nonfinite=True),
            Variable("mechanism", "1", "mechanism at the critical thrust",
                     dims=tuple(others), dtype="int8", grid=False, fill=0,
                     flags=MECHANISM_FLAGS),
        ]
        if model is not None:
            variables["critical_thrust_nondimensional"] = critical
            variables["critical_thrust"] = thrust_to_newton(model, critical)
            descriptions[-2] = Variable(
                "critical_thrust", "N", "critical thrust T0 located within the thrust axis "
                "(NaN: none)", dims=tuple(others), grid=False, allow_nonfinite=True)
            descriptions.append(Variable(
                "critical_thrust_nondimensional", "1", "critical thrust T0 l^2/EI_ref",
                dims=tuple(others), grid=False, allow_nonfinite=True))
    return Finalized(variables=variables, descriptions=descriptions,
                     coordinates=[_mode_coordinate(count)], attributes=attributes)


def _critical_along_thrust(axes: Mapping[str, np.ndarray], fixed: Mapping[str, Any],
                           others: list[str], thrust: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """First onset of instability within the swept thrust range, located to 1e-10."""
    shape = tuple(len(axes[name]) for name in others)
    mesh = np.meshgrid(*[np.asarray(axes[name]) for name in others], indexing="ij")
    values = {name: grid.ravel() for name, grid in zip(others, mesh, strict=True)}
    size = int(np.prod(shape, dtype=int))

    def column(name: str) -> np.ndarray:
        return values[name] if name in values else np.full(size, fixed[name])

    modes = column("modes").astype(int)
    gain = column("control_gain").astype(float)
    station = column("sensor_station").astype(float)
    basis = basis_of(fixed)
    critical = np.full(size, np.nan)
    mechanism = np.zeros(size, dtype=np.int8)
    for count, index in _group_by_modes(modes):
        found = stability_intervals(count, gain[index], station[index], thrust, rtol=1e-10,
                                    max_intervals=1, max_events=1, basis=basis)
        critical[index] = found["critical_thrust"]
        mechanism[index] = found["mechanism"]
    return critical.reshape(shape), mechanism.reshape(shape)


CONSTANT = Analysis(
    model=MODEL,
    name="constant",
    parameters=CONSTANT_PARAMETERS,
    prepare=prepare,
    outputs=_constant_outputs,
    coordinates=_constant_coordinates,
    evaluate=_constant_evaluate,
    finalize=_constant_finalize,
    finalize_stage="locating critical thrusts",
    description=(
        "Squared frequencies (omega/omega_1)^2 = eigenvalues of F under constant thrust "
        "(Beal 1965, Eq. 22), curves tracked continuously along the thrust axis; "
        "stable = every vibratory root real and positive."
    ),
)

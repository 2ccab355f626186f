"""A real, non-uniform vehicle: the ``structure`` parameter and its reductions.

Shared by ``beam-thrust`` and ``spinning-rocket``.  The user describes the body
in SI units — bending stiffness EI(x), mass per length m(x) and optionally axial
stiffness EA(x), linear between stations, plus point masses with rotary inertia
— and this module turns it into

- finite-element matrices (Hermite beam, quadratic bar; see
  :mod:`stabmap.numerics.beam_elements`);
- its free-free modes, centre of mass and radius of gyration;
- the nondimensional Galerkin arrays of Beal's thrusted free-free beam
  projected on the structure's own modes (:func:`thrust_projection`), in the
  same form and coordinate order as the uniform model, so that a uniform
  structure reproduces it.

Reference quantities (``docs/models/structure.md``): length l, EI_ref = the
length-mean of EI, m_ref = total mass / l (point masses included); thrust
T̄ = T l²/EI_ref; frequencies ω̄ = ω/ω_ref with ω_ref = λ1² √(EI_ref/(m_ref l⁴))
(λ1 = 4.7300, the first free-free root): for a uniform beam ω_ref = ω1.

Pure: no file I/O, no case loader.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Annotated, Any

import numpy as np
import pydantic
from pydantic_core import InitErrorDetails, PydanticCustomError, ValidationError

from stabmap.numerics.beam_elements import (
    BarMatrices,
    BeamMatrices,
    PiecewiseLinear,
    PointMasses,
    assemble_bar,
    assemble_beam,
    bar_axial_force,
    bar_free_free_frequencies,
    beam_free_free_modes,
    beam_static_deflection,
    load_fraction_ahead,
    refined_mesh,
)
from stabmap.numerics.beam_modes import free_free_eigenvalues
from stabmap.numerics.threads import one_blas_thread, single_thread

LAMBDA1 = float(free_free_eigenvalues(1)[0])
LAMBDA1_4 = LAMBDA1**4

#: Default element count of the finite-element mesh (plus a node at every
#: station and point mass).  Measured in docs/models/structure.md: the
#: critical thrust and the lowest frequencies change < 1e-7 from 240 to 480.
DEFAULT_ELEMENTS = 240

#: Default number of the structure's own free-free modes in the Galerkin basis
#: (with the end-shear attachment function): converged to < 1e-5 (docs table).
DEFAULT_MODES = 24


# --------------------------------------------------------------------------
# Schema
# --------------------------------------------------------------------------

#: Largest ratio accepted between the values of one coefficient (and between a
#: point mass and the distributed mass): beyond it the finite-element matrices
#: are too ill-conditioned for the 1e-5 convergence promise (a real vehicle
#: spans a factor ~10-100).
MAX_SPREAD = 1.0e6

#: Most stations (and point masses): each is a mesh node, and the dense
#: finite-element matrices grow with the square of the node count.
MAX_STATIONS = 200

#: Largest magnitude of any number of a structure: keeps every matrix entry
#: (EI/h³, m h, ...) and their products far from overflow.
MAX_VALUE = 1.0e30


class PointMass(pydantic.BaseModel):
    """A concentrated mass on the axis: engine, payload, tank, ballast."""

    # validators built on first use (a few ms each): most cases give no structure
    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                                       strict=True, defer_build=True)

    station: float
    mass: float = pydantic.Field(ge=0.0, le=MAX_VALUE)
    rotary_inertia: float = pydantic.Field(0.0, ge=0.0, le=MAX_VALUE)


def _fail(location: tuple[Any, ...], expected: str, got: Any) -> ValidationError:
    """A ValidationError at ``location`` whose message reads ``expected ...; got ...``."""
    error = PydanticCustomError("structure", "{expected}", {"expected": expected})
    return ValidationError.from_exception_data(
        "Structure", [InitErrorDetails(type=error, loc=location, input=got)])


class Structure(pydantic.BaseModel):
    """The ``structure`` parameter: a non-uniform free-free body in SI units.

    Attributes
    ----------
    length
        l, from the nose (x = 0) to the engine gimbal (x = l) [m].
    stations
        Ascending stations x_i, first 0, last l [m].
    bending_stiffness
        EI at the stations, > 0, linear between them [N m²].
    mass_per_length
        m at the stations, > 0, linear between them [kg/m].
    axial_stiffness
        EA at the stations, > 0 [N]; optional (longitudinal dynamics).
    point_masses
        Concentrated masses on [0, l].
    """

    # strict: `true` is not a length nor '8.0' a number (lax pydantic read
    # them as 1.0 and 8.0); an integer is a float (YAML writes 1 for 1.0)
    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                                       strict=True, defer_build=True)

    length: float = pydantic.Field(gt=0.0, le=MAX_VALUE)
    stations: list[float] = pydantic.Field(min_length=2, max_length=MAX_STATIONS)
    bending_stiffness: list[Annotated[float, pydantic.Field(gt=0.0, le=MAX_VALUE)]]
    mass_per_length: list[Annotated[float, pydantic.Field(gt=0.0, le=MAX_VALUE)]]
    axial_stiffness: list[Annotated[float, pydantic.Field(gt=0.0, le=MAX_VALUE)]] | None = None
    point_masses: list[PointMass] = pydantic.Field(default_factory=list,
                                                   max_length=MAX_STATIONS)

    @pydantic.model_validator(mode="after")
    def _consistent(self) -> Structure:
        stations, length = self.stations, self.length
        if stations[0] != 0.0:
            raise _fail(("stations", 0), "the first station at the nose, 0.0", stations[0])
        for i in range(1, len(stations)):
            if not stations[i] > stations[i - 1]:
                raise _fail(("stations", i), f"ascending stations, > {stations[i - 1]!r}",
                            stations[i])
        last = len(stations) - 1
        # the last station is the gimbal: equal to length up to rounding of a typed value
        if abs(stations[last] - length) > 1e-9 * length:
            raise _fail(("stations", last), f"the last station at the gimbal, length = "
                        f"{length!r}", stations[last])
        for name in ("bending_stiffness", "mass_per_length", "axial_stiffness"):
            values = getattr(self, name)
            if values is not None and len(values) != len(stations):
                raise _fail((name,), f"{len(stations)} values, one per station",
                            len(values))
        for name in ("bending_stiffness", "mass_per_length", "axial_stiffness"):
            values = getattr(self, name)
            if values is None:
                continue
            largest = max(values)
            for i, value in enumerate(values):
                if value * MAX_SPREAD < largest:
                    raise _fail((name, i), f"a value within a factor {MAX_SPREAD:g} of the "
                                f"largest, {largest!r}", value)
        distributed = sum(0.5 * (a + b) * (x1 - x0) for a, b, x0, x1 in zip(
            self.mass_per_length[:-1], self.mass_per_length[1:], stations[:-1], stations[1:],
            strict=True))
        for i, point in enumerate(self.point_masses):
            if not 0.0 <= point.station <= length:
                raise _fail(("point_masses", i, "station"),
                            f"a station on the body, 0 .. {length!r}", point.station)
            if point.mass > MAX_SPREAD * distributed:
                raise _fail(("point_masses", i, "mass"), f"at most {MAX_SPREAD:g} times the "
                            f"distributed mass, {distributed!r} kg", point.mass)
            if point.rotary_inertia > MAX_SPREAD * distributed * length**2:
                raise _fail(("point_masses", i, "rotary_inertia"), f"at most {MAX_SPREAD:g} "
                            f"times M l^2 of the distributed mass, "
                            f"{distributed * length**2!r} kg m^2", point.rotary_inertia)
        return self


# --------------------------------------------------------------------------
# Finite-element model of a structure
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class StructureModel:
    """Finite-element model and mass properties of a :class:`Structure`.

    Attributes
    ----------
    structure
        The validated description.
    beam
        Hermite beam matrices on the refined mesh.
    bar
        Quadratic bar matrices, or None without ``axial_stiffness``.
    total_mass
        M [kg], distributed plus point masses.
    centre_of_mass
        x_cg from the nose [m].
    pitch_inertia
        I_cg = ∫ m (x − x_cg)² + Σ m_k (x_k − x_cg)² + Σ J_k [kg m²].
    reference_stiffness, reference_mass, length
        EI_ref = (1/l) ∫ EI dx [N m²], m_ref = M/l [kg/m], l [m].
    """

    structure: Structure
    beam: BeamMatrices
    bar: BarMatrices | None
    total_mass: float
    centre_of_mass: float
    pitch_inertia: float
    reference_stiffness: float
    reference_mass: float
    length: float

    @property
    def reference_frequency(self) -> float:
        """ω_ref = λ1² √(EI_ref/(m_ref l⁴)) [rad/s]: ω1 of the uniform reference beam."""
        return LAMBDA1**2 * float(np.sqrt(self.reference_stiffness
                                          / (self.reference_mass * self.length**4)))

    @property
    def reference_thrust(self) -> float:
        """EI_ref/l² [N]: the thrust unit of T̄ = T l²/EI_ref."""
        return self.reference_stiffness / self.length**2

    @property
    def gyration_radius(self) -> float:
        """k = √(I_cg/M) [m]."""
        return float(np.sqrt(self.pitch_inertia / self.total_mass))

    def rigid_modes(self) -> np.ndarray:
        """Translation (w = 1) and rotation about the C.G. (w = x − x_cg), DOF vectors (d, 2).

        They are M-orthogonal (the C.G. definition), and K annihilates both.
        """
        nodes = self.beam.nodes
        out = np.zeros((self.beam.size, 2))
        out[0::2, 0] = 1.0
        out[0::2, 1] = nodes - self.centre_of_mass
        out[1::2, 1] = 1.0
        return out

    def load_fraction(self, x: np.ndarray) -> np.ndarray:
        """p(x) = mass ahead of x / M (rigid-body axial force per unit thrust) [-]."""
        return load_fraction_ahead(x, _coefficient(self.structure, "mass_per_length"),
                                   _point_masses(self.structure))

    def free_free_modes(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Lowest ``count`` elastic modes: ω² [rad²/s²] (count,), shapes (d, count), φᵀMφ = I."""
        with single_thread():  # LAPACK's SVD on two threads: other bits
            return beam_free_free_modes(self.beam, count, self.rigid_modes())

    def axial_frequencies(self, count: int) -> np.ndarray:
        """Lowest ``count`` free-free longitudinal frequencies ω_L [rad/s] (needs EA)."""
        if self.bar is None:
            raise ValueError("structure.axial_stiffness: needed for longitudinal frequencies")
        with single_thread():
            return bar_free_free_frequencies(self.bar, count)


def _coefficient(structure: Structure, name: str) -> PiecewiseLinear:
    return PiecewiseLinear(np.asarray(structure.stations, dtype=float),
                           np.asarray(getattr(structure, name), dtype=float))


def _point_masses(structure: Structure) -> PointMasses:
    points = structure.point_masses
    return PointMasses(np.array([p.station for p in points], dtype=float),
                       np.array([p.mass for p in points], dtype=float),
                       np.array([p.rotary_inertia for p in points], dtype=float))


def breakpoints(structure: Structure) -> np.ndarray:
    """Stations and point-mass stations: every place a coefficient or P(x) has a kink or jump."""
    return np.unique(np.r_[np.asarray(structure.stations, dtype=float),
                           [p.station for p in structure.point_masses]])


def build(structure: Structure, elements: int = DEFAULT_ELEMENTS) -> StructureModel:
    """Assemble the finite-element model and mass properties of ``structure``.

    Parameters
    ----------
    structure
        Validated description.
    elements
        Target element count (a node at every station and point mass besides).

    Returns
    -------
    StructureModel
    """
    return _build(structure.model_dump_json(), int(elements))


@lru_cache(maxsize=16)
@one_blas_thread
def _build(text: str, elements: int) -> StructureModel:
    # cached by the JSON text: a Structure holds lists and is not hashable
    structure = Structure.model_validate_json(text)
    length = float(structure.length)
    nodes = refined_mesh(length, breakpoints(structure), elements)
    stiffness = _coefficient(structure, "bending_stiffness")
    mass = _coefficient(structure, "mass_per_length")
    points = _point_masses(structure)
    beam = assemble_beam(nodes, stiffness, mass, points)
    bar = (assemble_bar(nodes, _coefficient(structure, "axial_stiffness"), mass, points)
           if structure.axial_stiffness is not None else None)
    distributed = float(mass.integral(np.asarray(length)))
    first_moment = _moment(mass, length, 1)
    total = distributed + float(points.mass.sum())
    centre = (first_moment + float(points.mass @ points.position)) / total
    inertia = (_moment(mass, length, 2) - 2 * centre * first_moment + centre**2 * distributed
               + float(points.mass @ (points.position - centre) ** 2)
               + float(points.rotary_inertia.sum()))
    reference_stiffness = float(stiffness.integral(np.asarray(length))) / length
    return StructureModel(structure=structure, beam=beam, bar=bar, total_mass=total,
                          centre_of_mass=centre, pitch_inertia=inertia,
                          reference_stiffness=reference_stiffness,
                          reference_mass=total / length, length=length)


def _moment(function: PiecewiseLinear, length: float, power: int) -> float:
    """∫₀ˡ xᵖ f(x) dx, exact (Gauss on each linear piece, degree <= 3)."""
    t, w = np.polynomial.legendre.leggauss(3)
    s = function.stations
    a, b = s[:-1, None], s[1:, None]
    x = 0.5 * (a + b) + 0.5 * (b - a) * t[None, :]
    return float(np.sum(0.5 * (b - a) * w[None, :] * x**power * function(x)))


# --------------------------------------------------------------------------
# Beal's thrusted beam projected on the structure's own modes
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ThrustProjection:
    """Nondimensional Galerkin arrays of the thrusted structure (read-only).

    Coordinates in matrix order (q1..qN[, qS], qB): the structure's elastic
    free-free modes, the end-shear attachment function (``enriched``), the
    rigid rotation about the C.G. last; the rigid translation is eliminated
    (its column is identically zero).  With τ = ω_ref t and T̄ = T l²/EI_ref:

        q'' + [E + T̄ (A + Kθ C(ξ_G))] q = 0.

    Attributes
    ----------
    elastic, axial
        E and A, shape (m, m).
    model
        The finite-element model the projection came from.
    basis
        DOF vectors of (translation, rotation, modes[, attachment]), (d, m+1).
    inverse_mass
        M⁻¹ of the basis (before the translation is eliminated), (m+1, m+1).
    modes, enriched
        N and whether the attachment function is included.
    """

    elastic: np.ndarray
    axial: np.ndarray
    model: StructureModel
    basis: np.ndarray
    inverse_mass: np.ndarray
    modes: int
    enriched: bool

    @property
    def size(self) -> int:
        """Number m of coordinates after the translation is eliminated."""
        return int(self.elastic.shape[0])

    def _scale(self) -> float:
        # one unit of T̄ is EI_ref/l² newtons; F is divided by ω_ref²
        return self.model.reference_thrust / self.model.reference_frequency**2

    def control(self, sensor_station: np.ndarray) -> np.ndarray:
        """C(ξ_G) per unit T̄ and Kθ: M⁻¹ b(l) b'(x_G)ᵀ, shape (n, m, m)."""
        station = np.atleast_1d(np.asarray(sensor_station, dtype=float)) * self.model.length
        left = self.inverse_mass @ (self.model.beam.rows(np.array([self.model.length]))[0]
                                    @ self.basis)
        right = self.model.beam.rows(station, 1) @ self.basis
        full = left[None, :, None] * right[:, None, :] * self._scale()
        return _reduce(full)

    def pulsating_axial(self, axial_force_shape: np.ndarray) -> np.ndarray:
        """B per unit T̄ for an axial force T̄ Φ(x): M⁻¹[b(l) b'(l)ᵀ − ∫ Φ b' b'ᵀ], (n, m, m).

        Parameters
        ----------
        axial_force_shape
            Φ at the beam's Gauss points, shape (n, e, q) (Φ(l) = 1).
        """
        beam = self.model.beam
        end_value = beam.rows(np.array([self.model.length]))[0] @ self.basis
        end_slope = beam.rows(np.array([self.model.length]), 1)[0] @ self.basis
        shape = np.asarray(axial_force_shape, dtype=float)
        count = self.basis.shape[1]
        with np.errstate(invalid="ignore", over="ignore"):
            # ∫ Φ b_i' b_j' = Σ_points Φ w b_i' b_j' (exact for the element slopes)
            geometric = (shape.reshape(shape.shape[0], -1) @ self._slope_products).reshape(
                shape.shape[0], count, count)
            full = self.inverse_mass @ (np.outer(end_value, end_slope)[None] - geometric)
        return _reduce(full * self._scale())

    @cached_property
    def _slope_products(self) -> np.ndarray:
        """w_p b_i'(x_p) b_j'(x_p) at every Gauss point p, shape (points, m+1 squared)."""
        beam = self.model.beam
        slope = beam.rows(beam.gauss_points.ravel(), 1) @ self.basis  # (points, m+1)
        weights = beam.gauss_weights.ravel()
        return (weights[:, None, None] * slope[:, :, None] * slope[:, None, :]).reshape(
            weights.size, -1)

    def axial_force_shape(self, forcing_frequency: np.ndarray) -> np.ndarray:
        """Φ at the Gauss points for circular forcing frequencies Ω [rad/s], (n, e, q).

        Rigid-body distribution p(x) without ``axial_stiffness``, otherwise the
        forced longitudinal response of the non-uniform bar (inf at an axial
        resonance).
        """
        forcing_frequency = np.atleast_1d(np.asarray(forcing_frequency, dtype=float))
        points = self.model.beam.gauss_points
        if self.model.bar is None:
            rigid = self.model.load_fraction(points)
            return np.broadcast_to(rigid, forcing_frequency.shape + rigid.shape).copy()
        return bar_axial_force(self.model.bar, forcing_frequency, points)


def _reduce(full: np.ndarray) -> np.ndarray:
    """Drop the translation and move the rotation last: (t, r, q...) -> (q..., r)."""
    m = full.shape[-1]
    order = np.r_[2:m, 1]
    return full[..., order[:, None], order[None, :]]


def attachment_function(model: StructureModel, basis: np.ndarray, at: float) -> np.ndarray:
    """Static deflection under a unit lateral force at ``at`` with inertia relief.

    Returned M-orthogonal to ``basis`` and M-normalised, shape (d,).

    Notes
    -----
    The force is balanced by the rigid-body inertia load (free body) and the
    deflection solved through the stiffness's square root
    (:func:`~stabmap.numerics.beam_elements.beam_static_deflection`, the
    last node held: a solve with K itself erred by eps·cond(K) and moved
    this function by 6e-8 to 3e-6 relative between BLAS kernels).  The
    result is Gram-Schmidt orthogonalised (twice, in the M inner product)
    against the rigid and elastic modes already in the basis, which removes
    its rigid part, then M-normalised.  It carries the end shear no
    free-free mode can, like the uniform model's ``shear-enriched`` ψ.
    """
    beam = model.beam
    rigid = model.rigid_modes()
    force = beam.rows(np.array([at]))[0]
    relief = beam.mass @ rigid @ np.linalg.solve(rigid.T @ beam.mass @ rigid, rigid.T @ force)
    u = beam_static_deflection(beam, force - relief)
    for _ in range(2):
        u = u - basis @ np.linalg.solve(basis.T @ beam.mass @ basis, basis.T @ beam.mass @ u)
    return u / np.sqrt(u @ beam.mass @ u)


def thrust_projection(structure: Structure, modes: int = DEFAULT_MODES,
                      elements: int = DEFAULT_ELEMENTS, enriched: bool = True
                      ) -> ThrustProjection:
    """Galerkin arrays of Beal's equation for ``structure`` on its own free-free modes.

    Parameters
    ----------
    structure
        Validated description.
    modes
        Number N of elastic free-free modes of the structure in the basis.
    elements
        Finite-element mesh size the modes are computed on.
    enriched
        Add the end-shear attachment function (coordinate q_S).

    Returns
    -------
    ThrustProjection

    Notes
    -----
    Weak form (docs/models/structure.md) of

        (EI w'')'' + (P w')' + m ẅ = 0,  P(x) = T p(x),

    with follower thrust T and gimbal angle θ = Kθ w'(x_G) at x = l, point
    masses (mass and rotary inertia) and free ends:

        ∫ EI v''w'' − T ∫ p v'w' + T v(l) w'(l) + T Kθ v(l) w'(x_G)
          + ∫ m v ẅ + Σ (m_k v_k ẅ_k + J_k v'_k ẅ'_k) = 0.

    For a uniform beam (p = ξ) this is Beal's Eqs. (9), (15) and the uniform
    model's ``constant_thrust_matrix``; the jumps of p at the point masses
    need no special treatment in this form.
    """
    return _thrust_projection(structure.model_dump_json(), int(modes), int(elements),
                              bool(enriched))


@lru_cache(maxsize=16)
@one_blas_thread
def _thrust_projection(text: str, modes: int, elements: int,
                       enriched: bool) -> ThrustProjection:
    structure = Structure.model_validate_json(text)
    model = build(structure, elements)
    beam = model.beam
    _, shapes = model.free_free_modes(modes)
    basis = np.concatenate([model.rigid_modes(), shapes], axis=1)
    if enriched:
        basis = np.concatenate(
            [basis, attachment_function(model, basis, model.length)[:, None]], axis=1)
    mass = basis.T @ beam.mass @ basis
    inverse_mass = np.linalg.inv(0.5 * (mass + mass.T))
    omega_ref_sq = model.reference_frequency**2
    # from K's square root, not K: (G b)ᵀ(G b) keeps the attachment function's
    # row and column to round-off (basisᵀ K basis moved them between BLAS kernels)
    root = beam.stiffness_factor @ basis
    stiffness = root.T @ root
    # K annihilates the rigid modes exactly; rounding leaves ~1e-9 of ω² there,
    # which would give the rigid rotation a spurious ω² at T -> 0
    stiffness[:2, :] = 0.0
    stiffness[:, :2] = 0.0
    elastic = inverse_mass @ stiffness / omega_ref_sq
    end = np.array([model.length])
    end_value = beam.rows(end)[0] @ basis
    end_slope = beam.rows(end, 1)[0] @ basis
    geometric = basis.T @ beam.geometric(model.load_fraction(beam.gauss_points)) @ basis
    loads = np.outer(end_value, end_slope) - geometric
    # the thrust load of the rigid rotation is the rigid-body inertia
    # (1/M) M·1: zero in every row but the translation's (the C.G. and the
    # M-orthogonality of the modes), up to rounding, which is removed
    loads[1:, 1] = 0.0
    axial = inverse_mass @ loads
    axial *= model.reference_thrust / omega_ref_sq
    arrays = [elastic, axial, basis, inverse_mass]
    for array in arrays:
        array.flags.writeable = False
    return ThrustProjection(elastic=_reduce(elastic), axial=_reduce(axial), model=model,
                            basis=basis, inverse_mass=inverse_mass, modes=modes,
                            enriched=enriched)


def constant_thrust_matrix(projection: ThrustProjection, thrust: np.ndarray,
                           control_gain: np.ndarray, sensor_station: np.ndarray) -> np.ndarray:
    """F = E + T̄ (A + Kθ C(ξ_G)) for a batch of points, shape (n, m, m).

    Parameters
    ----------
    projection
        From :func:`thrust_projection`.
    thrust
        T̄ = T l²/EI_ref [-], shape (n,).
    control_gain
        Kθ [rad/rad], shape (n,).
    sensor_station
        ξ_G = x_G/l [-], shape (n,).

    Returns
    -------
    numpy.ndarray
        F with eigenvalues ω̄² = (ω/ω_ref)², coordinates (q1..qN[, qS], qB).
    """
    thrust, control_gain, sensor_station = np.broadcast_arrays(
        np.atleast_1d(np.asarray(thrust, dtype=float)),
        np.atleast_1d(np.asarray(control_gain, dtype=float)),
        np.atleast_1d(np.asarray(sensor_station, dtype=float)),
    )
    control = projection.control(sensor_station)
    return projection.elastic[None] + thrust[:, None, None] * (
        projection.axial[None] + control_gain[:, None, None] * control)


# --------------------------------------------------------------------------
# Tomita's spinning elastic rocket: first bending mode and station sums
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BendingMode:
    """The first free-free bending mode in Tomita's normalisation.

    Attributes
    ----------
    angular_frequency
        ω_B [rad/s].
    generalised_mass
        ∫ m f² dx + Σ (m_k f_k² + J_k (df/dx)_k²) [kg]; equal to the total mass
        M by Tomita's normalisation (Eq. 14).
    centre_of_mass
        x_cg from the nose [m].
    gyration_sq
        k² = I_cg/(M l²) [-].
    length
        l [m].
    """

    angular_frequency: float
    generalised_mass: float
    centre_of_mass: float
    gyration_sq: float
    length: float
    _model: StructureModel
    _shape: np.ndarray

    def values(self, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f and f' = df/d(x_T/l) at stations ``position`` [m from the nose].

        Tomita's axis x_T points forward (nose positive arm d ahead of the
        C.G.), the structure's x aft, so f' = −l dw/dx.  Sign: f(nose) > 0.
        """
        position = np.asarray(position, dtype=float)
        beam = self._model.beam
        value = beam.rows(position) @ self._shape
        slope = beam.rows(position, 1) @ self._shape
        return value, -self.length * slope


def first_bending_mode(structure: Structure, elements: int = DEFAULT_ELEMENTS) -> BendingMode:
    """ω_B, f, f', generalised mass, C.G. and k² of ``structure`` (Tomita's Eqs. 14-15).

    Notes
    -----
    Tomita normalises the mode by ``∫ m f² dx = M`` (Eq. 14; point masses and
    their rotary inertia enter the generalised mass as in the finite-element
    mass matrix), so that ``ω_B² = ∫ EI f''² / ∫ m f²`` (Eq. 15).  The sign is
    fixed by f > 0 at the nose.
    """
    return _first_bending_mode(structure.model_dump_json(), int(elements))


@lru_cache(maxsize=16)
@one_blas_thread
def _first_bending_mode(text: str, elements: int) -> BendingMode:
    model = build(Structure.model_validate_json(text), elements)
    omega_sq, shapes = model.free_free_modes(1)
    shape = shapes[:, 0] * np.sqrt(model.total_mass)  # φᵀMφ = 1 -> fᵀMf = M
    if shape[0] < 0.0:
        shape = -shape
    shape.flags.writeable = False
    return BendingMode(angular_frequency=float(np.sqrt(omega_sq[0])),
                       generalised_mass=float(shape @ model.beam.mass @ shape),
                       centre_of_mass=model.centre_of_mass,
                       gyration_sq=model.pitch_inertia / (model.total_mass * model.length**2),
                       length=model.length, _model=model, _shape=shape)


def tomita_station_sums(mode: BendingMode, position: np.ndarray, lift: np.ndarray,
                        moment: np.ndarray | None = None) -> dict[str, float]:
    """Tomita's nine station sums from aerodynamic stations on a structure.

    Parameters
    ----------
    mode
        From :func:`first_bending_mode`.
    position
        Stations x_i from the nose [m], shape (s,).
    lift
        C_Li [-], shape (s,).
    moment
        C_mi [-] about the C.G.; default C_Li d_i with the arm
        d_i = (x_cg − x_i)/l ahead of the C.G.

    Returns
    -------
    dict
        ``CL_sum``, ``Cm_sum``, ``Cm_d_sum``, ``CL_f_sum``, ``CL_fp_sum``,
        ``CL_ffp_sum``, ``CL_f2_sum``, ``Cm_f_sum``, ``Cm_fp_sum`` (the
        spinning-rocket parameters, Tomita's Eqs. 23).
    """
    position = np.asarray(position, dtype=float)
    lift = np.asarray(lift, dtype=float)
    arm = (mode.centre_of_mass - position) / mode.length
    moment = lift * arm if moment is None else np.asarray(moment, dtype=float)
    f, fp = mode.values(position)
    return {
        "CL_sum": float(lift.sum()), "Cm_sum": float(moment.sum()),
        "Cm_d_sum": float(moment @ arm), "CL_f_sum": float(lift @ f),
        "CL_fp_sum": float(lift @ fp), "CL_ffp_sum": float(lift @ (f * fp)),
        "CL_f2_sum": float(lift @ f**2), "Cm_f_sum": float(moment @ f),
        "Cm_fp_sum": float(moment @ fp),
    }


def density_ratio(mode: BendingMode, density: float, area: float) -> float:
    """μ = ρ S l / (2 M) [-] from air density ρ [kg/m³] and reference area S [m²]."""
    return float(density * area * mode.length / (2.0 * mode.generalised_mass))


# --------------------------------------------------------------------------
# Units of a structure case (used by the beam-thrust analyses)
# --------------------------------------------------------------------------


def pulsating_thrust_matrix(projection: ThrustProjection, thrust: np.ndarray,
                            control_gain: np.ndarray, sensor_station: np.ndarray,
                            forcing_frequency: np.ndarray) -> np.ndarray:
    """G of ``q'' + (F + γ cos(Ω̄τ) G) q = 0`` for a structure, shape (n, m, m).

    Parameters
    ----------
    projection
        From :func:`thrust_projection`.
    thrust, control_gain, sensor_station
        T̄0, Kθ, ξ_G as :func:`constant_thrust_matrix`, shape (n,).
    forcing_frequency
        Ω̄ = Ω/ω_ref [-], shape (n,).

    Returns
    -------
    numpy.ndarray
        G = T̄0 [B(Ω) + Kθ C(ξ_G)], B from the axial-force shape Φ of
        :meth:`ThrustProjection.axial_force_shape` (rigid-body distribution
        without ``axial_stiffness``, forced longitudinal response with it);
        inf/nan at an axial resonance (the caller records it as singular).
    """
    thrust, control_gain, sensor_station, forcing_frequency = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(a, dtype=float))
          for a in (thrust, control_gain, sensor_station, forcing_frequency)))
    omega = forcing_frequency * projection.model.reference_frequency
    shape = projection.axial_force_shape(omega)
    with np.errstate(invalid="ignore", over="ignore"):
        loads = projection.pulsating_axial(shape) + control_gain[:, None, None] * (
            projection.control(sensor_station))
        return thrust[:, None, None] * loads


def axial_resonance(projection: ThrustProjection, forcing_frequency: np.ndarray,
                    tolerance: float) -> np.ndarray:
    """True where Ω̄ is within ``tolerance`` (relative) of an axial natural frequency.

    Always False without ``axial_stiffness`` (a longitudinally rigid body).
    """
    forcing_frequency = np.atleast_1d(np.asarray(forcing_frequency, dtype=float))
    if projection.model.bar is None:
        return np.zeros(forcing_frequency.shape, dtype=bool)
    natural = projection.model.axial_frequencies(
        min(64, projection.model.bar.mass.shape[0] - 1)) / projection.model.reference_frequency
    distance = np.abs(forcing_frequency[:, None] - natural[None, :])
    return np.any(distance <= tolerance * natural[None, :], axis=1)


@dataclass(frozen=True)
class StructureBasis:
    """The Galerkin basis of a structure case, as the beam-thrust routines take ``basis``.

    Hashable (the structure as JSON text), so it stands where the uniform model
    passes a basis name; :meth:`projection` gives the arrays for N modes.

    Attributes
    ----------
    text
        ``Structure.model_dump_json()``.
    enriched
        Include the end-shear attachment function (coordinate q_S).
    elements
        Finite-element mesh size.
    """

    text: str
    enriched: bool = True
    elements: int = DEFAULT_ELEMENTS

    @classmethod
    def of(cls, structure: Structure) -> StructureBasis:
        """The default (converged) basis of ``structure``."""
        return cls(structure.model_dump_json())

    @property
    def extra_functions(self) -> int:
        """Trial functions beyond rigid + modes (the attachment function)."""
        return int(self.enriched)

    def projection(self, modes: int) -> ThrustProjection:
        """The Galerkin arrays with ``modes`` of the structure's own free-free modes."""
        return _thrust_projection(self.text, int(modes), self.elements, self.enriched)


def structure_of(values: Mapping[str, Any]) -> Structure | None:
    """The case's structure (or None), also from a broadcast object array of it."""
    structure = values.get("structure")
    if isinstance(structure, np.ndarray):  # a batch filled by broadcasting the fixed value
        structure = structure.flat[0] if structure.size else None
    return structure if isinstance(structure, Structure) else None

"""Two-degree-of-freedom (roll–pitch) wing rock: equations, MTS theory, simulation.

State ``x = (φ, φ̇, θ, θ̇)``: roll angle [rad], roll rate [rad/s], pitch angle
[rad], pitch rate [rad/s], perturbations from the nominal attitude at angle of
attack α0.  Batched: every function takes arrays over the leading axis of grid
points (one α0 per point).

Equations of motion (paper Eqs. 12–14, exact 2×2 inverse)::

    [1      n1 φ          ] [φ̈]   [f̂1]     f̂1 = Q̄1 − n1 φ̇ θ̇ + (n1/n3) φ θ̇²
    [n2 φ   1 + (n2/n3) φ²] [θ̈] = [f̂2],    f̂2 = Q̄2 − n2 φ̇² − 2 (n2/n3) φ φ̇ θ̇

with n1 = Ixz/Ixx, n2 = Ixz/Iyy, n3 = Ixz/Izz, generalized forces
Q̄1 = q̄ S b C_l / Ixx, Q̄2 = q̄ S c C_m / Iyy [1/s²], q̄ = ρV²/2, and the
kinematics of Eq. (11): β = φ sin α0, β̇ = φ̇ sin α0, p = φ̇, q = θ̇, α = θ,
α̇ = θ̇.  C_l and C_m are polynomial data (:mod:`stabmap.models.wing_rock_aero`).

The cubic model of Eq. (16) is obtained from these equations by exact
truncated polynomial expansion (:mod:`stabmap.numerics.polynomial_expansion`),
never transcribed from the paper's Appendix A (which has misprints, see
``docs/models/wing_rock.md``).  The multiple-time-scales (MTS) amplitude and
phase equations (Eqs. 30, 33, 34) are re-derived by averaging; the printed
p3, p4, q3 and q4 carry misprints that are corrected here.

References
----------
"Analysis of the Two-Degree-of-Freedom Wing Rock in Advanced Aircraft"
(the source paper; its OCR text is the project seed ``001_5902ea7ec39d67da.txt``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pydantic

from stabmap.models.base import (
    STATUS_DIVERGED,
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    STATUS_SINGULAR,
    Analysis,
    Coordinate,
    Finalized,
    Parameter,
    Variable,
)
from stabmap.models.wing_rock_aero import (
    DEFAULT_PRESET,
    AeroModel,
    AeroSpecification,
    resolve_aero,
)
from stabmap.numerics.brackets import brent_batched, find_brackets
from stabmap.numerics.polynomial_expansion import Polynomial, inverse_one_plus

NVARS = 4  # (φ, φ̇, θ, θ̇)

# Monomials of Eq. (16) as exponents of (φ, φ̇, θ, θ̇), in the paper's order.
ROLL_MONOMIALS: tuple[tuple[int, int, int, int], ...] = (
    (3, 0, 0, 0),  # c1 φ³
    (2, 1, 0, 0),  # c2 φ²φ̇
    (1, 2, 0, 0),  # c3 φφ̇²
    (0, 3, 0, 0),  # c4 φ̇³
    (1, 0, 1, 0),  # c5 φθ
    (1, 0, 0, 1),  # c6 φθ̇
    (0, 1, 1, 0),  # c7 φ̇θ
    (0, 1, 0, 1),  # c8 φ̇θ̇
    (1, 0, 2, 0),  # c9 φθ²
    (1, 0, 0, 2),  # c10 φθ̇²
    (0, 1, 2, 0),  # c11 φ̇θ²
    (0, 1, 0, 2),  # c12 φ̇θ̇²
    (1, 0, 1, 1),  # c13 φθθ̇
    (0, 1, 1, 1),  # c14 φ̇θθ̇
)
PITCH_MONOMIALS: tuple[tuple[int, int, int, int], ...] = (
    (0, 0, 2, 0),  # d1 θ²
    (0, 0, 1, 1),  # d2 θθ̇
    (0, 0, 0, 2),  # d3 θ̇²
    (0, 0, 3, 0),  # d4 θ³
    (0, 0, 2, 1),  # d5 θ²θ̇
    (0, 0, 1, 2),  # d6 θθ̇²
    (0, 0, 0, 3),  # d7 θ̇³
    (2, 0, 1, 0),  # d8 θφ²
    (1, 1, 1, 0),  # d9 θφφ̇
    (0, 2, 1, 0),  # d10 θφ̇²
    (2, 0, 0, 1),  # d11 θ̇φ²
    (1, 1, 0, 1),  # d12 θ̇φφ̇
    (0, 2, 0, 1),  # d13 θ̇φ̇²
    (2, 0, 0, 0),  # d14 φ²
    (1, 1, 0, 0),  # d15 φφ̇
    (0, 2, 0, 0),  # d16 φ̇²
)
LATERAL_VARIABLES = frozenset(
    {"sideslip", "roll_rate", "sideslip_rate", "sideslip_rate_dimensional"}
)


@dataclass(frozen=True)
class Vehicle:
    """Inertia, geometry and flight condition of the aircraft.

    Attributes
    ----------
    Ixx, Iyy, Izz, Ixz
        Moments and product of inertia [kg m²] (each a float, or an array of the
        batch length when a vehicle parameter is swept).
    span, chord, area
        Wing span b [m], chord c [m], wing area S [m²].
    density, airspeed
        Air density ρ [kg/m³], airspeed V [m/s].
    """

    Ixx: Any = 36_610.0
    Iyy: Any = 162_700.0
    Izz: Any = 183_000.0
    Ixz: Any = 6_780.0
    span: Any = 12.0
    chord: Any = 4.8
    area: Any = 164.6
    density: Any = 1.225
    airspeed: Any = 100.0

    @property
    def dynamic_pressure(self) -> float:
        """q̄ = ρV²/2 [Pa]."""
        return 0.5 * self.density * self.airspeed**2

    @property
    def roll_moment_scale(self) -> float:
        """q̄ S b / Ixx [1/s²]: Q̄1 per unit C_l."""
        return self.dynamic_pressure * self.area * self.span / self.Ixx

    @property
    def pitch_moment_scale(self) -> float:
        """q̄ S c / Iyy [1/s²]: Q̄2 per unit C_m."""
        return self.dynamic_pressure * self.area * self.chord / self.Iyy

    @property
    def inertia_ratios(self) -> tuple[float, float, float]:
        """(n1, n2, n3) = Ixz/Ixx, Ixz/Iyy, Ixz/Izz (Eq. 12).  Only n1/n3 and n2/n3 are used
        where Ixz may vanish: they are Izz/Ixx and Izz/Iyy."""
        return self.Ixz / self.Ixx, self.Ixz / self.Iyy, self.Ixz / self.Izz

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> Vehicle:
        """Vehicle from case parameters: scalars, or arrays of the batch length."""
        return cls(**{name: np.asarray(values[name], dtype=float) for name in VEHICLE_FIELDS})

    def subset(self, index: np.ndarray) -> Vehicle:
        """The vehicle at some points of the batch (scalars stay scalars)."""
        return Vehicle(
            **{
                name: (value[index] if np.ndim(value) else value)
                for name, value in ((n, getattr(self, n)) for n in VEHICLE_FIELDS)
            }
        )


VEHICLE_FIELDS = ("Ixx", "Iyy", "Izz", "Ixz", "span", "chord", "area", "density", "airspeed")


# --------------------------------------------------------------------------------------
# Aerodynamics and equations of motion as polynomials in the state
# --------------------------------------------------------------------------------------


def motion_variables(vehicle: Vehicle, alpha0: np.ndarray, max_degree: int = 3) -> dict:
    """The motion variables of the aero model as linear polynomials in the state (Eq. 11).

    Parameters
    ----------
    vehicle
        Aircraft data.
    alpha0
        Nominal angle of attack [rad], shape (n,).
    max_degree
        Truncation degree of products built from these polynomials.

    Returns
    -------
    dict
        Name (see :data:`~stabmap.models.wing_rock_aero.MOTION_VARIABLES`) -> Polynomial.
    """
    sin_alpha0 = np.sin(alpha0)
    half_b_over_v = vehicle.span / (2 * vehicle.airspeed)
    half_c_over_v = vehicle.chord / (2 * vehicle.airspeed)

    def linear(index: int, scale: np.ndarray | float) -> Polynomial:
        return Polynomial.variable(NVARS, index, np.broadcast_to(scale, alpha0.shape), max_degree)

    return {
        "sideslip": linear(0, sin_alpha0),  # β ≈ φ sin α0
        "roll_rate": linear(1, half_b_over_v),  # b p / 2V, p = φ̇
        "sideslip_rate": linear(1, half_b_over_v * sin_alpha0),  # b β̇ / 2V
        "sideslip_rate_dimensional": linear(1, sin_alpha0),  # β̇ [rad/s]
        "alpha": linear(2, 1.0),  # α = θ
        "pitch_rate": linear(3, half_c_over_v),  # c q / 2V, q = θ̇
        "alpha_rate": linear(3, half_c_over_v),  # c α̇ / 2V, α̇ ≈ θ̇
    }


def moment_coefficient(
    terms: tuple, variables: dict[str, Polynomial], alpha0: np.ndarray, max_degree: int
) -> Polynomial:
    """A moment coefficient (C_l or C_m) as a polynomial in the variables' variables."""
    nvars = next(iter(variables.values())).nvars
    total = Polynomial(nvars, {}, max_degree)
    for term in terms:
        value = np.polynomial.polynomial.polyval(alpha0, np.asarray(term.coefficients))
        product = Polynomial.constant(nvars, value, max_degree)
        for name, power in term.powers.items():
            product = product * variables[name].power(power)
        total = total + product
    return total


def right_hand_sides(
    aero: AeroModel, vehicle: Vehicle, alpha0: np.ndarray, max_degree: int = 3
) -> tuple[Polynomial, Polynomial]:
    """f̂1, f̂2 of Eq. (13) [1/s²] as polynomials in the state (exact up to ``max_degree``)."""
    variables = motion_variables(vehicle, alpha0, max_degree)
    roll_coefficient = moment_coefficient(aero.rolling_moment, variables, alpha0, max_degree)
    pitch_coefficient = moment_coefficient(aero.pitching_moment, variables, alpha0, max_degree)
    n1, n2, _ = vehicle.inertia_ratios
    izz_over_ixx = vehicle.Izz / vehicle.Ixx  # n1/n3
    izz_over_iyy = vehicle.Izz / vehicle.Iyy  # n2/n3
    ones = np.ones_like(alpha0)
    kinematic_roll = Polynomial(
        NVARS, {(0, 1, 0, 1): -n1 * ones, (1, 0, 0, 2): izz_over_ixx * ones}, max_degree
    )
    kinematic_pitch = Polynomial(
        NVARS, {(0, 2, 0, 0): -n2 * ones, (1, 1, 0, 1): -2 * izz_over_iyy * ones}, max_degree
    )
    f1 = roll_coefficient * vehicle.roll_moment_scale + kinematic_roll
    f2 = pitch_coefficient * vehicle.pitch_moment_scale + kinematic_pitch
    return f1, f2


def accelerations(
    aero: AeroModel, vehicle: Vehicle, alpha0: np.ndarray, max_degree: int = 3
) -> tuple[Polynomial, Polynomial]:
    """Taylor expansion of (φ̈, θ̈) of Eq. (14) in the state, exact to ``max_degree``.

    Notes
    -----
    Eq. (14): (φ̈, θ̈) = [(1 + (n2/n3)φ²) f̂1 − n1 φ f̂2,  −n2 φ f̂1 + f̂2] / D with
    D = 1 + (n2/n3 − n1 n2) φ²; 1/D is expanded as a series (not only the
    two-term approximation of Eq. 15) so that every retained degree is exact.
    """
    f1, f2 = right_hand_sides(aero, vehicle, alpha0, max_degree)
    n1, n2, _ = vehicle.inertia_ratios
    izz_over_iyy = vehicle.Izz / vehicle.Iyy
    ones = np.ones_like(alpha0)
    phi = Polynomial.variable(NVARS, 0, ones, max_degree)
    phi_sq = phi * phi
    inverse_det = inverse_one_plus(phi_sq * (izz_over_iyy - n1 * n2))
    roll = inverse_det * ((1.0 + phi_sq * izz_over_iyy) * f1 - phi * n1 * f2)
    pitch = inverse_det * (f2 - phi * n2 * f1)
    return roll, pitch


@dataclass(frozen=True)
class CubicModel:
    """Coefficients of Eq. (16), batched over α0.

    Attributes
    ----------
    omega_sq, roll_damping
        ω² [1/s²] and μ̃ [1/s] of φ̈ + ω²φ = μ̃φ̇ + Σ c̃_k (monomial k).
    pitch_frequency_sq, pitch_damping
        Ω² [1/s²] and ν̃ [1/s] of θ̈ + Ω²θ = ν̃θ̇ + Σ d̃_k (monomial k).
    roll, pitch
        c̃1..c̃14 and d̃1..d̃16, arrays of shape (14, n) and (16, n), in the order of
        :data:`ROLL_MONOMIALS` / :data:`PITCH_MONOMIALS`.
    """

    omega_sq: np.ndarray
    roll_damping: np.ndarray
    pitch_frequency_sq: np.ndarray
    pitch_damping: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray

    @property
    def omega(self) -> np.ndarray:
        return np.sqrt(np.where(self.omega_sq > 0, self.omega_sq, np.nan))

    @property
    def pitch_frequency(self) -> np.ndarray:
        return np.sqrt(np.where(self.pitch_frequency_sq > 0, self.pitch_frequency_sq, np.nan))


def cubic_model(aero: AeroModel, vehicle: Vehicle, alpha0: np.ndarray) -> CubicModel:
    """Eq. (16) coefficients from the equations of motion by exact expansion.

    Parameters
    ----------
    aero, vehicle
        Aerodynamic model and aircraft data.
    alpha0
        Nominal angle of attack [rad], shape (n,).
    """
    alpha0 = np.atleast_1d(np.asarray(alpha0, dtype=float))
    roll, pitch = accelerations(aero, vehicle, alpha0, 3)
    shape = alpha0.shape
    return CubicModel(
        omega_sq=-roll.coefficient((1, 0, 0, 0), shape),
        roll_damping=roll.coefficient((0, 1, 0, 0), shape),
        pitch_frequency_sq=-pitch.coefficient((0, 0, 1, 0), shape),
        pitch_damping=pitch.coefficient((0, 0, 0, 1), shape),
        roll=np.array([roll.coefficient(e, shape) for e in ROLL_MONOMIALS]),
        pitch=np.array([pitch.coefficient(e, shape) for e in PITCH_MONOMIALS]),
    )


def constant_terms(aero: AeroModel) -> list[str]:
    """Terms without motion variables: they would move the equilibrium off the origin."""
    return [
        f"aero.{label}[{index}]: constant term; expected every term to multiply a motion "
        "variable (the nominal attitude must be an equilibrium)"
        for label, terms in (
            ("rolling_moment", aero.rolling_moment),
            ("pitching_moment", aero.pitching_moment),
        )
        for index, term in enumerate(terms)
        if not term.powers
    ]


def asymmetric_terms(aero: AeroModel) -> list[str]:
    """Terms that break the lateral mirror symmetry (φ, β, p) -> −(φ, β, p).

    A symmetric aircraft has C_l odd and C_m even in the lateral variables.  Such
    terms are allowed (Appendix B as printed has one, 0.4 β c q / 2V in C_m), but
    they have no slot in Eq. (16) and hence no effect on the cubic MTS results.
    """
    found = []
    for label, terms, parity in (
        ("rolling_moment", aero.rolling_moment, 1),
        ("pitching_moment", aero.pitching_moment, 0),
    ):
        for index, term in enumerate(terms):
            lateral = sum(p for v, p in term.powers.items() if v in LATERAL_VARIABLES)
            if term.powers and lateral % 2 != parity:
                found.append(f"aero.{label}[{index}]")
    return found


# --------------------------------------------------------------------------------------
# Exact right-hand side (for simulation), batched
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ExactSystem:
    """Batched exact equations of motion (Eqs. 12–14) ready for fast evaluation.

    f̂1 and f̂2 are exact polynomials in the state (C_l, C_m are polynomials in
    variables linear in the state); the mass matrix is inverted exactly.

    Attributes
    ----------
    exponents
        (m, 4) integer exponents of the monomials.
    coefficients
        (2, m, n): coefficients of f̂1 and f̂2 per grid point.
    n1, n2, izz_over_iyy
        Inertia ratios of the mass matrix, shape (n,).
    """

    exponents: np.ndarray
    coefficients: np.ndarray
    n1: np.ndarray
    n2: np.ndarray
    izz_over_iyy: np.ndarray

    @property
    def size(self) -> int:
        return self.coefficients.shape[2]

    def subset(self, index: np.ndarray) -> ExactSystem:
        return ExactSystem(
            self.exponents,
            self.coefficients[:, :, index],
            self.n1[index],
            self.n2[index],
            self.izz_over_iyy[index],
        )

    def _powers(self, state: np.ndarray) -> np.ndarray:
        """x_i^p for p = 0..max exponent, shape (4, max + 1, *batch)."""
        max_power = int(self.exponents.max()) + 1
        powers = np.ones((4, max_power) + state.shape[1:])
        for p in range(1, max_power):
            powers[:, p] = powers[:, p - 1] * state
        return powers

    def _monomials(self, powers: np.ndarray, exponents: np.ndarray) -> np.ndarray:
        e = exponents
        return powers[0, e[:, 0]] * powers[1, e[:, 1]] * powers[2, e[:, 2]] * powers[3, e[:, 3]]

    def forces(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """f̂1, f̂2 (Eq. 13) at states (4, *batch), and the powers table."""
        powers = self._powers(state)
        monomials = self._monomials(powers, self.exponents)
        # broadcasting product (not einsum) so that one point's coefficients (m, 1)
        # also serve a stack of k states (m, k), as the shooting numerics ask
        f1 = np.sum(self.coefficients[0] * monomials, axis=0)
        f2 = np.sum(self.coefficients[1] * monomials, axis=0)
        return f1, f2, powers

    def derivative(self, state: np.ndarray, coefficients: np.ndarray | None = None) -> np.ndarray:
        """dx/dt for states of shape (4, n) [units of the state per second]."""
        phi, phi_dot, theta, theta_dot = state
        f1, f2, _ = self.forces(state)
        # exact inverse of [[1, n1 φ], [n2 φ, 1 + (n2/n3) φ²]] (Eq. 14)
        m22 = 1.0 + self.izz_over_iyy * phi * phi
        det = m22 - self.n1 * self.n2 * phi * phi
        phi_ddot = (m22 * f1 - self.n1 * phi * f2) / det
        theta_ddot = (f2 - self.n2 * phi * f1) / det
        return np.stack([phi_dot, phi_ddot, theta_dot, theta_ddot])

    def jacobian(self, state: np.ndarray) -> np.ndarray:
        """∂(dx/dt)/∂x at states (4, *batch), shape (4, 4, *batch), exact."""
        phi = state[0]
        f1, f2, powers = self.forces(state)
        e = self.exponents
        df1, df2 = [], []
        for j in range(4):
            lowered = e.copy()
            lowered[:, j] = np.maximum(e[:, j] - 1, 0)
            factor = e[:, j].reshape((-1,) + (1,) * (state.ndim - 1))
            d_monomials = factor * self._monomials(powers, lowered)
            df1.append(np.sum(self.coefficients[0] * d_monomials, axis=0))
            df2.append(np.sum(self.coefficients[1] * d_monomials, axis=0))
        r, n1, n2 = self.izz_over_iyy, self.n1, self.n2
        m22 = 1.0 + r * phi * phi
        det = m22 - n1 * n2 * phi * phi
        phi_ddot = (m22 * f1 - n1 * phi * f2) / det
        theta_ddot = (f2 - n2 * phi * f1) / det
        d_det = 2 * (r - n1 * n2) * phi
        jac = np.zeros((4, 4) + phi.shape)
        jac[0, 1] = 1.0
        jac[2, 3] = 1.0
        for j in range(4):
            g1 = m22 * df1[j] - n1 * phi * df2[j]
            g2 = df2[j] - n2 * phi * df1[j]
            if j == 0:
                g1 = g1 + 2 * r * phi * f1 - n1 * f2 - phi_ddot * d_det
                g2 = g2 - n2 * f1 - theta_ddot * d_det
            jac[1, j] = g1 / det
            jac[3, j] = g2 / det
        return jac


def exact_system(aero: AeroModel, vehicle: Vehicle, alpha0: np.ndarray) -> ExactSystem:
    """Build the batched exact system for nominal angles of attack ``alpha0`` [rad]."""
    alpha0 = np.atleast_1d(np.asarray(alpha0, dtype=float))
    degree = max([sum(t.powers.values()) for t in aero.rolling_moment + aero.pitching_moment] + [3])
    f1, f2 = right_hand_sides(aero, vehicle, alpha0, degree)
    exponents = sorted(set(f1.terms) | set(f2.terms))
    coefficients = np.array(
        [
            [f.coefficient(e, alpha0.shape) * np.ones_like(alpha0) for e in exponents]
            for f in (f1, f2)
        ]
    )
    n1, n2, _ = vehicle.inertia_ratios
    ones = np.ones_like(alpha0)
    return ExactSystem(
        np.array(exponents, dtype=int),
        coefficients,
        n1 * ones,
        n2 * ones,
        vehicle.Izz / vehicle.Iyy * ones,
    )


def jacobian_at_rest(system: ExactSystem) -> np.ndarray:
    """Linearisation of the exact system at the origin, shape (n, 4, 4)."""
    n = system.size
    jac = np.zeros((n, 4, 4))
    jac[:, 0, 1] = 1.0
    jac[:, 2, 3] = 1.0
    for row, f in ((1, 0), (3, 1)):
        for col in range(4):
            exponent = np.zeros(4, dtype=int)
            exponent[col] = 1
            match = np.all(system.exponents == exponent, axis=1)
            if match.any():
                jac[:, row, col] = system.coefficients[f, np.argmax(match)]
    return jac


# --------------------------------------------------------------------------------------
# Multiple time scales (Eqs. 30, 33, 34, 50, 51, 69)
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MtsCoefficients:
    """Coefficients of the MTS solution, batched over α0.

    Attributes
    ----------
    m0, m1, m2
        Pitch response to roll, Eq. (30) [1/rad]: θ0 ∋ A1²(m0 + m1 cos 2Ψ1 + m2 sin 2Ψ1).
    p1, p2
        Amplitude equation dA1/dt = μ̃A1/2 + p̃1 A1³ + p̃2 A1 A2² [1/(s rad²)] (Eqs. 33–34,
        with ε absorbed: these are the paper's p̃).
    p3, p4
        Roll phase equation dB1/dt = p̃3 A1² + p̃4 A2² [1/(s rad²)].
    q1, q2, q3, q4
        Pitch amplitude and phase equations, dA2/dt = ν̃A2/2 + q̃1 A2³ + q̃2 A1² A2,
        dB2/dt = q̃3 A1² + q̃4 A2².
    """

    m0: np.ndarray
    m1: np.ndarray
    m2: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    p3: np.ndarray
    p4: np.ndarray
    q1: np.ndarray
    q2: np.ndarray
    q3: np.ndarray
    q4: np.ndarray


def mts_coefficients(model: CubicModel) -> MtsCoefficients:
    """MTS coefficients (Eqs. 30 and 34, re-derived by first-order averaging).

    Notes
    -----
    With φ0 = A1 sin Ψ1, Ψ1 = ωt + B1 and the forced pitch response θ0 of Eq. (29),
    removing secular terms gives dA1/dt = ⟨F1 cos Ψ1⟩/ω and
    A1 dB1/dt = −⟨F1 sin Ψ1⟩/ω (⟨⟩ the average over Ψ1), which reproduces the
    printed p1, p2, q1, q2 and corrects p3 (3c1 + c3ω², not 3(c1 + c3)ω²), p4 (no
    −n1 d1), q3 (d10 ω², not d10) and q4 (overall sign).
    """
    c = model.roll
    d = model.pitch
    w = model.omega
    w2 = model.omega_sq
    big2 = model.pitch_frequency_sq
    big = model.pitch_frequency
    c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11, c12 = c[:12]
    d1, d2, _d3, d4, d5, d6, d7, d8, _d9, d10, d11, _d12, d13, d14, d15, d16 = d
    m0 = (d14 + d16 * w2) / (2 * big2)  # Eq. (30)
    detuning = 2 * (big2 - 4 * w2)  # Ω ≈ 2ω: internal resonance, solution breaks down
    m1 = (-d14 + d16 * w2) / detuning
    m2 = d15 * w / detuning
    p1 = (
        c2
        + 3 * c4 * w2
        + (2 / w) * m2 * c5
        - 4 * m1 * c6
        + c7 * (4 * m0 + 2 * m1)
        + 4 * c8 * m2 * w
    ) / 8  # Eq. (34)
    p2 = (c11 + c12 * big2) / 4
    p3 = -(
        3 * c1
        + c3 * w2
        + c5 * (4 * m0 - 2 * m1)
        - 4 * c6 * m2 * w
        + 2 * c7 * m2 * w
        - 4 * c8 * m1 * w2
    ) / (8 * w)
    p4 = -(c9 + c10 * big2) / (4 * w)
    q1 = (d5 + 3 * d7 * big2) / 8
    q2 = (2 * d2 * m0 + d11 + d13 * w2) / 4
    q3 = -(4 * d1 * m0 + d8 + d10 * w2) / (4 * big)
    q4 = -(3 * d4 + d6 * big2) / (8 * big)
    return MtsCoefficients(m0, m1, m2, p1, p2, p3, p4, q1, q2, q3, q4)


def averaged_p1(model: CubicModel, samples: int = 64) -> np.ndarray:
    """p̃1 by numerical averaging of Eq. (16) over one roll cycle (second route).

    Evaluates the roll-equation cubic terms on φ0 = A sin Ψ, with θ0 the forced
    pitch response obtained by harmonic balance of θ̈ + Ω²θ = d14φ0² + d15φ0φ̇0 + d16φ̇0²
    (solved numerically by FFT, not from Eq. 30), and projects on cos Ψ:
    p̃1 = ⟨F1 cos Ψ⟩/(ω A³).  Independent of the closed forms of Eqs. (30), (34).
    """
    psi = 2 * np.pi * np.arange(samples) / samples
    w = model.omega[:, None]
    phi = np.sin(psi)[None, :] * np.ones_like(w)  # unit amplitude A = 1
    phi_dot = w * np.cos(psi)[None, :]
    d = model.pitch
    forcing = d[13][:, None] * phi**2 + d[14][:, None] * phi * phi_dot + d[15][:, None] * phi_dot**2
    # harmonic balance in Ψ: (Ω² − (kω)²) Θ_k = G_k
    spectrum = np.fft.rfft(forcing, axis=1)
    k = np.arange(spectrum.shape[1])[None, :]
    response = spectrum / (model.pitch_frequency_sq[:, None] - (k * w) ** 2)
    theta = np.fft.irfft(response, n=samples, axis=1)
    theta_dot = np.fft.irfft(1j * k * w * response, n=samples, axis=1)
    x = np.stack([phi, phi_dot, theta, theta_dot])
    f1 = np.zeros_like(phi)
    for coefficient, exponent in zip(model.roll, ROLL_MONOMIALS, strict=True):
        if sum(exponent[:2]) == 1 and sum(exponent[2:]) == 2:
            continue  # φ·θ² terms are O(A⁵) on the forced response: not cubic
        term = coefficient[:, None] * np.ones_like(phi)
        for var, power in enumerate(exponent):
            term = term * x[var] ** power
        f1 = f1 + term
    return np.mean(f1 * np.cos(psi)[None, :], axis=1) / model.omega


def mts_amplitude(roll_damping: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Steady MTS roll amplitude A1 = √(−μ̃/2p̃1) [rad] (Eq. 50).

    Zero where the equilibrium is stable (μ̃ <= 0); NaN where μ̃ > 0 and p̃1 >= 0
    (subcritical: no small stable limit cycle).
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        amplitude = np.sqrt(-roll_damping / (2 * p1))
    amplitude = np.where(roll_damping <= 0, 0.0, amplitude)
    return np.where((roll_damping > 0) & (p1 >= 0), np.nan, amplitude)


@dataclass(frozen=True)
class MtsResponse:
    """MTS transient solution (Eqs. 28, 29, 33, 59, 69), shapes (n, time).

    Attributes
    ----------
    roll, pitch
        φ(t), θ(t) [rad].
    roll_amplitude, pitch_amplitude
        A1(t), A2(t) [rad].
    """

    roll: np.ndarray
    pitch: np.ndarray
    roll_amplitude: np.ndarray
    pitch_amplitude: np.ndarray


def _cumulative_trapezoid(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    increments = 0.5 * (y[:, 1:] + y[:, :-1]) * np.diff(t)[None, :]
    return np.concatenate([np.zeros((y.shape[0], 1)), np.cumsum(increments, axis=1)], axis=1)


def mts_response(
    model: CubicModel, coefficients: MtsCoefficients, time: np.ndarray, initial_state: np.ndarray
) -> MtsResponse:
    """Analytic MTS time histories from an initial state.

    Parameters
    ----------
    model, coefficients
        Eq. (16) and MTS coefficients, batch n.
    time
        Times [s], shape (k,), starting at 0.
    initial_state
        (φ, φ̇, θ, θ̇) at t = 0 [rad, rad/s], shape (4, n).

    Notes
    -----
    A2 = A20 exp(ν̃t/2) (Eq. 59); A1 from Eq. (69) with
    a(t) = μ̃/2 + p̃2 A20² exp(ν̃t) (Eq. 63), whose integrals are done in closed form
    (inner) and by the trapezoidal rule on ``time`` (outer); phases B1, B2 by
    integrating Eq. (33).  A10, B10, A20, B20 match φ, φ̇, θ, θ̇ at t = 0 with
    the forced part of Eq. (29) included.
    """
    w = model.omega[:, None]
    big = model.pitch_frequency[:, None]
    mu = model.roll_damping[:, None]
    nu = model.pitch_damping[:, None]
    cf = coefficients
    m0, m1, m2 = cf.m0[:, None], cf.m1[:, None], cf.m2[:, None]
    phi0, phi_dot0, theta0, theta_dot0 = (
        np.asarray(s, dtype=float)[:, None] for s in initial_state
    )
    a10 = np.hypot(phi0, phi_dot0 / w)
    b10 = np.arctan2(phi0, phi_dot0 / w)
    forced0 = a10**2 * (m0 + m1 * np.cos(2 * b10) + m2 * np.sin(2 * b10))
    forced_rate0 = a10**2 * 2 * w * (-m1 * np.sin(2 * b10) + m2 * np.cos(2 * b10))
    sin_part = theta0 - forced0  # A20 sin B20
    cos_part = (theta_dot0 - forced_rate0) / big  # A20 cos B20
    a20 = np.hypot(sin_part, cos_part)
    b20 = np.arctan2(sin_part, cos_part)
    t = np.asarray(time, dtype=float)[None, :]
    a2 = a20 * np.exp(0.5 * nu * t)
    # ∫0^t a = μ̃t/2 + p̃2 A20² (e^{ν̃t} − 1)/ν̃   (Eq. 63)
    # (e^{ν̃t} − 1)/ν̃ -> t as ν̃ -> 0 (no pitch damping)
    growth = np.where(np.abs(nu) > 1e-12, np.expm1(nu * t) / np.where(nu == 0, 1, nu), t)
    integral_a = 0.5 * mu * t + cf.p2[:, None] * a20**2 * growth
    outer = _cumulative_trapezoid(np.exp(2 * integral_a), t[0])
    a1 = a10 * np.exp(integral_a) / np.sqrt(1 - 2 * cf.p1[:, None] * a10**2 * outer)  # Eq. (69)
    b1 = b10 + _cumulative_trapezoid(cf.p3[:, None] * a1**2 + cf.p4[:, None] * a2**2, t[0])
    b2 = b20 + _cumulative_trapezoid(cf.q3[:, None] * a1**2 + cf.q4[:, None] * a2**2, t[0])
    psi1 = w * t + b1
    psi2 = big * t + b2
    roll = a1 * np.sin(psi1)  # Eq. (28)
    pitch = a2 * np.sin(psi2) + a1**2 * (m0 + m1 * np.cos(2 * psi1) + m2 * np.sin(2 * psi1))
    return MtsResponse(roll, pitch, a1, a2)


# --------------------------------------------------------------------------------------
# Numerical simulation
# --------------------------------------------------------------------------------------


class _PointwiseField:
    """:meth:`ExactSystem.derivative` for :func:`integrate`: elementwise per point.

    Same formula and operation order as ``derivative`` (powers by repeated
    products, monomials as products over the four variables), but the monomial
    sums use ``np.add.accumulate``: ``np.sum`` over the monomial axis of an
    (m, 1) array sums pairwise and of an (m, n > 1) array sequentially, so a
    point's derivative would depend on whether it is alone.  The tables are
    built once per active set, which keeps the numpy calls per evaluation few.
    """

    def __init__(self, system: ExactSystem) -> None:
        self.max_power = int(system.exponents.max())
        # row of x_j^p in the stacked table [x^0; x^1; ...; x^max] of shape (4 (max+1), n)
        self.rows = system.exponents * 4 + np.arange(4)  # (m, 4)
        self.coefficients = system.coefficients  # (2, m, n)
        self.n1, self.n2 = system.n1, system.n2
        self.n1n2, self.ratio = system.n1 * system.n2, system.izz_over_iyy

    def __call__(self, state: np.ndarray) -> np.ndarray:
        powers = [np.ones_like(state), state]
        for _ in range(2, self.max_power + 1):
            powers.append(powers[-1] * state)
        table = np.concatenate(powers[: self.max_power + 1])[self.rows]  # (m, 4, n)
        monomials = table[:, 0] * table[:, 1] * table[:, 2] * table[:, 3]
        f1, f2 = np.add.accumulate(self.coefficients * monomials, axis=1)[:, -1]
        phi = state[0]
        # exact inverse of [[1, n1 φ], [n2 φ, 1 + (n2/n3) φ²]] (Eq. 14), as in derivative()
        m22 = 1.0 + self.ratio * phi * phi
        det = m22 - self.n1n2 * phi * phi
        out = np.empty_like(state)
        out[0] = state[1]
        out[1] = (m22 * f1 - self.n1 * phi * f2) / det
        out[2] = state[3]
        out[3] = (f2 - self.n2 * phi * f1) / det
        return out


def integrate(
    system: ExactSystem,
    initial_state: np.ndarray,
    time: np.ndarray,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    divergence_bound: float = 1.5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate the exact equations for a batch, sampled at ``time``.

    Parameters
    ----------
    system
        Batched exact system (n points).
    initial_state
        Shape (4, n) [rad, rad/s].
    time
        Output times [s], increasing, ``time[0]`` the initial time.
    rtol, atol
        Tolerances of DOP853 for each point (its own RMS error norm over its four
        components, :func:`stabmap.numerics.batched_ode.integrate_batch`).
    divergence_bound
        |φ| or |θ| [rad] beyond which a point is declared divergent and frozen.

    Returns
    -------
    states, diverged, failed
        States of shape (4, n, len(time)), and two flags per point: diverged
        (beyond ``divergence_bound``), failed (the integrator stopped before
        the last time: step-size underflow or its step limit; NaN after).

    Notes
    -----
    Every point has its own steps and error control, and the right-hand side is
    elementwise per point, so a point's states are bitwise identical whatever
    the other points of the batch (chunk size, ``--jobs``, order).  A point that
    fails (step-size underflow) is NaN from there on.
    """
    from stabmap.numerics.batched_ode import (
        STATUS_DIVERGED,
        STATUS_MAX_STEPS,
        STATUS_STEP_UNDERFLOW,
        integrate_batch,
    )

    cache: dict[str, Any] = {"index": None, "field": None}

    def rhs(_t: np.ndarray, state: np.ndarray, index: np.ndarray) -> np.ndarray:
        if cache["index"] is not index:  # the active set changed: subset once
            cache["index"] = index
            subset = system if index.size == system.size else system.subset(index)
            cache["field"] = _PointwiseField(subset)
        return cache["field"](state)

    def beyond(_t: np.ndarray, state: np.ndarray, _index: np.ndarray) -> np.ndarray:
        return ~((np.abs(state[0]) < divergence_bound) & (np.abs(state[2]) < divergence_bound))

    result = integrate_batch(
        rhs,
        np.asarray(initial_state, dtype=float),
        np.asarray(time, dtype=float),
        rtol=rtol,
        atol=atol,
        diverged=beyond,
    )
    states = result.y
    diverged = (result.status == STATUS_DIVERGED) | np.any(
        (np.abs(states[0]) >= divergence_bound) | (np.abs(states[2]) >= divergence_bound), axis=1
    )
    # the integrator's own failure codes, kept apart from divergence: such a
    # point has NaN samples after the failure and must never be called ok
    failed = np.isin(result.status, (STATUS_STEP_UNDERFLOW, STATUS_MAX_STEPS)) & ~diverged
    return states, diverged, failed


def _peaks(signal: np.ndarray, sign: float) -> np.ndarray:
    """Parabola-refined local extrema (maxima for sign=+1) per row, NaN elsewhere."""
    y = sign * signal
    left, middle, right = y[:, :-2], y[:, 1:-1], y[:, 2:]
    is_peak = (middle > left) & (middle >= right)
    curvature = left - 2 * middle + right
    with np.errstate(invalid="ignore", divide="ignore"):
        vertex = middle - 0.125 * (right - left) ** 2 / curvature
    return np.where(is_peak, sign * vertex, np.nan)


@dataclass(frozen=True)
class CycleMeasures:
    """Measures of a settled oscillation over a sampling window, shape (n,).

    Attributes
    ----------
    roll_amplitude, roll_mean
        Half peak-to-peak and mean of φ [rad].
    roll_frequency
        From the upward crossings of the mean of φ [rad/s].
    pitch_mean, pitch_first_harmonic, pitch_second_harmonic
        Least-squares fit of θ = θ̄ + Σ_k (a_k cos kω t + b_k sin kω t), k = 1, 2:
        θ̄ and √(a_k² + b_k²) [rad].
    """

    roll_amplitude: np.ndarray
    roll_mean: np.ndarray
    roll_frequency: np.ndarray
    pitch_mean: np.ndarray
    pitch_first_harmonic: np.ndarray
    pitch_second_harmonic: np.ndarray


def measure_cycle(time: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> CycleMeasures:
    """Amplitude, frequency and pitch harmonics of sampled oscillations (n, k)."""
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: no peaks found
        maxima = np.nanmean(_peaks(roll, 1.0), axis=1)
        minima = np.nanmean(_peaks(roll, -1.0), axis=1)
        amplitude = 0.5 * (maxima - minima)
        mean = 0.5 * (maxima + minima)
        centred = roll - mean[:, None]
        up = (centred[:, :-1] < 0) & (centred[:, 1:] >= 0)
        fraction = centred[:, :-1] / (centred[:, :-1] - centred[:, 1:])
        crossing = np.where(up, time[None, :-1] + fraction * np.diff(time)[None, :], np.nan)
        count = np.sum(up, axis=1)
        first, last = np.nanmin(crossing, axis=1), np.nanmax(crossing, axis=1)
        frequency = np.where(count >= 2, 2 * np.pi * (count - 1) / (last - first), np.nan)
    # least squares for the pitch harmonics, batched normal equations
    phase = frequency[:, None] * (time - time[0])[None, :]
    basis = np.stack(
        [np.ones_like(phase), np.cos(phase), np.sin(phase), np.cos(2 * phase), np.sin(2 * phase)],
        axis=1,
    )  # (n, 5, k)
    good = np.isfinite(frequency)
    fit = np.full((roll.shape[0], 5), np.nan)
    if good.any():
        b = basis[good]
        normal = np.einsum("nik,njk->nij", b, b)
        rhs = np.einsum("nik,nk->ni", b, pitch[good])
        fit[good] = np.linalg.solve(normal, rhs[..., None])[..., 0]
    small = amplitude < 1e-9  # at rest: no oscillation to measure
    zero_or = lambda x: np.where(small, 0.0, x)  # noqa: E731
    return CycleMeasures(
        roll_amplitude=zero_or(amplitude),
        roll_mean=zero_or(mean),
        roll_frequency=np.where(small, np.nan, frequency),
        pitch_mean=np.where(small, np.mean(pitch, axis=1), fit[:, 0]),
        pitch_first_harmonic=zero_or(np.hypot(fit[:, 1], fit[:, 2])),
        pitch_second_harmonic=zero_or(np.hypot(fit[:, 3], fit[:, 4])),
    )


@dataclass(frozen=True)
class SettledResponse:
    """Long-time simulation of a batch from one initial state.

    Attributes
    ----------
    measures
        Cycle measures over the last segment (NaN where diverged).
    diverged, settled
        Flags per point.
    settle_time
        Simulated time at which the point was declared settled (or stopped) [s].
    final_state
        State at ``settle_time``, shape (4, n) (a point on the attractor).
    failed
        The integrator stopped early (step-size underflow, step limit) or
        returned NaN; such a point's measures are NaN and it is neither
        settled nor diverged.
    """

    measures: CycleMeasures
    diverged: np.ndarray
    settled: np.ndarray
    settle_time: np.ndarray
    final_state: np.ndarray
    failed: np.ndarray


def simulate_to_attractor(
    system: ExactSystem,
    initial_state: np.ndarray,
    segment: float = 20.0,
    max_duration: float = 600.0,
    sample_interval: float = 0.02,
    settle_tolerance: float = 1e-4,
    settle_floor: float = 2e-4,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    divergence_bound: float = 1.0,
) -> SettledResponse:
    """Integrate segment by segment until each point's oscillation stops changing.

    A point is *settled* when amplitude and mean of φ over a segment differ from
    those of the previous segment by less than ``settle_tolerance`` × max(amplitude,
    ``settle_floor``) [rad]; settled and diverged points leave the batch, so the
    cost follows the slowest point only while it runs.  Transients are thereby
    discarded: the measures are those of the last segment.
    """
    n = system.size
    active = np.arange(n)
    state = np.asarray(initial_state, dtype=float).copy()
    previous: CycleMeasures | None = None
    keys = CycleMeasures.__dataclass_fields__
    result = {k: np.full(n, np.nan) for k in keys}
    diverged = np.zeros(n, dtype=bool)
    failed = np.zeros(n, dtype=bool)
    settled = np.zeros(n, dtype=bool)
    settle_time = np.full(n, np.nan)
    samples = int(round(segment / sample_interval)) + 1
    start = 0.0
    while active.size and start < max_duration - 1e-9:
        time = start + np.linspace(0.0, segment, samples)
        states, went, broke = integrate(
            system.subset(active), state[:, active], time, rtol, atol, divergence_bound
        )
        # an integrator failure (or any NaN) ends the point like a divergence
        # (NaN measures) but is recorded apart as a failure, not a divergence
        broke |= ~went & ~np.all(np.isfinite(states), axis=(0, 2))
        failed[active[broke]] = True
        went |= broke
        measures = measure_cycle(time, states[0], states[2])
        done = went.copy()
        if previous is not None:
            scale = settle_tolerance * np.maximum(measures.roll_amplitude, settle_floor)
            steady = (np.abs(measures.roll_amplitude - previous.roll_amplitude) <= scale) & (
                np.abs(measures.roll_mean - previous.roll_mean) <= scale
            )
            settled[active[steady & ~went]] = True
            done |= steady
        start = time[-1]
        end_of_run = start >= max_duration - 1e-9
        record = done | end_of_run
        for key in keys:
            values = getattr(measures, key)
            result[key][active[record]] = np.where(went[record], np.nan, values[record])
        diverged[active[went & ~broke]] = True
        settle_time[active[record]] = start
        state[:, active] = states[:, :, -1]
        keep = ~done
        previous = CycleMeasures(**{k: getattr(measures, k)[keep] for k in keys})
        active = active[keep]
    return SettledResponse(CycleMeasures(**result), diverged, settled, settle_time, state, failed)


# --------------------------------------------------------------------------------------
# Onset (μ̃ = 0)
# --------------------------------------------------------------------------------------


def onset_angles(
    aero: AeroModel,
    vehicle: Vehicle,
    lower_deg: float = 20.0,
    upper_deg: float = 40.0,
    samples: int = 201,
) -> np.ndarray:
    """Angles of attack [deg] where μ̃ changes from negative to positive (Hopf onset).

    Brackets from a scan of μ̃(α0) on ``samples`` points, refined by the batched
    Illinois root finder to 1e-12 rad.
    """
    grid = np.radians(np.linspace(lower_deg, upper_deg, samples))

    def damping(alpha0: np.ndarray) -> np.ndarray:
        return cubic_model(aero, vehicle, alpha0).roll_damping

    brackets = find_brackets(grid, damping(grid) > 0)
    if brackets.lower.size == 0:
        return np.array([])
    root, converged = brent_batched(damping, brackets.lower, brackets.upper, xtol=1e-12)
    return np.degrees(root[converged & brackets.rising])


# --------------------------------------------------------------------------------------
# Case-file interface: parameters, solver options, analyses
# --------------------------------------------------------------------------------------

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
        "deg",
        "nominal angle of attack",
        minimum=0.0,
        maximum=90.0,
        exclusive_minimum=True,
        exclusive_maximum=True,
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
        "deg",
        "initial roll angle",
        minimum=-90.0,
        maximum=90.0,
    ),
    Parameter(
        "initial_pitch_deg",
        float(np.degrees(-0.02)),
        "deg",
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


class SimulationOptions(pydantic.BaseModel):
    """Numerics of the long-time simulation (DOP853, per-point step control)."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

    rtol: float = pydantic.Field(default=1e-10, gt=0, lt=1e-3)
    atol: float = pydantic.Field(default=1e-12, gt=0, lt=1e-3)
    segment: float = pydantic.Field(default=20.0, gt=0, description="settling check interval [s]")
    max_duration: float = pydantic.Field(default=600.0, gt=0, description="longest simulation [s]")
    sample_interval: float = pydantic.Field(default=0.02, gt=0, le=0.1, description="[s]")
    settle_tolerance: float = pydantic.Field(default=1e-4, gt=0, lt=1)
    settle_floor_deg: float = pydantic.Field(default=0.01, gt=0)
    divergence_bound_deg: float = pydantic.Field(default=60.0, gt=0, le=180)


class ContinuationOptions(pydantic.BaseModel):
    """Periodic-orbit continuation in α0 from the Hopf point (shooting + Floquet)."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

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

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

    simulate: bool = True
    p1_by_normal_form: bool = pydantic.Field(
        default=False, description="also compute p1_normal_form (Hopf l1 route, ~0.1 s per point)"
    )
    simulation: SimulationOptions = SimulationOptions()
    continuation: ContinuationOptions = ContinuationOptions()
    onset_search_deg: tuple[float, float] = (20.0, 40.0)


class ResponseOptions(pydantic.BaseModel):
    """Solver options of the ``response`` analysis."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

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


AMPLITUDE_VARIABLES: tuple[Variable, ...] = (
    _v("roll_damping", "s-1", "roll damping parameter mu~ (Eq. 16)"),
    _v(
        "p1",
        "s-1 rad-2",
        "cubic amplitude coefficient p1~ (Eq. 34), dA1/dt = mu~A1/2 + p1~A1^3",
    ),
    _v(
        "p1_averaged",
        "s-1 rad-2",
        "p1~ by numerical averaging of Eq. (16) (second route)",
    ),
    _v(
        "p1_normal_form",
        "s-1 rad-2",
        "p1~ from the first Lyapunov coefficient of Eq. (16) with mu~ = nu~ = 0 (third route)",
        allow_nonfinite=True,
    ),
    # NaN only where omega^2 <= 0, which has its own status (11)
    _v("natural_roll_frequency", "rad s-1", "omega, linear roll frequency"),
    _v("pitch_frequency", "rad s-1", "Omega, linear pitch frequency", allow_nonfinite=True),
    _v("pitch_damping", "s-1", "pitch damping parameter nu~ (Eq. 16)"),
    _v(
        "amplitude_mts_deg",
        "deg",
        "MTS limit-cycle roll amplitude sqrt(-mu/2p1) (Eq. 50); 0 below onset, NaN if subcritical",
        allow_nonfinite=True,
    ),
    _v(
        "roll_frequency_mts",
        "rad s-1",
        "MTS roll frequency omega + p3~A1^2 (Eq. 51)",
        allow_nonfinite=True,
    ),
    _v("pitch_offset_mts_deg", "deg", "MTS pitch mean m0 A1^2 (Eq. 29)", allow_nonfinite=True),
    _v(
        "pitch_second_harmonic_mts_deg",
        "deg",
        "MTS pitch amplitude at 2 omega, A1^2 sqrt(m1^2 + m2^2) (Eq. 29)",
        allow_nonfinite=True,
    ),
    _v(
        "amplitude_simulated_deg",
        "deg",
        "simulated roll amplitude (half peak-to-peak) after transients",
        allow_nonfinite=True,
    ),
    _v(
        "roll_mean_simulated_deg",
        "deg",
        "simulated roll mean (nonzero: asymmetric cycle)",
        allow_nonfinite=True,
    ),
    _v(
        "roll_frequency",
        "rad s-1",
        "simulated roll frequency (from zero crossings)",
        allow_nonfinite=True,
    ),
    _v("pitch_offset_simulated_deg", "deg", "simulated pitch mean", allow_nonfinite=True),
    _v(
        "pitch_first_harmonic_deg",
        "deg",
        "simulated pitch amplitude at the roll frequency",
        allow_nonfinite=True,
    ),
    _v(
        "pitch_second_harmonic_deg",
        "deg",
        "simulated pitch amplitude at twice the roll frequency",
        allow_nonfinite=True,
    ),
    _v(
        "settle_time",
        "s",
        "simulated time until the oscillation stopped changing",
        allow_nonfinite=True,
    ),
)


def _amplitude_outputs(fixed: Any, axes: Any, solver: Any) -> list[Variable]:
    return list(AMPLITUDE_VARIABLES)


def evaluate_amplitude(points: dict[str, Any], solver: AmplitudeOptions) -> dict[str, np.ndarray]:
    """Analytic (MTS) and simulated limit-cycle properties at a batch of points."""
    aero, vehicle, alpha0, initial = _inputs(points)
    n = alpha0.size
    model = cubic_model(aero, vehicle, alpha0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mts = mts_coefficients(model)
        amplitude = mts_amplitude(model.roll_damping, mts.p1)
        out: dict[str, np.ndarray] = {
            "roll_damping": model.roll_damping,
            "p1": mts.p1,
            "p1_averaged": averaged_p1(model),
            "p1_normal_form": p1_normal_form(model)
            if solver.p1_by_normal_form
            else np.full(n, np.nan),
            "natural_roll_frequency": model.omega,
            "pitch_frequency": model.pitch_frequency,
            "pitch_damping": model.pitch_damping,
            "amplitude_mts_deg": np.degrees(amplitude),
            "roll_frequency_mts": model.omega + mts.p3 * amplitude**2,
            "pitch_offset_mts_deg": np.degrees(mts.m0 * amplitude**2),
            "pitch_second_harmonic_mts_deg": np.degrees(np.hypot(mts.m1, mts.m2) * amplitude**2),
        }
    status = np.full(n, STATUS_OK, dtype=np.int8)
    no_roll_mode = ~(model.omega_sq > 0)
    resonance = np.abs(model.pitch_frequency_sq - 4 * model.omega_sq) < 1e-6 * model.omega_sq
    for key in (
        "amplitude_simulated_deg",
        "roll_mean_simulated_deg",
        "roll_frequency",
        "pitch_offset_simulated_deg",
        "pitch_first_harmonic_deg",
        "pitch_second_harmonic_deg",
        "settle_time",
    ):
        out[key] = np.full(n, np.nan)
    if solver.simulate:
        options = solver.simulation
        run = settle_batch(exact_system(aero, vehicle, alpha0), initial, options)
        m = run.measures
        out["amplitude_simulated_deg"] = np.degrees(m.roll_amplitude)
        out["roll_mean_simulated_deg"] = np.degrees(m.roll_mean)
        out["roll_frequency"] = m.roll_frequency
        out["pitch_offset_simulated_deg"] = np.degrees(m.pitch_mean)
        out["pitch_first_harmonic_deg"] = np.degrees(m.pitch_first_harmonic)
        out["pitch_second_harmonic_deg"] = np.degrees(m.pitch_second_harmonic)
        out["settle_time"] = run.settle_time
        status[~run.settled] = STATUS_NOT_SETTLED
        status[run.diverged] = STATUS_DIVERGED
        status[run.failed] = STATUS_NOT_CONVERGED
    status[resonance] = STATUS_INTERNAL_RESONANCE
    status[no_roll_mode] = STATUS_NO_ROLL_OSCILLATION
    out["status"] = status
    return out


def settle_batch(
    system: ExactSystem, initial: np.ndarray, options: SimulationOptions
) -> SettledResponse:
    """:func:`simulate_to_attractor` with the case's simulation options."""
    return simulate_to_attractor(
        system,
        initial,
        segment=options.segment,
        max_duration=options.max_duration,
        sample_interval=options.sample_interval,
        settle_tolerance=options.settle_tolerance,
        settle_floor=np.radians(options.settle_floor_deg),
        rtol=options.rtol,
        atol=options.atol,
        divergence_bound=np.radians(options.divergence_bound_deg),
    )


def _scalar_fixed(fixed: dict[str, Any], axes: dict[str, np.ndarray]) -> dict[str, Any]:
    """Fixed parameters, with swept scalars at their first axis value."""
    values = dict(fixed)
    for name, axis in axes.items():
        values[name] = float(np.asarray(axis).ravel()[0])
    return values


def finalize_amplitude(
    axes: dict[str, np.ndarray],
    fixed: dict[str, Any],
    solver: AmplitudeOptions,
    grid: dict[str, np.ndarray],
    evaluate: Any,
) -> Finalized:
    """Onset angle (root attribute) and the periodic-orbit branches."""
    values = _scalar_fixed(fixed, axes)
    aero = resolve_aero(values["aero"])
    vehicle = Vehicle.from_parameters(values)
    lower, upper = solver.onset_search_deg
    onsets = onset_angles(aero, vehicle, lower, upper)
    attributes: dict[str, Any] = {
        "onset_alpha0_deg": float(onsets[0]) if onsets.size else float("nan"),
        "onset_alpha0_deg_all": onsets.astype(float),
    }
    swept_vehicle = sorted(set(axes) & set(VEHICLE_FIELDS))
    if swept_vehicle:
        # one root attribute cannot describe a family of vehicles: say which one it is
        attributes["onset_alpha0_deg_note"] = (
            "for the first value of the swept vehicle parameters " + ", ".join(swept_vehicle)
        )
    if onsets.size:
        model = cubic_model(aero, vehicle, np.radians(onsets[:1]))
        attributes["p1_at_onset"] = float(mts_coefficients(model).p1[0])
    finalized = Finalized(attributes=attributes)
    if solver.continuation.enabled and onsets.size and set(axes) <= {"alpha0_deg"}:
        upper = max(float(np.max(axes["alpha0_deg"])), float(onsets[0]) + 1.0)
        starts = (
            _asymmetric_start(aero, vehicle, values, axes, grid, solver)
            if solver.continuation.asymmetric_branch
            else []
        )
        try:
            found = continue_cycles(
                aero, vehicle, float(onsets[0]), upper, solver.continuation, starts
            )
        except Exception as error:  # noqa: BLE001 - any numerics failure is reported
            # the grid results stand on their own: a failed continuation is reported,
            # it does not discard the sweep
            finalized.attributes["continuation_error"] = f"{type(error).__name__}: {error}"
        else:
            _store_branches(finalized, found)
    return finalized


def _asymmetric_start(
    aero: AeroModel,
    vehicle: Vehicle,
    values: dict[str, Any],
    axes: dict[str, np.ndarray],
    grid: dict[str, np.ndarray],
    solver: AmplitudeOptions,
) -> list[tuple[float, np.ndarray, float]]:
    """A point on the first simulated asymmetric attractor (roll mean ≠ 0), if any.

    The simulation is repeated at that one α0 to obtain a state on the attractor;
    the continuation then follows the branch it belongs to.
    """
    if "roll_mean_simulated_deg" not in grid or not solver.simulate:
        return []
    mean = np.abs(np.asarray(grid["roll_mean_simulated_deg"]))
    amplitude = np.asarray(grid["amplitude_simulated_deg"])
    ok = (np.asarray(grid["status"]) == STATUS_OK) & (mean > 0.1 * np.maximum(amplitude, 1e-9))
    if not ok.any():
        return []
    alpha0_deg = float(np.asarray(axes["alpha0_deg"])[np.argmax(ok)])
    initial = np.zeros((4, 1))
    initial[0] = np.radians(values["initial_roll_deg"])
    initial[2] = np.radians(values["initial_pitch_deg"])
    run = settle_batch(
        exact_system(aero, vehicle, np.radians([alpha0_deg])), initial, solver.simulation
    )
    frequency = run.measures.roll_frequency[0]
    if not np.isfinite(frequency):
        return []
    return [(alpha0_deg, run.final_state[:, 0], 2 * np.pi / frequency)]


def _store_branches(finalized: Finalized, found: dict[str, Any]) -> None:
    """Branch points and cycle bifurcations as grid=False variables."""
    hopf = found["hopf"]
    branches = found["branches"]
    finalized.attributes["onset_alpha0_deg_hopf"] = float(hopf.parameter)
    finalized.attributes["p1_exact_at_onset"] = (
        p1_from_normal_form(hopf) if hopf.status == 0 else float("nan")
    )
    finalized.attributes["branch_origins"] = "; ".join(
        f"{number}: {origin}" for number, origin in enumerate(found.get("origins", []))
    )
    finalized.attributes["cycle_bifurcation_kinds"] = ", ".join(
        f"{code} {name}" for name, code in BIFURCATION_KINDS.items()
    )
    rows: dict[str, list] = {
        k: [] for k in ("alpha", "amp", "mean", "period", "stable", "branch", "multiplier")
    }
    events: dict[str, list] = {k: [] for k in ("alpha", "amp", "kind", "located", "branch")}
    events["alpha"].append(hopf.parameter)
    events["amp"].append(0.0)
    events["kind"].append(BIFURCATION_KINDS["hopf"])
    events["located"].append(int(hopf.status == 0))
    events["branch"].append(0)
    for number, branch in enumerate(branches):
        amplitude = np.asarray(branch.amplitude)
        rows["alpha"].extend(branch.parameter)
        rows["amp"].extend(amplitude[:, 0])
        rows["mean"].extend(amplitude[:, 1])
        rows["period"].extend(branch.period)
        rows["stable"].extend(np.asarray(branch.stable, dtype=int))
        rows["branch"].extend([number] * len(branch.parameter))
        rows["multiplier"].extend(np.max(np.abs(branch.multipliers), axis=1))
        order = np.argsort(branch.parameter)
        for event in branch.bifurcations:
            events["alpha"].append(event.parameter)
            events["amp"].append(
                float(np.interp(event.parameter, branch.parameter[order], amplitude[order, 0]))
            )
            events["kind"].append(BIFURCATION_KINDS.get(event.kind, -1))
            events["located"].append(int(event.located))
            events["branch"].append(number)
    point = ("branch_point",)
    event_dim = ("cycle_bifurcation",)
    table = [
        (
            "branch_alpha0_deg",
            "deg",
            "alpha0 of the continued periodic orbit",
            rows["alpha"],
            "float64",
            point,
        ),
        (
            "branch_amplitude_deg",
            "deg",
            "roll half peak-to-peak of the continued orbit",
            rows["amp"],
            "float64",
            point,
        ),
        (
            "branch_roll_mean_deg",
            "deg",
            "roll mean of the continued orbit",
            rows["mean"],
            "float64",
            point,
        ),
        ("branch_period", "s", "period of the continued orbit", rows["period"], "float64", point),
        (
            "branch_stable",
            "1",
            "1 if every Floquet multiplier is inside the unit circle",
            rows["stable"],
            "int8",
            point,
        ),
        (
            "branch_id",
            "1",
            "index of the continued branch (0: from the Hopf point)",
            rows["branch"],
            "int8",
            point,
        ),
        (
            "branch_max_multiplier",
            "1",
            "largest modulus of the nontrivial Floquet multipliers",
            rows["multiplier"],
            "float64",
            point,
        ),
        (
            "cycle_bifurcation_alpha0_deg",
            "deg",
            "alpha0 of the bifurcation",
            events["alpha"],
            "float64",
            event_dim,
        ),
        (
            "cycle_bifurcation_amplitude_deg",
            "deg",
            "roll amplitude at the bifurcation",
            events["amp"],
            "float64",
            event_dim,
        ),
        (
            "cycle_bifurcation_kind",
            "1",
            "kind code (see attribute cycle_bifurcation_kinds)",
            events["kind"],
            "int8",
            event_dim,
        ),
        (
            "cycle_bifurcation_located",
            "1",
            "1 if refined by root finding",
            events["located"],
            "int8",
            event_dim,
        ),
        (
            "cycle_bifurcation_branch",
            "1",
            "branch_id on which it was detected",
            events["branch"],
            "int8",
            event_dim,
        ),
    ]
    for name, units, long_name, data, dtype, dims in table:
        if dims == point and not rows["alpha"]:
            continue
        finalized.variables[name] = np.asarray(data, dtype=dtype)
        finalized.descriptions.append(
            Variable(
                name, units, long_name, dims=dims, dtype=dtype, grid=False, allow_nonfinite=True
            )
        )
    for dim, size in (
        ("branch_point", len(rows["alpha"])),
        ("cycle_bifurcation", len(events["alpha"])),
    ):
        if size:
            finalized.coordinates.append(
                Coordinate(dim, np.arange(size), "1", f"index of the {dim.replace('_', ' ')}")
            )


class ParameterisedSystem:
    """``rhs(state, alpha0_deg)`` of the exact equations for the generic numerics.

    Accepts a state (4,) or a stack (k, 4) (``vectorized=True`` in
    :mod:`stabmap.numerics.periodic_orbits` and :mod:`stabmap.numerics.hopf`);
    the batched system of each α0 is built once and cached.
    """

    def __init__(self, aero: AeroModel, vehicle: Vehicle, cache_size: int = 16) -> None:
        self.aero = aero
        self.vehicle = vehicle
        self.cache_size = cache_size
        self._cache: dict[float, ExactSystem] = {}
        self._scalar_cache: dict[float, tuple] = {}

    def system(self, alpha0_deg: float) -> ExactSystem:
        key = float(alpha0_deg)
        if key not in self._cache:
            if len(self._cache) >= self.cache_size:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = exact_system(self.aero, self.vehicle, np.radians([key]))
        return self._cache[key]

    def _scalar(self, alpha0_deg: float) -> tuple:
        """Plain-float form of one point's system: the shooting calls it per state,
        where numpy's per-call overhead would dominate (about 5x slower)."""
        key = float(alpha0_deg)
        if key not in self._scalar_cache:
            if len(self._scalar_cache) >= self.cache_size:
                self._scalar_cache.pop(next(iter(self._scalar_cache)))
            system = self.system(key)
            terms = [
                (
                    float(system.coefficients[0, m, 0]),
                    float(system.coefficients[1, m, 0]),
                    tuple(int(e) for e in system.exponents[m]),
                )
                for m in range(system.exponents.shape[0])
            ]
            ratios = (float(system.izz_over_iyy[0]), float(system.n1[0]), float(system.n2[0]))
            self._scalar_cache[key] = (terms, ratios, int(system.exponents.max()))
        return self._scalar_cache[key]

    def __call__(self, state: np.ndarray, alpha0_deg: float) -> np.ndarray:
        x = np.asarray(state, dtype=float)
        if x.ndim == 2:
            return self.system(alpha0_deg).derivative(x.T).T
        terms, (r, n1, n2), top = self._scalar(alpha0_deg)
        values = x.tolist()
        powers = [[v**p for p in range(top + 1)] for v in values]
        f1 = f2 = 0.0
        for c1, c2, (e0, e1, e2, e3) in terms:
            monomial = powers[0][e0] * powers[1][e1] * powers[2][e2] * powers[3][e3]
            f1 += c1 * monomial
            f2 += c2 * monomial
        phi = values[0]
        m22 = 1.0 + r * phi * phi
        det = m22 - n1 * n2 * phi * phi
        return np.array(
            [values[1], (m22 * f1 - n1 * phi * f2) / det, values[3], (f2 - n2 * phi * f1) / det]
        )

    def jacobian(self, state: np.ndarray, alpha0_deg: float) -> np.ndarray:
        """Exact Df, shape (4, 4) (plain-float evaluation, see :meth:`_scalar`)."""
        terms, (r, n1, n2), top = self._scalar(alpha0_deg)
        values = np.asarray(state, dtype=float).tolist()
        powers = [[v**p for p in range(top + 1)] for v in values]
        f1 = f2 = 0.0
        df1 = [0.0, 0.0, 0.0, 0.0]
        df2 = [0.0, 0.0, 0.0, 0.0]
        for c1, c2, exponent in terms:
            factors = [powers[i][exponent[i]] for i in range(4)]
            monomial = factors[0] * factors[1] * factors[2] * factors[3]
            f1 += c1 * monomial
            f2 += c2 * monomial
            for j in range(4):
                e = exponent[j]
                if e:
                    rest = e * powers[j][e - 1]
                    for i in range(4):
                        if i != j:
                            rest *= factors[i]
                    df1[j] += c1 * rest
                    df2[j] += c2 * rest
        phi = values[0]
        m22 = 1.0 + r * phi * phi
        det = m22 - n1 * n2 * phi * phi
        phi_ddot = (m22 * f1 - n1 * phi * f2) / det
        theta_ddot = (f2 - n2 * phi * f1) / det
        d_det = 2 * (r - n1 * n2) * phi
        jac = np.zeros((4, 4))
        jac[0, 1] = 1.0
        jac[2, 3] = 1.0
        for j in range(4):
            g1 = m22 * df1[j] - n1 * phi * df2[j]
            g2 = df2[j] - n2 * phi * df1[j]
            if j == 0:
                g1 += 2 * r * phi * f1 - n1 * f2 - phi_ddot * d_det
                g2 += -n2 * f1 - theta_ddot * d_det
            jac[1, j] = g1 / det
            jac[3, j] = g2 / det
        return jac

    def parameter_derivative(self, state: np.ndarray, alpha0_deg: float) -> np.ndarray:
        """∂f/∂α0 [per deg] by a central difference of the polynomial coefficients.

        The coefficients are polynomials in α0 and sin α0 (smooth), so a step of
        1e-4 deg gives ~1e-9 relative error, far below the shooting tolerance.
        """
        step = 1e-4
        return (self(state, alpha0_deg + step) - self(state, alpha0_deg - step)) / (2 * step)


def cubic_rhs(
    model: CubicModel,
    index: int,
    roll_damping: float | None = None,
    pitch_damping: float | None = None,
) -> Any:
    """``rhs(state, parameter)`` of the truncated Eq. (16) at one point of a batch.

    ``roll_damping``/``pitch_damping`` replace μ̃ and ν̃ (e.g. 0 for the MTS ordering,
    in which both are O(ε)); the parameter argument is ignored.
    """
    mu = model.roll_damping[index] if roll_damping is None else roll_damping
    nu = model.pitch_damping[index] if pitch_damping is None else pitch_damping
    roll_terms = np.array(ROLL_MONOMIALS)
    pitch_terms = np.array(PITCH_MONOMIALS)
    c = model.roll[:, index]
    d = model.pitch[:, index]
    w2 = model.omega_sq[index]
    big2 = model.pitch_frequency_sq[index]

    def rhs(state: np.ndarray, _parameter: float) -> np.ndarray:
        x = np.atleast_2d(np.asarray(state, dtype=float))  # (k, 4)
        roll_monomials = np.prod(x[:, None, :] ** roll_terms[None], axis=2)
        pitch_monomials = np.prod(x[:, None, :] ** pitch_terms[None], axis=2)
        phi, phi_dot, theta, theta_dot = x.T
        out = np.stack(
            [
                phi_dot,
                -w2 * phi + mu * phi_dot + roll_monomials @ c,
                theta_dot,
                -big2 * theta + nu * theta_dot + pitch_monomials @ d,
            ],
            axis=1,
        )
        return out if np.ndim(state) == 2 else out[0]

    return rhs


def p1_from_normal_form(point: Any) -> float:
    """p̃1 [1/(s rad²)] from a :class:`stabmap.numerics.hopf.HopfPoint`.

    On the centre manifold x = z q + c.c., ρ' = Re(c1) ρ³, and the roll amplitude
    is A = 2ρ|q_φ|, so dA/dt = Re(c1)/(4|q_φ|²) A³.
    """
    q_roll = abs(point.right_eigenvector[0])
    return float(point.cubic_coefficient / (4 * q_roll**2))


def p1_normal_form(model: CubicModel, relative_damping: float = 1e-3) -> np.ndarray:
    """p̃1 from the first Lyapunov coefficient of Eq. (16) in the MTS ordering (third route).

    The Hopf normal form (Kuznetsov's l1, finite-difference multilinear forms of
    :mod:`stabmap.numerics.hopf`) of the 4-D truncated system with μ̃ = 0 and the
    pitch damping ν̃ → 0 (both O(ε) in the MTS ordering).  ν̃ = 0 exactly would put
    the pitch pair on the imaginary axis too, so l1 is evaluated at
    ν̃ = −δΩ and −2δΩ (δ = ``relative_damping``) and extrapolated linearly to
    ν̃ = 0 (error O(δ²)).  One Hopf analysis per point and damping (cheap).
    """
    from stabmap.numerics.hopf import hopf_analysis

    out = np.full(model.omega_sq.shape, np.nan)
    for index in range(out.size):
        if not (model.omega_sq[index] > 0 and model.pitch_frequency_sq[index] > 0):
            continue
        values = []
        for factor in (1.0, 2.0):
            damping = -factor * relative_damping * model.pitch_frequency[index]
            point = hopf_analysis(
                cubic_rhs(model, index, 0.0, damping), np.zeros(4), 0.0, vectorized=True
            )
            values.append(p1_from_normal_form(point) if point.status == 0 else np.nan)
        out[index] = 2 * values[0] - values[1]
    return out


BIFURCATION_KINDS: dict[str, int] = {
    "hopf": 0,
    "fold": 1,
    "period_doubling": 2,
    "symmetry_breaking": 3,
    "branch_point": 4,
    "neimark_sacker": 5,
}
MIRROR = np.diag([-1.0, -1.0, 1.0, 1.0])  # (φ, φ̇, θ, θ̇) -> (−φ, −φ̇, θ, θ̇)


def _roll_measure(states: np.ndarray) -> np.ndarray:
    """Roll half peak-to-peak and mean [deg] of one sampled period (samples, 4)."""
    roll = states[:, 0]
    return np.degrees([0.5 * (roll.max() - roll.min()), 0.5 * (roll.max() + roll.min())])


def continue_cycles(
    aero: AeroModel,
    vehicle: Vehicle,
    onset_deg: float,
    upper_deg: float,
    options: ContinuationOptions,
    extra_starts: list[tuple[float, np.ndarray, float]] | None = None,
) -> dict[str, Any]:
    """Periodic-orbit branches in α0 from the Hopf point, and from extra starting cycles.

    Parameters
    ----------
    aero, vehicle
        The model.
    onset_deg
        Onset estimate [deg] (μ̃ = 0); the Hopf point is re-located on the exact system.
    upper_deg
        Upper α0 bound of the continuation [deg].
    options
        Step and size of the continuation.
    extra_starts
        (α0 [deg], state (4,), period [s]) near other cycles (e.g. a simulated
        asymmetric attractor) to continue in both directions.

    Returns
    -------
    dict
        ``hopf`` (HopfPoint) and ``branches`` (list of PeriodicOrbitBranch).
    """
    from stabmap.numerics.hopf import locate_hopf
    from stabmap.numerics.periodic_orbits import (
        continue_periodic_orbits,
        find_periodic_orbit,
        hopf_cycle_guess,
        switch_branch,
    )

    rhs = ParameterisedSystem(aero, vehicle)
    symmetric = not asymmetric_terms(aero)
    common: dict[str, Any] = dict(
        symmetry=MIRROR if symmetric else None,
        measure=_roll_measure,
        max_points=options.max_points,
        max_step=4 * options.step_deg,
        min_step=1e-3 * options.step_deg,  # a lost corrector fails fast, not in 1e-6 steps
        vectorized=True,
        max_period=100.0,
        rtol=options.rtol,
        atol=options.atol,
        tolerance=options.tolerance,
        jacobian=rhs.jacobian,
        parameter_derivative=rhs.parameter_derivative,
    )
    shooting: dict[str, Any] = dict(
        vectorized=True,
        symmetry=common["symmetry"],
        jacobian=rhs.jacobian,
        rtol=options.rtol,
        atol=options.atol,
        tolerance=options.tolerance,
    )
    hopf = locate_hopf(
        rhs, np.zeros(4), onset_deg - 0.5, onset_deg + 0.5, vectorized=True, jacobian=rhs.jacobian
    )
    branches = []
    origins: list[str] = []
    if hopf.status == 0:
        start = hopf.parameter + 0.1 * options.step_deg
        guess = hopf_cycle_guess(
            np.zeros(4),
            hopf.right_eigenvector,
            hopf.frequency,
            float(hopf.predicted_radius(start)),
        )
        orbit = find_periodic_orbit(rhs, guess.state, guess.period, start, **shooting)
        if orbit.status == 0:
            branches.append(
                continue_periodic_orbits(
                    rhs,
                    orbit.state,
                    orbit.period,
                    start,
                    (hopf.parameter, upper_deg),
                    step=options.step_deg,
                    **common,
                )
            )
            origins.append("from the Hopf point")
    for alpha0_deg, state, period in extra_starts or []:
        orbit = find_periodic_orbit(rhs, state, period, alpha0_deg, **shooting)
        if orbit.status != 0:
            continue
        for direction in (1.0, -1.0):
            branches.append(
                continue_periodic_orbits(
                    rhs,
                    orbit.state,
                    orbit.period,
                    alpha0_deg,
                    (hopf.parameter, upper_deg),
                    step=direction * options.step_deg,
                    **common,
                )
            )
            way = "up" if direction > 0 else "down"
            origins.append(f"from the simulated cycle at {alpha0_deg:g} deg, {way}")
    if options.period_doubled_branch and branches:
        # the period-doubled cycles born at the primary branch's first period doubling,
        # followed for one degree (enough to see the next doubling of the cascade)
        doubling = [
            event
            for event in branches[0].bifurcations
            if event.kind == "period_doubling" and event.located
        ]
        if doubling:
            branches.append(
                switch_branch(
                    rhs,
                    doubling[0],
                    (doubling[0].parameter, doubling[0].parameter + 1.0),
                    step=0.4 * options.step_deg,
                    **shooting,
                    parameter_derivative=rhs.parameter_derivative,
                    measure=_roll_measure,
                    max_points=options.max_points,
                    max_step=2 * options.step_deg,
                    min_step=1e-3 * options.step_deg,
                )
            )
            origins.append(f"period-doubled, from {doubling[0].parameter:.3f} deg")
    return {"hopf": hopf, "branches": branches, "origins": origins}


AMPLITUDE = Analysis(
    model="wing-rock",
    name="amplitude",
    parameters=PARAMETERS,
    outputs=_amplitude_outputs,
    evaluate=evaluate_amplitude,
    solver_options=AmplitudeOptions,
    finalize=finalize_amplitude,
    prepare=prepare,
    status_codes=STATUS_CODES,
    description="wing-rock onset, MTS and simulated limit-cycle amplitude over alpha0",
)


# --------------------------------------------------------------------------------------
# Response analysis: time histories
# --------------------------------------------------------------------------------------


def _response_time(solver: ResponseOptions) -> np.ndarray:
    return np.linspace(0.0, solver.duration, solver.samples)


def _response_outputs(fixed: Any, axes: Any, solver: Any) -> list[Variable]:
    time = ("time",)
    return [
        _v(
            "roll_deg",
            "deg",
            "roll angle phi, numerical integration",
            dims=time,
        ),
        _v(
            "pitch_deg",
            "deg",
            "pitch angle theta, numerical integration",
            dims=time,
        ),
        _v(
            "roll_mts_deg",
            "deg",
            "roll angle phi, MTS transient solution (Eqs. 28, 69)",
            dims=time,
            allow_nonfinite=True,
        ),
        _v(
            "pitch_mts_deg",
            "deg",
            "pitch angle theta, MTS solution (Eqs. 29, 59)",
            dims=time,
            allow_nonfinite=True,
        ),
        _v(
            "roll_amplitude_mts_deg",
            "deg",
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
    return [Coordinate("time", _response_time(solver), "s", "time")]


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

"""Roll–pitch equations of motion: polynomials in the state and the exact batched system.

State ``x = (φ, φ̇, θ, θ̇)`` [rad, rad/s].  The aerodynamic moments and the
accelerations of Eqs. 12–14 are built as truncated polynomials in the state
(:mod:`stabmap.numerics.polynomial_expansion`); :class:`ExactSystem` is the
exact right-hand side used by the simulation, batched over grid points.

References
----------
"Analysis of the Two-Degree-of-Freedom Wing Rock in Advanced Aircraft".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from stabmap.models.wing_rock.aero import (
    AeroModel,
)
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
        Name (see :data:`~stabmap.models.wing_rock.aero.MOTION_VARIABLES`) -> Polynomial.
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

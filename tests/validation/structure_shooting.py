"""Test-side reference for a non-uniform thrusted beam with a tip mass (not part of the package).

Independent of the finite elements and modal Galerkin projection of
``stabmap.models.structure``: the strong form of the variable-coefficient problem
is solved by shooting -- the two solutions regular at the nose are integrated by
an adaptive Runge-Kutta method (DOP853) and the two tip conditions form a 2x2
characteristic determinant D(Lambda, T), with dD/dLambda from the variational
equations.  Generalises the series determinant of ``beam_collocation.py``
(uniform beam) to a beam whose EI and m are linear in x with a point mass m_L and
rotary inertia J at the engine end.  (Chebyshev collocation with row replacement
was tried first: the boundary rows carry Lambda, so they cannot be eliminated, and
the Jordan pair of rigid zeros made it ill-conditioned -- 4e-5 scatter.)

Nondimensional, xi = x/l, e = EI/EI_ref, mu = m/m_ref, Lambda = omega² m_ref l⁴/EI_ref,
thrust T = T l²/EI_ref, p(xi) = mass ahead / total mass (p(1-) = 1 - m_L/M)::

    (e y'')'' + T (p y')' = Lambda mu y                          0 < xi < 1
    y''(0) = 0,  (e y'')'(0) = 0
    e y''(1) = Lambda J y'(1)
    -(e y'')'(1) + T (1 - p(1-)) y'(1) + T K y'(xi_G) = Lambda m_L y(1)

A second, discretisation-free route gives the zero-crossing (divergence) thrust:
at omega² = 0 (translation deflated: the shape is steady in a laterally accelerating
frame) the slope w = y' solves the Sturm-Liouville problem
``(e w')' + T p w = 0``, ``w'(0) = w'(1) = 0`` -- Kθ and xi_G drop out -- solved here by
shooting with an adaptive ODE integrator (``divergence_thrust``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

Array = np.ndarray


@dataclass(frozen=True)
class TaperedBeam:
    """EI and m linear from the nose (xi = 0) to the gimbal (xi = 1), tip mass at the gimbal.

    ``stiffness`` and ``mass`` are (nose, gimbal) values relative to the references,
    ``tip_mass`` = m_L/(m_ref l), ``tip_inertia`` = J/(m_ref l³).  The references are
    the structure's (mean EI; total mass / l), so callers pass values consistent
    with them.
    """

    stiffness: tuple[float, float]
    mass: tuple[float, float]
    tip_mass: float
    tip_inertia: float

    @property
    def total_mass(self) -> float:
        return 0.5 * (self.mass[0] + self.mass[1]) + self.tip_mass

    def e(self, x: Array) -> Array:
        return self.stiffness[0] + (self.stiffness[1] - self.stiffness[0]) * x

    def de(self) -> float:
        return self.stiffness[1] - self.stiffness[0]

    def mu(self, x: Array) -> Array:
        return self.mass[0] + (self.mass[1] - self.mass[0]) * x

    def p(self, x: Array) -> Array:
        """Fraction of the mass ahead of x (tip mass excluded: x < 1)."""
        ahead = self.mass[0] * x + 0.5 * (self.mass[1] - self.mass[0]) * x**2
        return ahead / self.total_mass

    def dp(self, x: Array) -> Array:
        return self.mu(x) / self.total_mass


def _rhs(beam: TaperedBeam, thrust: float, lam: float):
    """State (y, y', M = e y'', S = (e y'')' + T p y') of two solutions and their d/dLambda."""

    def rhs(x: float, z: Array) -> Array:
        z = z.reshape(2, 2, 4)  # (solution, value/derivative, state)
        e, p, mu = beam.e(np.array(x)), beam.p(np.array(x)), beam.mu(np.array(x))
        out = np.empty_like(z)
        for k in range(2):
            y, theta, moment, shear = z[:, k].T
            out[:, k, 0] = theta
            out[:, k, 1] = moment / e
            out[:, k, 2] = shear - thrust * p * theta
            out[:, k, 3] = lam * mu * y + (mu * z[:, 0, 0] if k == 1 else 0.0)
        return out.ravel()

    return rhs


def determinant(beam: TaperedBeam, lam: float, thrust: float, gain: float = 0.0,
                station: float = 0.5) -> tuple[float, float]:
    """D(Lambda, T) of the two tip conditions on the nose-regular solutions, and dD/dLambda.

    Nose: M(0) = S(0) = 0, (y, y')(0) = (1, 0) or (0, 1).  Tip conditions
    c1 = M(1) - Lambda J y'(1), c2 = -S(1) + T y'(1) + T K y'(xi_G) - Lambda m_L y(1).
    Adaptive DOP853 (rtol 1e-12): no mesh, no basis.
    """
    start = np.zeros((2, 2, 4))
    start[0, 0, 0] = 1.0
    start[1, 0, 1] = 1.0
    solution = solve_ivp(_rhs(beam, thrust, lam), (0.0, 1.0), start.ravel(), method="DOP853",
                         rtol=1e-12, atol=1e-14, t_eval=[station, 1.0] if station < 1 else [1.0])
    at_station = solution.y[:, 0].reshape(2, 2, 4)
    end = solution.y[:, -1].reshape(2, 2, 4)
    j, m_tip = beam.tip_inertia, beam.tip_mass

    def conditions(k: int) -> tuple[Array, Array]:
        y, theta, moment, shear = end[:, k].T
        theta_g = at_station[:, k, 1]
        c1 = moment - lam * j * theta
        c2 = -shear + thrust * theta + thrust * gain * theta_g - lam * m_tip * y
        if k == 1:
            y0, theta0 = end[:, 0, 0], end[:, 0, 1]
            c1 = c1 - j * theta0
            c2 = c2 - m_tip * y0
        return c1, c2

    (p, q), (dp, dq) = conditions(0), conditions(1)
    value = p[0] * q[1] - p[1] * q[0]
    slope = dp[0] * q[1] + p[0] * dq[1] - dp[1] * q[0] - p[1] * dq[0]
    return float(value), float(slope)


def frequency_root(beam: TaperedBeam, bracket: tuple[float, float], thrust: float,
                   gain: float = 0.0, station: float = 0.5) -> float:
    """A real root Lambda of D(., T) in ``bracket`` (Brent)."""
    return float(brentq(lambda lam: determinant(beam, lam, thrust, gain, station)[0],
                        *bracket, xtol=1e-12, rtol=1e-14))


def coalescence_thrust(beam: TaperedBeam, guess: tuple[float, float]) -> tuple[float, float]:
    """Double root D = dD/dLambda = 0 (Kθ = 0) from a guess (thrust, Lambda): (T, Lambda)."""
    thrust0, lam0 = guess
    scale = abs(determinant(beam, 1.01 * lam0, thrust0)[0])

    def f(z: Array) -> list[float]:
        d, dd = determinant(beam, z[1] * lam0, z[0] * thrust0)
        return [d / scale, dd * lam0 / scale]

    z = fsolve(f, [1.0, 1.0], xtol=1e-13)
    return float(z[0] * thrust0), float(z[1] * lam0)


def divergence_thrust(beam: TaperedBeam, bracket: tuple[float, float]) -> float:
    """First T with a solution of (e w')' + T p w = 0, w'(0) = w'(1) = 0 (shooting)."""

    def end_moment(thrust: float) -> float:
        def rhs(x: float, z: Array) -> Array:
            w, moment = z  # moment = e w'
            return np.array([moment / beam.e(np.array(x)), -thrust * beam.p(np.array(x)) * w])

        solution = solve_ivp(rhs, (0.0, 1.0), [1.0, 0.0], method="DOP853",
                             rtol=1e-13, atol=1e-15)
        return float(solution.y[1, -1])

    return float(brentq(end_moment, *bracket, xtol=1e-13, rtol=1e-14))

"""Multiple time scales: amplitude and phase equations (Eqs. 30, 33, 34, 50, 51, 69) and the onset.

The printed p3, p4, q3 and q4 carry misprints that are corrected here by
re-deriving the averaged equations.

References
----------
"Analysis of the Two-Degree-of-Freedom Wing Rock in Advanced Aircraft".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabmap.models.wing_rock.aero import (
    AeroModel,
)
from stabmap.models.wing_rock.cubic import CubicModel, cubic_model
from stabmap.models.wing_rock.equations import ROLL_MONOMIALS, Vehicle
from stabmap.numerics.brackets import brent_batched, find_brackets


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


def onset_angles(
    aero: AeroModel,
    vehicle: Vehicle,
    lower_deg: float = 20.0,
    upper_deg: float = 40.0,
    samples: int = 201,
) -> np.ndarray:
    """Angles of attack [deg] where μ̃ changes from negative to positive (Hopf onset).

    Brackets from a scan of μ̃(α0) on ``samples`` points, refined by the batched
    Illinois root finder to 1e-12 rad.  Only where the roll mode oscillates
    (ω² > 0): a sign change of μ̃ on a statically divergent roll mode is no
    Hopf bifurcation (a huge C_l_β made every point status 11 and the onset
    26.79° all the same).
    """
    grid = np.radians(np.linspace(lower_deg, upper_deg, samples))

    def damping(alpha0: np.ndarray) -> np.ndarray:
        return cubic_model(aero, vehicle, alpha0).roll_damping

    brackets = find_brackets(grid, damping(grid) > 0)
    if brackets.lower.size == 0:
        return np.array([])
    root, converged = brent_batched(damping, brackets.lower, brackets.upper, xtol=1e-12)
    found = root[converged & brackets.rising]
    with np.errstate(all="ignore"):  # an overflowing ω² is no oscillation either
        oscillating = cubic_model(aero, vehicle, found).omega_sq > 0
    return np.degrees(found[oscillating])

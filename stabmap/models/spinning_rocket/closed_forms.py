"""Tomita's closed-form stability limits of a spinning elastic rocket.

Every function takes the force and moment sums (a mapping with the parameter
names of :mod:`stabmap.models.spinning_rocket`) and returns speeds
``U/(omega_B l)`` or spins ``P/omega_B`` as numpy arrays.  They are the
*second route* against which the exact eigenvalues are held, and the overlay
curves of the P-U chart.  Equation numbers are those of Tomita (1964); the
misprints found and how each was resolved are listed in
``docs/models/spinning_rocket.md``.

Shorthand used in the formulas (all dimensionless):
``E = Cm_sum / k^2``, ``D = Cm_d_sum / k^2``, ``sigma = CL_sum + D``,
``Q = CL_ffp_sum``, ``m_k = magnus_moment / k^2``.

References
----------
B. Tomita, "On the dynamic stability of rockets", Aeronautical Research
Institute, University of Tokyo (1964).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from stabmap.numerics import polynomial


def _shorthand(p: Mapping[str, Any]) -> dict[str, float]:
    k2 = float(p["gyration_sq"])
    return {
        "mu": float(p["mu"]),
        "E": float(p["Cm_sum"]) / k2,
        "D": float(p["Cm_d_sum"]) / k2,
        "sigma": float(p["CL_sum"]) + float(p["Cm_d_sum"]) / k2,
        "Q": float(p["CL_ffp_sum"]),
        "mk": float(p["magnus_moment"]) / k2,
        "k2": k2,
    }


def divergence_speed_eq29(p: Mapping[str, Any]) -> float:
    """Divergence speed of the non-spinning rocket, Tomita Eq. (29).

    ``U/(omega_B l) = 1 / sqrt(mu (sum CL f f' - sum Cm f' sum CL f / sum Cm))``,
    the leading order in mu of the root of the constant coefficient A0.
    NaN where the bracket is not positive (no divergence).
    """
    bracket = p["CL_ffp_sum"] - p["Cm_fp_sum"] / p["Cm_sum"] * p["CL_f_sum"]
    value = p["mu"] * bracket
    return float(1.0 / np.sqrt(value)) if value > 0 else float("nan")


def constant_coefficient_p0(p: Mapping[str, Any]) -> tuple[float, float]:
    """Exact constant coefficient A0 of the P = 0 quartic, Eq. (26), by hand.

    Returns ``(slope, intercept)`` with ``A0 = slope * omega_bar**2 + intercept``
    (T = Ut/l time, ``omega_bar = omega_B l / U``).

    Notes
    -----
    Cofactor expansion of the 3x3 determinant of Eqs. (24) at lambda = 0
    along the bending column::

        A0 = w mu [mu CL D - (1 + mu Cm) E]
             + mu^2 [Q E - CLf Cm_fp / k^2]
             + mu^3 [-CL_fp (E Cm_f - D CLf) + Cm_fp CL Cm_f / k^2
                     - Cm_fp CLf Cm / k^2 - Q CL D + Q Cm E]

    with ``w = omega_bar**2``.  The printed Eq. (27) keeps only the first
    term of each bracket and prints the mu^2 bracket with the opposite sign
    (misprint: with that sign A0 never vanishes for Example 1, while Eq.
    (29) is exactly the root of the corrected leading-order A0).
    """
    s = _shorthand(p)
    mu, E, D, Q = s["mu"], s["E"], s["D"], s["Q"]
    k2 = s["k2"]
    CL, Cm = p["CL_sum"], p["Cm_sum"]
    CLf, CLfp, Cmf, Cmfp = p["CL_f_sum"], p["CL_fp_sum"], p["Cm_f_sum"], p["Cm_fp_sum"]
    slope = mu * (mu * CL * D - (1.0 + mu * Cm) * E)
    intercept = (
        mu**2 * (Q * E - CLf * Cmfp / k2)
        + mu**3 * (-CLfp * (E * Cmf - D * CLf) + Cmfp * CL * Cmf / k2
                   - Cmfp * CLf * Cm / k2 - Q * CL * D + Q * Cm * E)
    )
    return float(slope), float(intercept)


def divergence_speed_exact(p: Mapping[str, Any]) -> float:
    """Exact divergence speed at P = 0: the root of the exact A0 (no mu expansion).

    ``U/(omega_B l) = sqrt(-slope / intercept)`` from
    :func:`constant_coefficient_p0`; NaN when A0 has no positive root.
    """
    slope, intercept = constant_coefficient_p0(p)
    ratio = -slope / intercept if intercept != 0 else -1.0
    return float(np.sqrt(ratio)) if ratio > 0 else float("nan")


def printed_quartic_p0(p: Mapping[str, Any], speed: float) -> np.ndarray:
    """Coefficients A0..A3 (ascending, plus 1) of Eq. (27) exactly as printed.

    In T = Ut/l time at ``omega_bar = 1/speed``; kept to document the
    misprints against the exact determinant (tests compare term by term).
    """
    s = _shorthand(p)
    mu, E, D, Q = s["mu"], s["E"], s["D"], s["Q"]
    k2 = s["k2"]
    CL, CLf, CLfp = p["CL_sum"], p["CL_f_sum"], p["CL_fp_sum"]
    Cmf, Cmfp, CLf2 = p["Cm_f_sum"], p["Cm_fp_sum"], p["CL_f2_sum"]
    w = 1.0 / speed**2
    a3 = mu * (CL + D + CLf2)
    a2 = w - mu * (Q + E)
    a1 = mu * w * (CL + D) + mu**2 * (
        -CL * Q - D * Q + CLf * Cmf / k2 + CLf * CLfp - E * CLf2 + Cmf * Cmfp / k2
    )
    a0 = -w * mu * E + mu**2 * (CLf * Cmfp / k2 - Q * E)
    return np.array([a0, a1, a2, a3, 1.0])


def flutter_coefficients_eq30(quartic_of_w: np.ndarray, mu: float) -> tuple[float, float]:
    """F1, F2 of Eq. (30) from a P = 0 quartic whose coefficients are linear in w.

    Parameters
    ----------
    quartic_of_w
        Shape (4, 2): row k holds ``(intercept, slope)`` of ``A_k`` as a
        polynomial in ``w = omega_bar**2`` (k = 0..3).
    mu
        Density ratio.

    Returns
    -------
    F1, F2
        ``A1 A2 A3 - A0 A3^2 - A1^2 = c2 (w^2 + mu F1 w + mu^2 F2)``.
    """
    a0, a1, a2, a3 = (quartic_of_w[k] for k in range(4))
    hurwitz = polynomial.add(
        polynomial.multiply(polynomial.multiply(a1, a2), a3),
        -polynomial.add(polynomial.multiply(a0, polynomial.multiply(a3, a3)),
                        polynomial.multiply(a1, a1)),
    )
    c0, c1, c2 = hurwitz[0], hurwitz[1], hurwitz[2]
    return float(c1 / (c2 * mu)), float(c0 / (c2 * mu**2))


def flutter_speeds_eq32(F1: float, F2: float, mu: float) -> tuple[float, float]:
    """Flutter speeds of the non-spinning rocket, Eq. (32), where Eq. (31) allows.

    Returns ``(U_cr1, U_cr2)`` in ``U/(omega_B l)``; NaN when ``F1 >= 0`` or
    ``F1^2 - 4 F2 <= 0`` (Eq. 31 fails: no flutter at any speed) or when a
    root in ``omega_bar**2`` is not positive.
    """
    discriminant = F1**2 - 4.0 * F2
    if F1 >= 0 or discriminant <= 0:
        return float("nan"), float("nan")
    w_hi = 0.5 * mu * (-F1 + np.sqrt(discriminant))
    w_lo = 0.5 * mu * (-F1 - np.sqrt(discriminant))
    speed1 = 1.0 / np.sqrt(w_hi) if w_hi > 0 else np.nan
    speed2 = 1.0 / np.sqrt(w_lo) if w_lo > 0 else np.nan
    return float(speed1), float(speed2)


def rigid_condition_eq39(p: Mapping[str, Any]) -> float:
    """Left side X of Eq. (39)/(43): rigid-body flutter exists iff X > 0.

    ``X = (m_k - i0 CL)(m_k + i0 D)`` (Eq. 43), ``m_k = k_m/k^2``.
    """
    s = _shorthand(p)
    i0 = float(p["inertia_ratio"])
    return (s["mk"] - i0 * p["CL_sum"]) * (s["mk"] + i0 * s["D"])


def rigid_flutter_ratio_eq40(p: Mapping[str, Any], corrected: bool = False) -> float:
    """Rigid-body flutter speed ratio U_cr/(P l), Eq. (40).

    Parameters
    ----------
    p
        Parameters.
    corrected
        False: Eq. (40) as printed (with the square root on its denominator,
        which Eq. (42) carries and Eq. (40) lost), ``sqrt(X / (-mu E sigma))``.
        True: the criterion re-derived from Eq. (37) with the exact rigid
        quadratic Eq. (36): ``c1^2 c0 + c1 d1 d0 - d0^2 > 0`` gives
        ``P_bar^2 X + mu E sigma^2 < 0`` (sigma squared, not sigma as in
        Eq. (38)), so ``U_cr/(P l) = sqrt(X / (-mu E)) / sigma``.

    Returns
    -------
    float
        The ratio; the chart's boundary is ``speed = ratio * spin``
        (unstable below).  NaN when X <= 0 (Eq. 39 fails: no flutter).
    """
    s = _shorthand(p)
    X = rigid_condition_eq39(p)
    if X <= 0 or s["E"] >= 0 or s["sigma"] <= 0:
        return float("nan")
    power = 2.0 if corrected else 1.0
    return float(np.sqrt(X / (-s["mu"] * s["E"] * s["sigma"] ** power)))


def rigid_flutter_ratio_eq42(p: Mapping[str, Any]) -> float:
    """Eq. (42): slender-body (i0 -> 0) form of Eq. (40), as printed.

    ``U_cr/(P l) = (k_m/k^2) / sqrt(-mu E sigma)``.
    """
    s = _shorthand(p)
    if s["mk"] <= 0 or s["E"] >= 0 or s["sigma"] <= 0:
        return float("nan")
    return float(s["mk"] / np.sqrt(-s["mu"] * s["E"] * s["sigma"]))


def low_speed_ratio_eq52(p: Mapping[str, Any]) -> float:
    """Eq. (52): ``(U_cr/(P l))^2 = m_k^2 / (-mu E sigma)``, as printed."""
    s = _shorthand(p)
    if s["mk"] == 0 or s["E"] >= 0 or s["sigma"] <= 0:
        return float("nan")  # no Magnus moment: no low-speed critical speed
    return float(np.sqrt(s["mk"] ** 2 / (-s["mu"] * s["E"] * s["sigma"])))


def whirl_spin_eq54(p: Mapping[str, Any], speed: np.ndarray) -> np.ndarray:
    """Critical (whirl) spin at low speed, Eq. (54), and Eq. (47) at U = 0.

    ``(P_cr/omega_B)^2 = 1 - mu sum CL f f' (U/(omega_B l))^2``, from the
    bending factor F2(lambda) of Eq. (53); NaN where the right side < 0.
    """
    value = 1.0 - p["mu"] * p["CL_ffp_sum"] * np.asarray(speed, dtype=float) ** 2
    return np.sqrt(np.where(value >= 0, value, np.nan))


def magnus_factor_g(p: Mapping[str, Any]) -> float:
    """alpha*G of Eqs. (69)-(70) (definitions after Eqs. 64 and 68).

    ``alpha = m_k / sigma`` (Eq. 64) and G as printed after Eq. (68), with the
    OCR's ``k_2`` read as ``k^2``.  Not re-derived (see the model notes).
    """
    s = _shorthand(p)
    k2 = s["k2"]
    alpha = s["mk"] / s["sigma"]
    numerator = (2.0 * s["Q"] * s["sigma"] - p["Cm_f_sum"] / k2 * p["CL_fp_sum"]
                 + 2.0 * p["CL_f_sum"] * p["CL_fp_sum"]) - s["E"] * (3.0 * p["CL_f2_sum"] + s["mk"])
    G = numerator / (s["E"] * s["sigma"])
    return float(alpha * G)


def small_spin_rigid_eq69(p: Mapping[str, Any], spin: np.ndarray) -> np.ndarray:
    """A-type boundary at small spin, Eq. (69) (second form).

    ``U_cr/(P l) = (U_cr/(P l))_{omega_B = inf} (1 + (P/omega_B)^2 (1 + alpha G))``
    with the rigid ratio of Eq. (42); returned as ``speed`` over ``spin``.
    """
    spin = np.asarray(spin, dtype=float)
    return rigid_flutter_ratio_eq42(p) * spin * (1.0 + spin**2 * (1.0 + magnus_factor_g(p)))


def small_spin_divergence_eq70(p: Mapping[str, Any], spin: np.ndarray) -> np.ndarray:
    """B-type boundary at small spin, Eq. (70) (second form).

    ``U_cr/(omega_B l) = (U_cr/(omega_B l))_{P=0} (1 - (P/omega_B)^2 (2 + alpha G))``
    with the P = 0 speed of Eq. (29).
    """
    spin = np.asarray(spin, dtype=float)
    return divergence_speed_eq29(p) * (1.0 - spin**2 * (2.0 + magnus_factor_g(p)))


def empirical_eq84(spin: np.ndarray, spin_scale: float, speed_scale: float) -> np.ndarray:
    """Empirical A/B-type boundary, Eq. (84): (P/P0)^{3/2} + (U/U0)^{3/2} = 1.

    Returns the speed over ``spin`` in ``[0, spin_scale]`` (NaN beyond).
    """
    ratio = np.asarray(spin, dtype=float) / spin_scale
    rest = np.where(ratio <= 1.0, 1.0 - np.abs(ratio) ** 1.5, np.nan)
    return speed_scale * rest ** (2.0 / 3.0)


def empirical_eq85(p: Mapping[str, Any], spin: np.ndarray, constant: float) -> np.ndarray:
    """Empirical B-type (rigid-body flutter) boundary, Eq. (85).

    ``U_cr = (U_cr)_{omega_B = inf} (1 + K (P/omega_B)^2)``, K ~ 0.1-0.2,
    with the rigid-body limit of Eq. (42) (the one the paper uses).
    """
    spin = np.asarray(spin, dtype=float)
    return rigid_flutter_ratio_eq42(p) * spin * (1.0 + constant * spin**2)


def printed_quartic_eq49(p: Mapping[str, Any], spin: float, speed: float) -> np.ndarray:
    """Coefficients A0..A3 (ascending, plus 1) of Eq. (49) exactly as printed.

    Complex, T = Ut/l time, ``P_bar = spin/speed``, ``omega_bar = 1/speed``.
    Eq. (49) drops every O(mu^2) term (including the mu^2 sum CLf sum Cm_fp
    coupling in A0 that produces divergence), neglects i0 and k_f, and prints
    the mu (sum CL f f' + sum Cm/k^2) term of Re A2 with the wrong sign
    (Eq. 27 and Eq. 61 carry the minus sign that the determinant gives).
    """
    s = _shorthand(p)
    mu, E, D, Q, mk = s["mu"], s["E"], s["D"], s["Q"], s["mk"]
    CL, CLf2 = p["CL_sum"], p["CL_f2_sum"]
    w = 1.0 / speed**2
    P = spin / speed
    j = 1j
    a3 = mu * (D + CL + CLf2) + 4 * j * P
    a2 = w - 6 * P**2 + mu * (Q + E) + j * mu * P * (mk + 2 * CLf2 + 3 * CL + 3 * D)
    a1 = ((w - 3 * P**2) * mu * (CL + D) + P**2 * mu * (2 * mk - CLf2)
          + 2 * j * P * (w - 2 * P**2 - mu * (Q + E)))
    a0 = (-(w - P**2 - mu * Q) * (mu * E + P**2)
          + j * P * mu * (w - P**2 - mu * Q) * (CL + mk + D))
    return np.array([a0, a1, a2, a3, 1.0 + 0j])

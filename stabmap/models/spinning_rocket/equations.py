"""Tomita's Eqs. (23) as the 4x4 complex first-order system D x = A x, batched.

State ``x = (D xi, D eta, zeta, D zeta)`` in omega_B-time; printed or
whirl-corrected equations (see the package docstring).  The characteristic
quartic det(lambda I - A) by two routes (Faddeev-LeVerrier and Leibniz).

References
----------
B. Tomita, "On the dynamic stability of rockets", Aeronautical Research
Institute, University of Tokyo (1964), Eqs. (23)-(85).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from stabmap.models.spinning_rocket.parameters import EQUATIONS_PRINTED, EQUATIONS_WHIRL_CORRECTED
from stabmap.numerics import polynomial


def equation_matrices(params: Mapping[str, Any], spin: np.ndarray,
                      speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Damping and stiffness matrices of Eqs. (23) in omega_B-time.

    Parameters
    ----------
    params
        Scalars or arrays broadcasting to ``spin`` (names as the Parameters).
    spin, speed
        ``P/omega_B`` and ``U/(omega_B l)``, shape (n,).

    Returns
    -------
    damping, stiffness
        Complex arrays of shape (n, 3, 3) in ``D^2 q + C D q + K q = 0`` with
        ``q = (xi, eta, zeta)``; columns 0 and 1 of K vanish identically.

    Notes
    -----
    ``params["equations"]`` (default ``"tomita-printed"``) selects Eqs. (23)
    as printed or ``"whirl-corrected"``: the aerodynamic bending-coupling
    terms of (23a)-(23c) then act on ``(D + j p) zeta`` (omega_B-time), which
    adds ``j p`` times their damping entry to the zeta stiffness column.
    """
    p, s = np.broadcast_arrays(np.atleast_1d(np.asarray(spin, dtype=float)),
                               np.atleast_1d(np.asarray(speed, dtype=float)))
    n = p.shape[0]

    def get(name: str) -> np.ndarray:
        return np.broadcast_to(np.asarray(params[name], dtype=float), (n,))

    mu, k2 = get("mu"), get("gyration_sq")
    CL, Cm, Cmd = get("CL_sum"), get("Cm_sum"), get("Cm_d_sum")
    CLf, CLfp, CLffp, CLf2 = get("CL_f_sum"), get("CL_fp_sum"), get("CL_ffp_sum"), get("CL_f2_sum")
    Cmf, Cmfp = get("Cm_f_sum"), get("Cm_fp_sum")
    kf, km = get("magnus_force"), get("magnus_moment")
    fM, i0 = get("magnus_mode"), get("inertia_ratio")
    j = 1j
    C = np.zeros((n, 3, 3), dtype=complex)
    K = np.zeros((n, 3, 3), dtype=complex)
    # Eq. (23a), lateral force
    C[:, 0, 0] = mu * CL * s + j * p * (1.0 + mu * kf)
    C[:, 0, 1] = -j * (1.0 + mu * Cm) * s
    C[:, 0, 2] = mu * CLf * s
    K[:, 0, 2] = -mu * CLfp * s**2
    # Eq. (23b), pitching/yawing moment over I0
    C[:, 1, 0] = mu * (km * p + j * Cm * s) / k2
    C[:, 1, 1] = j * (1.0 - i0) * p + mu * Cmd * s / k2
    C[:, 1, 2] = j * mu * Cmf * s / k2
    K[:, 1, 2] = -j * mu * Cmfp * s**2 / k2
    # Eq. (23c), first bending mode (Coriolis 2jp, centrifugal -p^2)
    C[:, 2, 0] = mu * (CLf * s + j * kf * fM * p)
    C[:, 2, 1] = -j * mu * Cmf * s
    C[:, 2, 2] = mu * CLf2 * s + 2.0 * j * p
    K[:, 2, 2] = 1.0 - p**2 - mu * CLffp * s**2
    equations = params.get("equations", EQUATIONS_PRINTED)
    if equations == EQUATIONS_WHIRL_CORRECTED:
        # Eqs. (17)-(18) with the whirl velocity: mu sum CL f, j mu sum Cm f/k^2
        # and mu sum CL f^2 multiply (d/dT + j P_bar) zeta_bar, i.e. (D + j p) zeta
        # in omega_B-time; the Magnus terms are unchanged
        K[:, 0, 2] += j * p * (mu * CLf * s)
        K[:, 1, 2] += j * p * (j * mu * Cmf * s / k2)
        K[:, 2, 2] += j * p * (mu * CLf2 * s)
    elif equations != EQUATIONS_PRINTED:
        raise ValueError(f"parameters.equations: expected {EQUATIONS_PRINTED!r} or "
                         f"{EQUATIONS_WHIRL_CORRECTED!r}; got {equations!r}")
    return C, K


def state_matrix(damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """4x4 first-order matrix for ``x = (D xi, D eta, zeta, D zeta)``.

    Parameters
    ----------
    damping, stiffness
        From :func:`equation_matrices`, shape (n, 3, 3).

    Returns
    -------
    numpy.ndarray
        Shape (n, 4, 4), complex: ``D x = A x``.
    """
    n = damping.shape[0]
    A = np.zeros((n, 4, 4), dtype=complex)
    rows = (0, 1, 3)  # the rows holding D xi, D eta, D zeta derivatives
    for equation, row in enumerate(rows):
        A[:, row, 0] = -damping[:, equation, 0]
        A[:, row, 1] = -damping[:, equation, 1]
        A[:, row, 2] = -stiffness[:, equation, 2]
        A[:, row, 3] = -damping[:, equation, 2]
    A[:, 2, 3] = 1.0
    return A


def characteristic_coefficients(damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """Quartic characteristic polynomial of Eqs. (23) by determinant expansion.

    The independent route: the 3x3 polynomial matrix with columns
    ``lambda e_k + C[:, k]`` for xi and eta (their equations' common factor
    lambda removed: no spurious zero roots) and ``lambda^2 e_2 + C[:, 2]
    lambda + K[:, 2]`` for zeta, expanded along the zeta column in
    polynomial arithmetic (no eigenvalue solver).

    Returns
    -------
    numpy.ndarray
        Ascending complex coefficients, shape (n, 5), monic (omega_B-time).
    """
    n = damping.shape[0]
    # column entries as polynomials: linear (c0 + c1 lambda) for xi, eta
    lin0 = [(damping[:, i, 0], 1.0 if i == 0 else 0.0) for i in range(3)]
    lin1 = [(damping[:, i, 1], 1.0 if i == 1 else 0.0) for i in range(3)]
    total = np.zeros((n, 5), dtype=complex)
    for row, sign in ((0, 1.0), (1, -1.0), (2, 1.0)):
        j, k = [i for i in range(3) if i != row]
        # minor = lin0[j] lin1[k] - lin0[k] lin1[j], a quadratic
        (a0, a1), (b0, b1) = lin0[j], lin1[k]
        (c0, c1), (d0, d1) = lin0[k], lin1[j]
        minor = (a0 * b0 - c0 * d0, a0 * b1 + a1 * b0 - c0 * d1 - c1 * d0, a1 * b1 - c1 * d1)
        entry: tuple[Any, Any, Any] = (stiffness[:, row, 2], damping[:, row, 2],
                                       1.0 if row == 2 else 0.0)
        for power_entry, e in enumerate(entry):
            for power_minor, m in enumerate(minor):
                total[:, power_entry + power_minor] += sign * e * m
    return total


def characteristic_coefficients_leibniz(damping: np.ndarray,
                                        stiffness: np.ndarray) -> np.ndarray:
    """Same quartic by the generic Leibniz determinant of numerics.polynomial."""
    n = damping.shape[0]
    entries = np.zeros((n, 3, 3, 3), dtype=complex)
    for column in (0, 1):
        entries[:, :, column, 0] = damping[:, :, column]
        entries[:, column, column, 1] = 1.0
    entries[:, :, 2, 0] = stiffness[:, :, 2]
    entries[:, :, 2, 1] = damping[:, :, 2]
    entries[:, 2, 2, 2] = 1.0
    return polynomial.trim_leading(polynomial.determinant(entries), 2)


def eigenvalues(params: Mapping[str, Any], spin: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """Characteristic exponents (per unit omega_B-time), shape (n, 4)."""
    damping, stiffness = equation_matrices(params, spin, speed)
    return np.linalg.eigvals(state_matrix(damping, stiffness))

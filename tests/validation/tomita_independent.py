"""Independent re-derivation of Tomita's spinning elastic rocket (test-side only).

Written from the paper's physical statement (Sections 2-3), not from
``stabmap/models/spinning_rocket/``.  See
``docs/models/spinning_rocket_independent.md`` for the derivation.

Body axes spin with the rocket at rate P.  Complex variables (y + j z):

* ``a``  = xi / U          CG lateral velocity over U (complex angle of attack)
* ``W``  = eta / omega_B   angular velocity q + j r over omega_B
* ``z``  = zeta / l        bending amplitude sigma_0 + j tau_0 over l
* ``zd`` = dz / dtau       tau = omega_B t

With p = P/omega_B and Ub = U/(omega_B l), the lateral velocity of the
centreline at station i, over U, is

    a - j d_i W / Ub + f_i (zd + j p z) / Ub

where the ``j p z`` part is the whirl velocity of a displaced, spinning
section (its centre runs round a circle of radius |zeta| at rate P).  Tomita's
Eq. (17) omits it; ``whirl=False`` reproduces the printed Eqs. (23),
``whirl=True`` is the physically consistent model.  The local incidence is
alpha_i = -(lateral velocity)/U + f'_i z, force Q C_Li alpha_i (complex),
moment about the CG j x_i Q C_Li alpha_i = j l Q C_mi alpha_i (C_mi = C_Li d_i).

    a'  = -j p a + j W + mu [ -CL Ub a + j Cm W - CLf (zd + s j p z) + CLfp Ub z ]
    W'  = -j (1 - i0) p W
          + j (mu/k2) [ -Cm Ub^2 a + j Cmd Ub W - Cmf Ub (zd + s j p z) + Cmfp Ub^2 z ]
    zd' = -2 j p zd - (1 - p^2) z
          + mu [ -CLf Ub^2 a + j Cmf Ub W - CLf2 Ub (zd + s j p z) + CLffp Ub^2 z ]
    z'  = zd

(s = 1 with the whirl velocity, s = 0 as printed).  Magnus terms (k_f, k_m)
are not modelled here: the audit concerns i0 = k_f = k_m = 0.
"""

from __future__ import annotations

import numpy as np

#: Tomita Eq. (82), Example 1
EXAMPLE_1 = dict(mu=1e-3, CL=10.0, Cm=-1.90, Cmd=1.39, CLf=7.20, CLfp=-55.4,
                 CLffp=-19.4, CLf2=5.76, Cmf=-0.60, Cmfp=37.8, k2=0.10)


def system_matrix(speed: float, spin: float, *, whirl: bool, i0: float = 0.0,
                  coriolis: bool = True, **sums: float) -> np.ndarray:
    """Complex 4x4 A with x' = A x, x = (a, W, z, zd), time omega_B t.

    ``coriolis=False`` drops the bending Coriolis term 2 j p zd, as Tomita's
    Eqs. (7), (13), (16) and (44c)/(46) do (Eq. 23c keeps it); diagnostic only.
    """
    c = {**EXAMPLE_1, **sums}
    mu, k2, U, p = c["mu"], c["k2"], float(speed), float(spin)
    s = 1.0 if whirl else 0.0
    j = 1j
    A = np.zeros((4, 4), dtype=complex)
    # translation
    A[0, 0] = -j * p - mu * c["CL"] * U
    A[0, 1] = j + j * mu * c["Cm"]   # 1 + mu sum CL_i d_i = 1 + mu sum Cm_i
    A[0, 2] = mu * (c["CLfp"] * U - c["CLf"] * s * j * p)
    A[0, 3] = -mu * c["CLf"]
    # rotation
    g = mu / k2
    A[1, 0] = -j * g * c["Cm"] * U**2
    A[1, 1] = -j * (1.0 - i0) * p - g * c["Cmd"] * U
    A[1, 2] = j * g * (c["Cmfp"] * U**2 - c["Cmf"] * U * s * j * p)
    A[1, 3] = -j * g * c["Cmf"] * U
    # bending
    A[2, 3] = 1.0
    A[3, 0] = -mu * c["CLf"] * U**2
    A[3, 1] = j * mu * c["Cmf"] * U
    A[3, 2] = -(1.0 - p * p) + mu * (c["CLffp"] * U**2 - c["CLf2"] * U * s * j * p)
    A[3, 3] = -(2j * p if coriolis else 0.0) - mu * c["CLf2"] * U
    return A


def eigenvalues(speed: float, spin: float, *, whirl: bool, **kw: float) -> np.ndarray:
    return np.linalg.eigvals(system_matrix(speed, spin, whirl=whirl, **kw))


def growth_rate(speed: float, spin: float, *, whirl: bool, **kw: float) -> float:
    return float(np.max(eigenvalues(speed, spin, whirl=whirl, **kw).real))


def divergence_speed(spin: float, *, whirl: bool, lo: float = 2.0, hi: float = 3.5,
                     tol: float = 1e-12, **kw: float) -> float:
    """Bisect U/(omega_B l) where the growth rate crosses zero (stable at lo)."""
    glo, ghi = growth_rate(lo, spin, whirl=whirl, **kw), growth_rate(hi, spin, whirl=whirl, **kw)
    if not (glo < 0.0 < ghi):
        raise ValueError(f"no bracket: g({lo})={glo:g}, g({hi})={ghi:g}")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if growth_rate(mid, spin, whirl=whirl, **kw) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def eq29(**sums: float) -> float:
    """Tomita Eq. (29): leading-order divergence speed U/(omega_B l) at P = 0."""
    c = {**EXAMPLE_1, **sums}
    return 1.0 / np.sqrt(c["mu"] * (c["CLffp"] - c["Cmfp"] / c["Cm"] * c["CLf"]))


def eq70(spin: float, u0: float) -> float:
    """Tomita Eq. (70) with k_m = 0 (alpha = 0): U0 (1 - 2 (P/omega_B)^2)."""
    return u0 * (1.0 - 2.0 * spin**2)


def eq84(spin: float, u0: float) -> float:
    """Tomita Eq. (84), n = 3/2, with P_crU0 = omega_B (Eq. 47)."""
    return u0 * (1.0 - abs(spin) ** 1.5) ** (2.0 / 3.0)

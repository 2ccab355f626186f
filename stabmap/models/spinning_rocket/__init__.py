"""Spinning elastic rocket: P-U stability map of Tomita's Eqs. (23).

Model ``spinning-rocket``, analysis ``boundary``.

Equations
---------
Tomita's Eqs. (23) in complex body-axis variables (lateral velocity xi,
angular velocity eta, first-mode bending displacement zeta), rewritten in the
time ``tau = omega_B t`` instead of the paper's ``T = U t / l`` (which is
singular at U = 0).  With ``p = P/omega_B`` (``spin``), ``s = U/(omega_B l)``
(``speed``) and ``D = d/dtau``, multiplying each of Eqs. (23) by ``s**2``::

    D^2 xi + [mu CL s + j p (1 + mu kf)] D xi - j (1 + mu Cm) s D eta
        + mu CLf s D zeta - mu CLfp s^2 zeta = 0
    mu (km p + j Cm s)/k^2 D xi + D^2 eta + [j (1 - i0) p + mu Cmd s/k^2] D eta
        + j mu Cmf s/k^2 D zeta - j mu Cmfp s^2/k^2 zeta = 0
    mu (CLf s + j kf fM p) D xi - j mu Cmf s D eta + D^2 zeta
        + (mu CLf2 s + 2 j p) D zeta + (1 - p^2 - mu CLffp s^2) zeta = 0

(``CL`` = ``CL_sum`` etc.).  These are the printed equations, parameter
``equations: tomita-printed`` (the default; every shipped paper figure).

``equations: whirl-corrected`` restores the whirl velocity of the bent,
spinning body that Tomita's Eqs. (17)-(18) drop (his own Eq. 3 keeps it):
the air sees the section centre move at ``(d/dT + j P_bar) zeta_bar``, not
``d zeta_bar/dT``, so the three aerodynamic bending-coupling terms of
Eqs. (23a)-(23c) become (T-time, then omega_B-time times ``s**2``)::

    (23a)  mu CLf D_T zeta        -> mu CLf (D_T + j P_bar) zeta
                                  =  mu CLf s D zeta + j mu CLf p s zeta
    (23b)  j mu Cmf/k^2 D_T zeta  -> j mu Cmf/k^2 (D_T + j P_bar) zeta
                                  =  j mu Cmf s/k^2 D zeta - mu Cmf p s/k^2 zeta
    (23c)  mu CLf2 D_T zeta       -> mu CLf2 (D_T + j P_bar) zeta
                                  =  mu CLf2 s D zeta + j mu CLf2 p s zeta

(``P_bar = P l/U = p/s``): only the zeta stiffness column changes.  With
i0 = kf = km = 0 every explicit spin term is then the change to rolling
axes (the spectrum at spin p is the P = 0 spectrum shifted by ``-j p``), so
the divergence speed is independent of spin and there is no whirl
instability at P > omega_B; see ``docs/models/spinning_rocket.md``
(Printed vs whirl-corrected equations) and
``docs/models/spinning_rocket_independent.md``.  The Magnus terms are the
same in both.

xi and eta appear only through their
derivatives, so the state ``x = (D xi, D eta, zeta, D zeta)`` gives a 4x4
complex first-order system ``D x = A x`` with no spurious zero roots; an
eigenvalue ``lambda`` of A is per unit of omega_B-time (``lambda_T`` of the
paper is ``lambda / s``).  At s = 0 the system is regular: its roots are
``-j p (1 + mu kf)``, ``-j p (1 - i0)`` and ``j (-p +/- 1)``.

Frames: ``frequency`` is ``Im(lambda)`` in the body frame; in inertial
(non-rolling) axes a body-frame complex amplitude carries ``exp(j p tau)``,
so ``frequency_inertial = Im(lambda) + p``.

Modules
-------
``parameters`` (case-file interface, station sums), ``equations`` (the state
matrix and its characteristic quartic), ``roots`` (root methods),
``classification`` (instability mechanism), ``closed_forms`` (the paper's
closed forms), ``boundary`` (the analysis).  Outside this package only the
analysis below is imported.

References
----------
B. Tomita, "On the dynamic stability of rockets", Aeronautical Research
Institute, University of Tokyo (1964), Eqs. (23)-(85).
"""

from __future__ import annotations

from stabmap.models.spinning_rocket.boundary import BOUNDARY

__all__ = [
    "BOUNDARY",
]

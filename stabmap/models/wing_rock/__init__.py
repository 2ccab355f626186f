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
α̇ = θ̇.  C_l and C_m are polynomial data (:mod:`stabmap.models.wing_rock.aero`).

The cubic model of Eq. (16) is obtained from these equations by exact
truncated polynomial expansion (:mod:`stabmap.numerics.polynomial_expansion`),
never transcribed from the paper's Appendix A (which has misprints, see
``docs/models/wing_rock.md``).  The multiple-time-scales (MTS) amplitude and
phase equations (Eqs. 30, 33, 34) are re-derived by averaging; the printed
p3, p4, q3 and q4 carry misprints that are corrected here.

Modules: ``equations`` (equations of motion, exact batched system), ``aero``
(aerodynamic data), ``cubic`` (Eq. 16), ``mts`` (multiple time scales, onset),
``simulation`` (batched integration, cycle measures), ``cycles`` (Hopf normal
form, continuation), ``parameters`` (case-file interface), ``amplitude`` and
``response`` (the analyses), ``branches`` (continuation outputs).  Outside this
package only the analyses below are imported.

References
----------
"Analysis of the Two-Degree-of-Freedom Wing Rock in Advanced Aircraft"
(the source paper; its OCR text is the project seed ``001_5902ea7ec39d67da.txt``).
"""

from __future__ import annotations

from stabmap.models.wing_rock.amplitude import AMPLITUDE
from stabmap.models.wing_rock.response import RESPONSE

__all__ = ["AMPLITUDE", "RESPONSE"]

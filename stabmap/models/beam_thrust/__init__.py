"""Flexible missile as a uniform free-free beam under end thrust (Beal 1965).

Model ``beam-thrust``.  Lateral motion of a uniform beam driven by an end
thrust ``T0 (1 + γ cos Ωt)`` whose gimbal angle is ``θ = Kθ ∂y/∂x(x_G)``,
discretised by Galerkin's method on the rigid-body functions {1, ξ} and the
free-free bending modes φ1..φN (Beal 1965, Eqs. 9, 14, 15).

Nondimensionalisation (Beal 1965, Eq. 9)
----------------------------------------
- station ξ = x/l, time τ = ω1 t with ω1 the fundamental free-free bending
  frequency, so ``λ1⁴ = ω1² m l⁴/EI`` (λ1 = 4.7300);
- thrust T̄0 = T0 l²/EI (parameter ``thrust``; Euler load = π²);
- frequencies ω̄ = ω/ω1; forcing Ω̄ = Ω/ω1 (``forcing_frequency``);
  longitudinal ω̄L = ωL/ω1 (``longitudinal_frequency``, ``inf`` = rigid);
  σ̄ = Ω/ωL = Ω̄/ω̄L (``frequency_ratio`` of
  :func:`~stabmap.models.beam_thrust.matrices.pulsating_thrust_matrix`).

Generalised coordinates
-----------------------
After eliminating the rigid translation q_A (it never enters the stiffness),
m = N + 1 coordinates remain, in the paper's order (Eq. 19)::

    q = (q1, ..., qN, qB)

q1..qN are bending coordinates (index 0..N-1) and qB, the rigid-body rotation
(slope of the straight-line term q_B ξ), is the last one (index N, see
:func:`~stabmap.models.beam_thrust.basis.rigid_coordinate_index`).  The equations of motion are

    q'' + [F + γ cos(Ω̄ τ) G] q = 0,   (') = d/dτ         (Beal 1965, Eq. 19)

with F from :func:`~stabmap.models.beam_thrust.matrices.constant_thrust_matrix` and G
from :func:`~stabmap.models.beam_thrust.matrices.pulsating_thrust_matrix` (both already
multiplied by the inverse mass matrix).

Modules
-------
``parameters`` (case-file parameters), ``basis`` (Galerkin trial functions),
``matrices`` (F and G of Eq. 19), ``spectrum`` (frequencies under constant
thrust), ``events`` and ``intervals`` (stability changes along thrust),
``constant`` and ``critical`` (the Part I analyses); Part II: ``point_stability``
(Floquet or Hill at a grid point), ``loci`` (Mettler loci), ``edges`` (interval
edges), ``pulsating_options`` and ``pulsating`` (the analysis).  Outside this
package only the analyses below are imported.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from stabmap.models.beam_thrust.constant import CONSTANT
    from stabmap.models.beam_thrust.critical import CRITICAL
    from stabmap.models.beam_thrust.pulsating import PULSATING

__all__ = [
    "CONSTANT",
    "CRITICAL",
    "PULSATING",
]

# Each analysis is imported on first access: a pulsating run does not pay
# for the Part I modules (constant, critical, events, intervals).
_ANALYSIS_MODULES = {"CONSTANT": "constant", "CRITICAL": "critical", "PULSATING": "pulsating"}


def __getattr__(name: str) -> Any:
    if name in _ANALYSIS_MODULES:
        module = importlib.import_module(f"{__name__}.{_ANALYSIS_MODULES[name]}")
        return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

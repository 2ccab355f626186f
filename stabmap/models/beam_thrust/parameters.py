"""Case-file parameters of the beam-thrust analyses and the constants they rest on."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Literal

import numpy as np

from stabmap.models.base import (
    Parameter,
)
from stabmap.numerics.beam_modes import (
    free_free_eigenvalues,
)

MODEL = "beam-thrust"

# A structure's finite elements (this module with numerics.beam_elements, 15 ms
# of CPU to import) are imported by a case that gives a structure, while it is
# validated (structure_schema, in the main thread), and never by a uniform beam's.
STRUCTURE_MODULE = "stabmap.models.structure"


def structure_schema() -> Any:
    """The type that validates the ``structure`` parameter (imported on first use)."""
    from stabmap.models.structure import Structure

    return Structure | None


# Largest number of bending modes accepted.  Beyond ~40 the Galerkin matrix
# spans ω̄² up to 10⁵ and nothing in the paper needs it.
MAX_MODES = 40

LAMBDA1 = float(free_free_eigenvalues(1)[0])  # 4.730040744862704
LAMBDA1_4 = LAMBDA1**4  # 500.5639..., Beal 1965 Eq. (25) prints 500.6

PARAMETERS: tuple[Parameter, ...] = (
    Parameter("modes", None, "1", "number N of free-free bending modes in the Galerkin basis "
              "(default 5; with a structure 24, converged)",
              kind=int, minimum=1, maximum=MAX_MODES),
    Parameter("thrust", 0.0, "1", "constant thrust T0 l^2/EI", minimum=0.0),
    Parameter("control_gain", 0.0, "1",
              "directional control gain K_theta (gimbal angle / sensed slope)", minimum=0.0),
    Parameter("sensor_station", 0.5, "1", "direction-sensor station xi_G = x_G/l",
              minimum=0.0, maximum=1.0),
    Parameter("thrust_ratio", 0.1, "1", "pulsating thrust ratio gamma = T1/T0", minimum=0.0),
    Parameter("forcing_frequency", 1.0, "1", "thrust pulsation frequency Omega/omega_1",
              minimum=0.0, exclusive_minimum=True),
    Parameter("longitudinal_frequency", np.inf, "1",
              "fundamental longitudinal frequency omega_L/omega_1 (inf = rigid)",
              minimum=0.0, exclusive_minimum=True, allow_inf=True),
    Parameter("basis", "free-free", "1",
              "Galerkin trial functions: free-free (the paper's rigid + free-free modes) or "
              "shear-enriched (plus one function carrying end shear, fast with control)",
              kind=object, sweepable=False, schema=Literal["free-free", "shear-enriched"]),
    Parameter("structure", None, "1",
              "non-uniform vehicle in SI units (EI, m, EA between stations, point masses); "
              "thrust in N and forcing_frequency in Hz with it",
              kind=object, sweepable=False, schema_loader=structure_schema),
)
"""Parameters shared by every analysis of ``beam-thrust``.

Defaults: N = 5 (the paper's converged count for the critical thrust,
Part I; with a ``structure`` N = 24, set by :func:`prepare`), no thrust,
no control system (Kθ = 0, Part I's first case), sensor at mid-length,
γ = 0.1 (the paper's value in Part II), Ω̄ = 1, longitudinally rigid beam,
the paper's free-free basis (``basis``, see :data:`BASES`).
``thrust_ratio``, ``forcing_frequency`` and ``longitudinal_frequency`` only
matter to the ``pulsating`` analysis.
"""


PULSATING_ONLY = ("thrust_ratio", "forcing_frequency", "longitudinal_frequency")


def _unused(names: tuple[str, ...], reason: str,
            parameters: tuple[Parameter, ...] = PARAMETERS) -> tuple[Parameter, ...]:
    """``parameters`` with the named ones unused by an analysis, for ``reason``
    (same names and defaults: the engine still passes the defaults)."""
    return tuple(replace(p, sweepable=False, not_sweepable_reason=reason, unused_reason=reason)
                 if p.name in names else p for p in parameters)


# `constant` ignores the pulsation and `critical` also scans thrust itself:
# sweeping or setting a parameter that cannot change the result is refused by
# the case loader with the reason (a typo must not look like a result).
PULSATION_UNUSED = ("has no effect on this analysis (only the pulsating analysis uses the "
                    "pulsation)")
CONSTANT_PARAMETERS = _unused(PULSATING_ONLY, PULSATION_UNUSED)
CRITICAL_PARAMETERS = _unused(
    ("thrust",), "critical scans thrust itself (set solver.max_thrust)",
    _unused(PULSATING_ONLY, PULSATION_UNUSED))


#: N when the case omits ``modes``: the paper's 5 for the uniform beam, the
#: converged count of docs/models/structure.md with a structure.
UNIFORM_DEFAULT_MODES = 5


def prepare(fixed: dict[str, Any]) -> dict[str, Any]:
    """Fill the structure-dependent defaults and refuse what a structure replaces.

    ``modes`` omitted: 5 (uniform) or :data:`stabmap.models.structure.DEFAULT_MODES`
    (structure).  With a structure the axial dynamics come from
    ``structure.axial_stiffness``, so ``longitudinal_frequency`` must stay at
    its default, and the basis is the structure's own (modes plus the end-shear
    attachment function), so ``basis`` must stay at its default.
    """
    structure = fixed.get("structure")
    if structure is None:
        if "modes" in fixed and fixed["modes"] is None:
            fixed["modes"] = UNIFORM_DEFAULT_MODES
        return fixed
    from stabmap.models.structure import DEFAULT_MODES
    from stabmap.numerics.beam_elements import load_linear_algebra

    if "modes" in fixed and fixed["modes"] is None:
        fixed["modes"] = DEFAULT_MODES
    if "longitudinal_frequency" not in fixed or np.isfinite(fixed["longitudinal_frequency"]):
        raise ValueError("parameters.longitudinal_frequency: not used with a structure; "
                         "expected structure.axial_stiffness for longitudinal dynamics")
    if fixed.get("basis", "free-free") != "free-free":
        raise ValueError("parameters.basis: a structure has its own basis (its free-free "
                         "modes and an end-shear function); expected no basis")
    # scipy.linalg (the structure's eigensolver) loaded here, in the run's main
    # thread: first imported by two grid threads at once, its OpenBLAS stayed on
    # two threads under the one-thread limit and the modes moved by 3e-10
    load_linear_algebra()
    return fixed

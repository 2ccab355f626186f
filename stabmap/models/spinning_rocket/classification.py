"""The instability mechanism of a grid point from its critical root (divergence, flutter, whirl)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

# instability_mechanism codes (int8); the contract's instability_type merges
# flutter and whirl into 2 (see contract_type)
TYPE_NONE = 0
TYPE_DIVERGENCE = 1
TYPE_FLUTTER = 2
TYPE_WHIRL = 3

INSTABILITY_TYPES: dict[int, str] = {
    TYPE_NONE: "stable",
    TYPE_DIVERGENCE: "divergence: critical root (nearly) non-oscillatory in inertial space",
    TYPE_FLUTTER: "flutter: oscillatory critical root (rigid-body or bending flutter)",
    TYPE_WHIRL: "whirl: bending root whirling forward slower than the spin (P > omega_B)",
}

# The codes as CF flag meanings (one word each) for the files; -1: a failed point.
INSTABILITY_MECHANISM_FLAGS: dict[int, str] = {
    -1: "not_computed", TYPE_NONE: "none", TYPE_DIVERGENCE: "divergence",
    TYPE_FLUTTER: "flutter", TYPE_WHIRL: "whirl",
}
# the contract's instability_type: flutter and whirl merged into 2
INSTABILITY_TYPE_FLAGS: dict[int, str] = {
    -1: "not_computed", TYPE_NONE: "none", TYPE_DIVERGENCE: "divergence",
    TYPE_FLUTTER: "flutter_or_whirl",
}

# The divergence root of a spinning rocket is not exactly static in inertial
# space (its frequency is O(mu p)); it is told from rigid-body flutter by
# comparing with the rigid weathercock frequency s sqrt(-mu Cm/k^2), and
# from whirl/bending flutter by comparing with the bending frequency (1).
_DIVERGENCE_FRACTION = 0.5
_BENDING_FRACTION = 0.5
_RIGID_FRACTION = 0.1


def classify(root: np.ndarray, spin: np.ndarray, weathercock: np.ndarray,
             rigid_roots: np.ndarray, unstable: np.ndarray) -> np.ndarray:
    """instability_mechanism of critical roots (see ``INSTABILITY_TYPES``).

    Rules, in order (``omega_I`` inertial frequency, ``w_c`` the rigid
    weathercock frequency ``s sqrt(-mu Cm/k^2)``):

    1. rigid-body root (within ``0.1 w_c`` of a root of the rigid block
       alone, the bending coupling being O(mu)): flutter, unless exactly
       static (``|omega_I| <= 1e-9``: a statically unstable rigid body);
    2. otherwise divergence if ``|omega_I| <= 0.5 w_c`` (the exactly static
       root at P = 0 and its O(mu P) continuation at P > 0);
    3. otherwise whirl if ``|omega_I| >= 0.5`` (a bending-frequency root)
       whirling forward slower than the spin, ``0 < omega_I / p < 1``;
    4. otherwise flutter.
    """
    inertial = root.imag + spin
    distance = np.abs(rigid_roots - root[:, None]).min(axis=1)
    rigid = distance <= _RIGID_FRACTION * weathercock + 1e-12
    static = np.abs(inertial) <= 1e-9 * (1.0 + np.abs(spin))
    divergence = static | (~rigid & (np.abs(inertial) <= _DIVERGENCE_FRACTION * weathercock))
    whirl = (~divergence & ~rigid & (np.abs(inertial) >= _BENDING_FRACTION)
             & (inertial * (inertial - spin) < 0))
    kind = np.full(root.shape, TYPE_FLUTTER, dtype=np.int8)
    kind[divergence] = TYPE_DIVERGENCE
    kind[whirl] = TYPE_WHIRL
    kind[~unstable] = TYPE_NONE
    return kind


def contract_type(mechanism: np.ndarray) -> np.ndarray:
    """The contract's ``instability_type`` (0 none, 1 divergence, 2 flutter or
    whirl) from the finer ``instability_mechanism`` codes."""
    return np.where(mechanism == TYPE_WHIRL, TYPE_FLUTTER, mechanism).astype(np.int8)


def _weathercock(params: Mapping[str, Any], speed: np.ndarray) -> np.ndarray:
    stiffness = -np.asarray(params["mu"]) * np.asarray(params["Cm_sum"]) / np.asarray(
        params["gyration_sq"])
    return np.asarray(speed) * np.sqrt(np.maximum(stiffness, 0.0))

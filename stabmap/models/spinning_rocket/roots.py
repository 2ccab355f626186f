"""Roots of the characteristic quartic, by a name of :data:`ROOT_METHODS`."""

from __future__ import annotations

import numpy as np

from stabmap.models.spinning_rocket.equations import characteristic_coefficients, state_matrix
from stabmap.numerics import polynomial


def rigid_block_roots(damping: np.ndarray) -> np.ndarray:
    """Roots of the rigid-body block alone (bending coupling removed), (n, 2).

    ``D (a, b) = -C[:2, :2] (a, b)``: the quadratic
    ``lambda^2 + tr C lambda + det C = 0`` (Eq. 36 in omega_B-time).
    """
    trace = damping[:, 0, 0] + damping[:, 1, 1]
    det = damping[:, 0, 0] * damping[:, 1, 1] - damping[:, 0, 1] * damping[:, 1, 0]
    root = np.sqrt(trace**2 - 4.0 * det + 0j)
    return np.stack([(-trace + root) / 2.0, (-trace - root) / 2.0], axis=1)


def _roots_by_quartic(damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    def structured(rows: np.ndarray) -> np.ndarray:
        # near-multiple roots (U -> 0, where the rigid roots -jp(1 + mu kf) and
        # -jp(1 - i0) meet): the state matrix is nearly triangular there and
        # its eigenvalues stay exact where polynomial roots lose half the digits
        return np.linalg.eigvals(state_matrix(damping[rows], stiffness[rows]))

    coefficients = characteristic_coefficients(damping, stiffness)
    return polynomial.quartic_roots(coefficients, fallback=structured)


def _roots_by_eigenvalues(damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    return np.linalg.eigvals(state_matrix(damping, stiffness))


# solver.method -> characteristic exponents of a batch, shape (n, 4)
ROOT_METHODS = {"quartic": _roots_by_quartic, "eigenvalues": _roots_by_eigenvalues}

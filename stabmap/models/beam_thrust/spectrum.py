"""Frequencies ω̄² of the constant-thrust system, batched over grid points, with tracked modes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabmap.models.beam_thrust.basis import BASIS_FREE_FREE, Basis, _check_modes, coordinate_count
from stabmap.models.beam_thrust.matrices import constant_thrust_matrix
from stabmap.numerics.eigen import eigenvalues_batched

# |Im ω̄²| above this fraction of max(1, |ω̄²|) counts as complex.  LAPACK
# returns real eigenvalues of a real matrix with zero imaginary part; a
# spurious pair only appears within O(eps·|F|) of an exact coalescence, while
# at a relative distance 1e-12 from one the true |Im| is already ~1e-6.
IMAG_TOLERANCE = 1e-9

# Matrices per LAPACK call inside a batch (bounds memory to ~32 MB).
_BLOCK_ENTRIES = 4_000_000


@dataclass(frozen=True)
class Spectrum:
    """ω̄² of a batch of points and which of them are vibratory.

    Attributes
    ----------
    values
        Complex ω̄², shape (n, m), m = N+1 (N+2 shear-enriched), sorted by real
        then imaginary part.
    vibratory
        False for the rigid rotation mode where it is a zero of F by
        construction (Kθ·T̄0 = 0: the q_B column of F vanishes), True otherwise.
    complex_pairs, negative
        Per point: number of complex-conjugate pairs (coalesced frequencies)
        and of real negative ω̄² (divergence) among the vibratory modes.
    """

    values: np.ndarray
    vibratory: np.ndarray
    complex_pairs: np.ndarray
    negative: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        """Every vibratory ω̄² real and positive (Beal 1965, after Eq. 22)."""
        return (self.complex_pairs == 0) & (self.negative == 0)


def constant_thrust_spectrum(
    modes: int,
    thrust: np.ndarray,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    basis: Basis = BASIS_FREE_FREE,
) -> Spectrum:
    """Eigenvalues ω̄² of F and their stability classification, batched.

    Parameters
    ----------
    modes, thrust, control_gain, sensor_station
        As :func:`constant_thrust_matrix`, arrays of shape (n,).
    basis
        As :func:`constant_thrust_matrix`; ``values`` has m = N+1 (or N+2) columns.

    Returns
    -------
    Spectrum
        ω̄² = (ω/ω1)² from ``det(F − ω̄² I) = 0`` (Beal 1965, Eq. 22).

    Notes
    -----
    Where Kθ·T̄0 = 0 the q_B column of F is zero, so F is block triangular:
    ω̄² = 0 exactly (rigid rotation with translation, no bending; the paper
    excludes it from the stability definition, Part I) together with the
    eigenvalues of the N×N bending block, which are computed from the block
    itself so that the rigid zero is exact and never mistaken for a bending
    root.  The rigid translation q_A was eliminated before F was formed.
    """
    modes = _check_modes(modes)
    thrust, control_gain, sensor_station = np.broadcast_arrays(
        np.atleast_1d(np.asarray(thrust, dtype=float)),
        np.atleast_1d(np.asarray(control_gain, dtype=float)),
        np.atleast_1d(np.asarray(sensor_station, dtype=float)),
    )
    n, m = thrust.shape[0], coordinate_count(modes, basis)
    last = m - 1  # q_B, the rigid rotation
    values = np.full((n, m), np.nan + 0j)
    rigid = thrust * control_gain == 0.0
    block = max(1, _BLOCK_ENTRIES // (m * m))
    for start in range(0, n, block):
        part = slice(start, start + block)
        matrices = constant_thrust_matrix(
            modes, thrust[part], control_gain[part], sensor_station[part], basis=basis
        )
        rigid_part = rigid[part]
        chunk = np.full((matrices.shape[0], m), np.nan + 0j)
        if (~rigid_part).any():
            chunk[~rigid_part] = eigenvalues_batched(matrices[~rigid_part])
        if rigid_part.any():
            chunk[rigid_part, :last] = eigenvalues_batched(matrices[rigid_part, :last, :last])
            chunk[rigid_part, last] = 0.0
        values[part] = chunk
    vibratory = np.ones((n, m), dtype=bool)
    vibratory[rigid, last] = False
    is_complex = np.abs(values.imag) > IMAG_TOLERANCE * np.maximum(1.0, np.abs(values))
    complex_pairs = np.count_nonzero(is_complex & vibratory, axis=1) // 2
    # exact sign test: any tolerance here would shift a located zero crossing
    # by tolerance/|dω̄²/dT̄|.  (Below T̄0 ~ 1e-12 the rotation root
    # 6T̄0Kθ/λ1⁴ drowns in rounding; the searches never probe that close to 0.)
    negative = np.count_nonzero(~is_complex & (values.real < 0.0) & vibratory, axis=1)
    # rigid slot sits last before sorting; sort both arrays together
    order = np.lexsort((values.imag, values.real), axis=-1)
    return Spectrum(
        values=np.take_along_axis(values, order, axis=1),
        vibratory=np.take_along_axis(vibratory, order, axis=1),
        complex_pairs=complex_pairs,
        negative=negative,
    )

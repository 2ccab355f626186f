"""Extrema of a periodic signal sampled at equispaced times over one period.

The largest of N samples misses the true maximum by up to ~ (π/N)² |y''| / 2
(relative ~1e-4 at N = 256 on a wing-rock cycle). Here the samples are
interpolated by their trigonometric polynomial (the discrete Fourier series,
spectrally accurate for the smooth orbits of an analytic vector field) and the
extremum is located by Newton's method on its derivative, started at the
extreme sample. Each signal is treated alone (pointwise over leading axes).
"""

from __future__ import annotations

import numpy as np


def _series(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wavenumbers k and weights c_k with y(t) = Re Σ c_k exp(i k t), t ∈ [0, 2π)."""
    count = samples.shape[-1]
    coefficients = np.fft.rfft(samples, axis=-1) / count
    weights = np.full(coefficients.shape[-1], 2.0)
    weights[0] = 1.0
    if count % 2 == 0:  # the Nyquist term is cos(N t / 2) once, not twice
        weights[-1] = 1.0
    return np.arange(coefficients.shape[-1], dtype=float), coefficients * weights


def _extremum(samples: np.ndarray, sign: float, iterations: int) -> np.ndarray:
    wavenumber, weights = _series(samples)
    count = samples.shape[-1]
    phase = 2 * np.pi * np.argmax(sign * samples, axis=-1) / count  # (...,)
    for _ in range(iterations):
        rotation = np.exp(1j * wavenumber * phase[..., None])
        slope = np.real(np.sum(1j * wavenumber * weights * rotation, axis=-1))
        curvature = np.real(np.sum(-(wavenumber**2) * weights * rotation, axis=-1))
        with np.errstate(invalid="ignore", divide="ignore"):
            step = np.where(curvature * sign < 0, -slope / curvature, 0.0)
        # never leave the sampling interval around the start: Newton stays local
        phase = phase + np.clip(step, -np.pi / count, np.pi / count)
    value = np.real(np.sum(weights * np.exp(1j * wavenumber * phase[..., None]), axis=-1))
    # a step that made things worse (not concave there, noise) keeps the sample
    best = sign * np.max(sign * samples, axis=-1)
    return np.where(sign * value >= sign * best, value, best)


def periodic_extrema(samples: np.ndarray, iterations: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Maximum and minimum of a periodic signal from N equispaced samples over one period.

    Parameters
    ----------
    samples
        y(k T / N), k = 0 .. N−1 (the endpoint T excluded), along the last axis;
        any units.
    iterations
        Newton steps on dy/dt = 0 of the trigonometric interpolant (quadratic
        convergence: 8 is ample from the extreme sample).

    Returns
    -------
    maximum, minimum
        Shape ``samples.shape[:-1]``, same units; never inside the samples'
        range (an unconverged refinement falls back to the extreme sample).
        NaN where a sample is NaN.
    """
    y = np.asarray(samples, dtype=float)
    maximum = _extremum(y, 1.0, iterations)
    minimum = _extremum(y, -1.0, iterations)
    bad = ~np.all(np.isfinite(y), axis=-1)
    return np.where(bad, np.nan, maximum), np.where(bad, np.nan, minimum)

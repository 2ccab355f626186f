"""Mettler's loci of parametric resonance Ω̄ = 2ω̄(i)/k, |ω̄(i) ± ω̄(j)|/k and the critical thrust."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabmap.models.beam_thrust.basis import BASIS_FREE_FREE, Basis, coordinate_names
from stabmap.models.beam_thrust.pulsating_options import MAX_FREQUENCY_RATIO
from stabmap.models.beam_thrust.spectrum import constant_thrust_spectrum
from stabmap.numerics.brackets import Brackets, bisect_flag, find_brackets


def constant_thrust_frequencies(modes: int, thrust: np.ndarray, control_gain: np.ndarray,
                                sensor_station: np.ndarray, *,
                                basis: Basis = BASIS_FREE_FREE) -> np.ndarray:
    """ω̄(i) = sqrt of the eigenvalues of F, ascending, shape (n, m).

    NaN where an ω̄² is complex or negative (beyond the critical thrust).
    Named as in Beal's Fig. 6 (Kθ = 1, ξG = 0.5): ascending order is
    ``ω̄(B) < ω̄(1) < ... < ω̄(N)`` (q_B-dominated mode lowest); m = N + 1,
    or N + 2 with ``basis="shear-enriched"`` (one more, highest, ``ω̄(N+1)``).
    """
    spectrum = constant_thrust_spectrum(modes, thrust, control_gain, sensor_station,
                                        basis=basis)
    values = spectrum.values
    real = np.abs(values.imag) <= 1e-9 * np.maximum(1.0, np.abs(values))
    with np.errstate(invalid="ignore"):
        return np.where(real & (values.real >= 0.0), np.sqrt(np.abs(values.real)), np.nan)


def frequency_names(modes: int, basis: Basis = BASIS_FREE_FREE) -> list[str]:
    """Names of the ascending frequencies: ``["B", "1", ..., "N"]`` (``"N+1"`` added
    with ``basis="shear-enriched"``: its extra root lies above the N-th)."""
    count = len(coordinate_names(modes, basis)) - 1
    return ["B"] + [str(k) for k in range(1, count + 1)]


@dataclass(frozen=True)
class Loci:
    """Curves along which instability regions emanate as γ -> 0.

    Attributes
    ----------
    labels
        ASCII labels, e.g. ``2*omega(1)``, ``omega(2)+omega(1)``,
        ``omega(2)-omega(B)``, ``(2*omega(1))/2``, ``2*omega_L``.
    frequency
        Ω̄ of each locus per row, shape (rows, L); NaN where undefined.
    kind
        1 for 2ω(i)/k (type-1 regions), 2 for |ω(i) ± ω(j)|/k (type 2),
        0 for a longitudinal resonance k ω̄L.
    """

    labels: list[str]
    frequency: np.ndarray
    kind: np.ndarray


def mettler_loci(frequencies: np.ndarray, order: int, longitudinal_frequency: float,
                 frequency_max: float, names: list[str],
                 resonances: np.ndarray | None = None) -> Loci:
    """Mettler loci Ω̄ = 2ω̄(i)/k, |ω̄(i) ± ω̄(j)|/k and resonances k ω̄L.

    Parameters
    ----------
    frequencies
        ω̄(i) per row, shape (rows, m), ascending.
    order
        Largest k.
    longitudinal_frequency
        ω̄L (inf: no resonance loci).
    frequency_max
        Resonance loci up to this Ω̄.
    names
        Names of the m frequencies.
    resonances
        Axial natural frequencies of a structure's bar (same unit as
        ``frequencies``), drawn as resonance loci ``omega_L(n)`` up to
        ``frequency_max`` instead of the multiples of ``longitudinal_frequency``.

    Notes
    -----
    Beal 1965, Part II, after Eq. 40 (Mettler's classification).
    """
    rows, m = frequencies.shape
    labels: list[str] = []
    columns: list[np.ndarray] = []
    kinds: list[int] = []

    def add(label: str, value: np.ndarray, kind: int) -> None:
        labels.append(label)
        columns.append(value)
        kinds.append(kind)

    for k in range(1, order + 1):
        suffix = "" if k == 1 else f"/{k}"

        def wrap(text: str, suffix: str = suffix) -> str:
            return f"({text}){suffix}" if suffix else text

        for i in range(m):
            add(wrap(f"2*omega({names[i]})"), 2.0 * frequencies[:, i] / k, 1)
        for j in range(m):
            for i in range(j):
                add(wrap(f"omega({names[j]})+omega({names[i]})"),
                    (frequencies[:, j] + frequencies[:, i]) / k, 2)
                add(wrap(f"omega({names[j]})-omega({names[i]})"),
                    np.abs(frequencies[:, j] - frequencies[:, i]) / k, 2)
    if resonances is not None:
        for n, value in enumerate(np.asarray(resonances, dtype=float), start=1):
            if value <= frequency_max:
                add(f"omega_L({n})", np.full(rows, value), 0)
    elif np.isfinite(longitudinal_frequency):
        # resonances k = σ̄ beyond MAX_FREQUENCY_RATIO lie where no point is
        # computed; the cap also keeps ω̄L = 1e-300 from asking for 1e300 loci
        with np.errstate(over="ignore", divide="ignore"):
            count = np.floor(frequency_max / longitudinal_frequency)
        count = int(min(count, MAX_FREQUENCY_RATIO)) if np.isfinite(count) else int(
            MAX_FREQUENCY_RATIO)
        for k in range(1, count + 1):
            add("omega_L" if k == 1 else f"{k}*omega_L",
                np.full(rows, k * longitudinal_frequency), 0)
    frequency = np.stack(columns, axis=1) if columns else np.zeros((rows, 0))
    return Loci(labels, frequency, np.asarray(kinds, dtype=np.int8))


def critical_thrust(modes: int, control_gain: float, sensor_station: float,
                    thrust_max: float = 200.0, step: float = 0.25,
                    tolerance: float = 1e-10, basis: Basis = BASIS_FREE_FREE) -> float:
    """Lowest thrust at which the constant-thrust system loses stability (Part I).

    Scans ``stable`` of :func:`stabmap.models.beam_thrust.constant_thrust_spectrum`
    and bisects the first change.  NaN if stable up to ``thrust_max``.
    """
    samples = np.arange(0.0, thrust_max + step, step)
    ones = np.ones_like(samples)
    stable = constant_thrust_spectrum(modes, samples, control_gain * ones,
                                      sensor_station * ones, basis=basis).stable
    brackets = find_brackets(samples, ~stable)
    onset = np.nonzero(brackets.rising)[0]
    if onset.size == 0:
        return float("nan")
    first = Brackets(brackets.row[onset[:1]], brackets.lower[onset[:1]],
                     brackets.upper[onset[:1]], brackets.rising[onset[:1]])

    def unstable(row: np.ndarray, x: np.ndarray) -> np.ndarray:
        ones_x = np.ones_like(x)
        return ~constant_thrust_spectrum(modes, x, control_gain * ones_x,
                                         sensor_station * ones_x, basis=basis).stable

    # four steps per spectrum call: 8 calls of 15 points, not 32 of one (24 ms)
    refined = bisect_flag(unstable, first, xtol=tolerance, levels=4)
    return float(0.5 * (refined.lower[0] + refined.upper[0]))


def assign_loci(lower: np.ndarray, upper: np.ndarray, loci: np.ndarray) -> np.ndarray:
    """Index of the locus nearest each interval (0 distance if inside), -1 if none.

    Parameters
    ----------
    lower, upper
        Interval edges of one row, shape (k,).
    loci
        Locus abscissae of that row, shape (L,), or of each interval's row,
        shape (k, L).
    """
    if lower.size == 0 or loci.size == 0:
        return np.full(lower.shape, -1, dtype=np.int16)
    loci = loci if loci.ndim == 2 else loci[None, :]
    distance = np.maximum(np.maximum(lower[:, None] - loci, loci - upper[:, None]), 0.0)
    distance = np.where(np.isfinite(distance), distance, np.inf)
    nearest = np.argmin(distance, axis=1)
    none = ~np.isfinite(distance[np.arange(lower.size), nearest])
    return np.where(none, -1, nearest).astype(np.int16)

"""Stability changes along the thrust axis: scan, hidden-change search, bisection, event kind.

A change is a coalescence of two frequencies (flutter) or a frequency through
zero (divergence); see :data:`MECHANISM_CODES`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabmap.models.beam_thrust.basis import BASIS_FREE_FREE, Basis, coordinate_count
from stabmap.models.beam_thrust.spectrum import (
    _BLOCK_ENTRIES,
    IMAG_TOLERANCE,
    Spectrum,
    constant_thrust_spectrum,
)
from stabmap.numerics.brackets import Brackets, bisect_flag

MECHANISM_NONE = 0
MECHANISM_COALESCENCE = 1
MECHANISM_DIVERGENCE = 2
MECHANISM_CODES: dict[int, str] = {
    MECHANISM_NONE: "none (no change below max_thrust, or unstable from the first sample)",
    MECHANISM_COALESCENCE: "coalescence of two frequencies (flutter): a complex pair appears "
                           "(onset) or splits into two real roots (end)",
    MECHANISM_DIVERGENCE: "a frequency through zero (divergence): a real (omega/omega_1)^2 "
                          "turns negative (onset) or positive again (end)",
}

# The same codes as CF flag meanings (one word each) for the files.
MECHANISM_FLAGS: dict[int, str] = {
    MECHANISM_NONE: "none",
    MECHANISM_COALESCENCE: "coalescence_flutter",
    MECHANISM_DIVERGENCE: "frequency_through_zero_divergence",
}
EVENT_FLAGS: dict[int, str] = {
    -2: "negative_root_through_zero_to_positive",
    -1: "complex_pair_splits_into_real_roots",
    0: "no_event",
    1: "real_roots_meet_as_complex_pair",
    2: "real_root_through_zero_to_negative",
}

EVENT_CODES: dict[int, str] = {
    1: "two real (omega/omega_1)^2 meet and become a complex pair",
    -1: "a complex pair splits into two real (omega/omega_1)^2",
    2: "a real (omega/omega_1)^2 passes through zero to negative",
    -2: "a negative (omega/omega_1)^2 passes through zero to positive",
}


def _signature(modes: int, rows: np.ndarray, thrust: np.ndarray, control_gain: np.ndarray,
               sensor_station: np.ndarray, basis: Basis = BASIS_FREE_FREE
               ) -> tuple[np.ndarray, np.ndarray, Spectrum]:
    """(complex pairs, negative roots) at points ``rows`` of a group and thrusts ``thrust``."""
    spectrum = constant_thrust_spectrum(modes, thrust, control_gain[rows], sensor_station[rows],
                                        basis=basis)
    return spectrum.complex_pairs, spectrum.negative, spectrum


def _nearness(spectrum: Spectrum) -> np.ndarray:
    """How far each point is from a change of type, per indicator, shape (n, m).

    Column 0: the real ω̄² closest to zero, signed (a zero crossing flips
    its sign); column k ≥ 1: the gap between the k-th and (k+1)-th real ω̄²
    in ascending order (a coalescence closes it).  NaN where there are fewer
    real roots.  The rigid zero root (Kθ·T̄0 = 0) is included, so that the
    columns correspond at T̄0 = 0 and just above it, where that root becomes
    the small rotation root.
    """
    values = spectrum.values
    is_real = np.abs(values.imag) <= IMAG_TOLERANCE * np.maximum(1.0, np.abs(values))
    real = np.where(is_real, values.real, np.nan)
    real = np.sort(real, axis=1)  # NaN last
    magnitude = np.where(np.isfinite(real), np.abs(real), np.inf)
    nearest = np.take_along_axis(real, np.argmin(magnitude, axis=1)[:, None], axis=1)
    return np.concatenate([nearest, np.diff(real, axis=1)], axis=1)


def _probe(modes: int, rows: np.ndarray, thrust: np.ndarray, control_gain: np.ndarray,
           sensor_station: np.ndarray, basis: Basis = BASIS_FREE_FREE
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Signature, nearness and its thrust derivative (forward difference; backward
    where the forward step crosses a change of type)."""
    here = constant_thrust_spectrum(modes, thrust, control_gain[rows], sensor_station[rows],
                                    basis=basis)
    step = 1e-7 * np.maximum(1.0, np.abs(thrust))
    ahead = constant_thrust_spectrum(modes, thrust + step, control_gain[rows],
                                     sensor_station[rows], basis=basis)
    near = _nearness(here)
    with np.errstate(invalid="ignore"):
        slope = (_nearness(ahead) - near) / step[:, None]
    # a change of type within the forward step (just below a located event):
    # the slope comes from the other side, as that end's prediction into the
    # interval below needs it (without it a dip below zero that closes just
    # under a coalescence went unseen: N = 5, Kθ = 0.1, ξG = 0.875, grid step
    # 100 reported 97.96 for the divergence at 25.76)
    jumped = np.nonzero((ahead.complex_pairs != here.complex_pairs)
                        | (ahead.negative != here.negative))[0]
    slope[jumped] = np.nan
    back = jumped[thrust[jumped] - step[jumped] >= 0.0]
    if back.size:
        behind = constant_thrust_spectrum(modes, thrust[back] - step[back],
                                          control_gain[rows[back]],
                                          sensor_station[rows[back]], basis=basis)
        with np.errstate(invalid="ignore"):
            backward = (near[back] - _nearness(behind)) / step[back, None]
        # a change within both steps: no usable slope, and nothing hidden can
        # fit in 1e-7 T̄0 anyway
        crossed = ((behind.complex_pairs != here.complex_pairs[back])
                   | (behind.negative != here.negative[back]))
        backward[crossed] = np.nan
        slope[back] = backward
    return here.complex_pairs, here.negative, near, slope


def _scan(modes: int, control_gain: np.ndarray, sensor_station: np.ndarray,
          samples: np.ndarray, basis: Basis = BASIS_FREE_FREE) -> tuple[np.ndarray, ...]:
    """Signature, nearness and its slope at every sample, in blocks of rows.

    Returns pairs (k, s), negative (k, s), near (k, s, m), slope (k, s, m).
    """
    k, s, m = control_gain.shape[0], samples.shape[0], coordinate_count(modes, basis)
    pairs = np.zeros((k, s), dtype=np.int64)
    negative = np.zeros((k, s), dtype=np.int64)
    near = np.full((k, s, m), np.nan)
    slope = np.full((k, s, m), np.nan)
    rows_per_block = max(1, _BLOCK_ENTRIES // (s * m * m))
    for start in range(0, k, rows_per_block):
        block = np.arange(start, min(k, start + rows_per_block))
        rows = np.repeat(block, s)
        p, q, n, d = _probe(modes, rows, np.tile(samples, block.size), control_gain,
                            sensor_station, basis=basis)
        pairs[block] = p.reshape(block.size, s)
        negative[block] = q.reshape(block.size, s)
        near[block] = n.reshape(block.size, s, m)
        slope[block] = d.reshape(block.size, s, m)
    return pairs, negative, near, slope


def _may_hide_change(near_a: np.ndarray, slope_a: np.ndarray, near_b: np.ndarray,
                     slope_b: np.ndarray, width: np.ndarray) -> np.ndarray:
    """True where a linear prediction from either end flips an indicator's sign.

    Ends without a usable slope (NaN: next to a located event) predict nothing.
    """
    with np.errstate(invalid="ignore", over="ignore"):  # an overflow to ±inf keeps its sign
        from_a = near_a + slope_a * width[:, None]
        from_b = near_b - slope_b * width[:, None]
        # a strict sign change (an exact zero, the rigid root, predicts nothing)
        flips = (near_a * from_a < 0) | (near_b * from_b < 0)
    return flips.any(axis=1)


_MAX_SEARCH_INTERVALS_PER_START = 64

# Relative width below which the search for hidden regions stops: a region of
# unstable thrust narrower than 1e-9 T̄0 has no engineering meaning and would
# only be resolved at the cost of ~30 more batched levels per near-miss.
HIDDEN_RESOLUTION = 1e-9

# The thrust scale T̄0 = T0 l²/EI = 1 (the Euler load is π²): the floor under
# the relative widths of the searches, for intervals that reach down to 0.
# It was the scan's smallest sample spacing, which made every width depend on
# the grid: with one step 0 .. 1e308 no hidden region below 1e299 was hunted.
THRUST_SCALE = 1.0

# Absolute floor of a located thrust's bracket, for a change at T̄0 = 0 only:
# below ~1e-12 the rotation root 6 T̄0 Kθ/λ1⁴ drowns in rounding, so no search
# probes closer to zero than that; every change above it is located to rtol
# relative to itself.
THRUST_FLOOR = 1e-12


def _tolerance(a: np.ndarray, b: np.ndarray, rtol: float) -> np.ndarray:
    """Width to which a change in [a, b] is located: rtol relative to the thrust there,
    with the absolute floor :data:`THRUST_FLOOR` (``bisect_flag``'s own rule)."""
    return np.maximum(THRUST_FLOOR, rtol * np.minimum(np.abs(a), np.abs(b)))


def _hidden_changes(modes: int, control_gain: np.ndarray, sensor_station: np.ndarray,
                    row: np.ndarray, a: np.ndarray, b: np.ndarray, base: np.ndarray,
                    near_a: np.ndarray, slope_a: np.ndarray, near_b: np.ndarray,
                    slope_b: np.ndarray, rtol: float, basis: Basis = BASIS_FREE_FREE
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points inside regions that open and close within an interval.

    An interval with the same signature ``base`` at both ends can still hide a
    coalescence region (two roots meet and split again) or a dip below zero.
    Where a linear prediction of any indicator (:func:`_nearness`) from
    either end, with its slope, changes sign inside the interval, the
    interval is bisected (batched over all such intervals); a midpoint whose
    signature differs reveals the hidden region; halves that no longer
    predict a sign change are dropped, so a near-miss stops once the halves
    are shorter than the distance to a sign change at the current slope.

    Returns
    -------
    index, inside, signature
        Which input intervals hide a change, a thrust inside each hidden
        region, and the signature (pairs, negative) there, shape (2, found).
    """
    candidate = _may_hide_change(near_a, slope_a, near_b, slope_b, b - a)
    origin = np.nonzero(candidate)[0]
    origin_count = origin.size
    row, a, b, base = row[origin], a[origin], b[origin], base[:, origin]
    near_a, slope_a = near_a[origin], slope_a[origin]
    near_b, slope_b = near_b[origin], slope_b[origin]
    found_origin, found_x, found_signature = [], [], []
    for _ in range(64):
        if a.size == 0:
            break
        middle = 0.5 * (a + b)
        p, q, n, d = _probe(modes, row, middle, control_gain, sensor_station, basis=basis)
        differs = (p != base[0]) | (q != base[1])
        done = np.zeros(a.shape, dtype=bool)
        if differs.any():
            found_origin.append(origin[differs])
            found_x.append(middle[differs])
            found_signature.append(np.stack([p[differs], q[differs]]))
            done = np.isin(origin, origin[differs])  # one point per interval suffices
        # regions narrower than HIDDEN_RESOLUTION (relative) are not hunted
        keep = ~done & ((b - a) > 2.0 * max(rtol, HIDDEN_RESOLUTION)
                        * np.maximum(np.abs(b), THRUST_SCALE))
        half = 0.5 * (b - a)
        left = keep & _may_hide_change(near_a, slope_a, n, d, half)
        right = keep & _may_hide_change(n, d, near_b, slope_b, half)
        row = np.concatenate([row[left], row[right]])
        origin = np.concatenate([origin[left], origin[right]])
        base = np.concatenate([base[:, left], base[:, right]], axis=1)
        a, b = (np.concatenate([a[left], middle[right]]),
                np.concatenate([middle[left], b[right]]))
        near_a = np.concatenate([near_a[left], n[right]])
        slope_a = np.concatenate([slope_a[left], d[right]])
        near_b = np.concatenate([n[left], near_b[right]])
        slope_b = np.concatenate([d[left], slope_b[right]])
        if a.size > max(_MAX_SEARCH_INTERVALS_PER_START * origin_count, 1000):
            break  # pathological growth: keep what was found
    if not found_origin:
        return np.zeros(0, dtype=int), np.zeros(0), np.zeros((2, 0), dtype=int)
    origins = np.concatenate(found_origin)
    unique, first = np.unique(origins, return_index=True)
    return unique, np.concatenate(found_x)[first], np.concatenate(found_signature,
                                                                  axis=1)[:, first]


# Passes of locate_events.  Each pass peels one change off the top of every
# interval whose ends differ, so one interval needs as many passes as it holds
# changes: 16 dropped the lowest ones silently (N = 10 over one step 0 .. 2000
# holds 23, and the critical thrust 25.66 came out NaN).  The bound only stops
# a runaway; rows still open there are reported (``unresolved``).
_MAX_PASSES = 10_000


def locate_events(
    modes: int,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    samples: np.ndarray,
    rtol: float,
    basis: Basis = BASIS_FREE_FREE,
) -> tuple[Brackets, np.ndarray, np.ndarray, np.ndarray]:
    """Every change of the spectrum's type along thrust, located to ``rtol``.

    Parameters
    ----------
    modes
        Number N of bending modes.
    control_gain, sensor_station
        Kθ and ξ_G of each point, shape (k,).
    samples
        Increasing thrusts T̄0 of the scan, shape (s,).
    rtol
        Relative width to which each event is located.
    basis
        Galerkin basis (:data:`BASES`), as :func:`constant_thrust_matrix`.

    Returns
    -------
    brackets
        One per event, ``row`` = point index, rows ascending and thrust
        ascending within a row; the event is at the midpoint, to ``rtol``
        relative.
    before, after
        Number of complex pairs (row 0) and of negative ω̄² (row 1) among
        the vibratory modes just below and just above each event, shape
        (2, events).
    unresolved
        Points whose changes were not all separated within ``_MAX_PASSES``
        passes, shape (k,) bool: their lists may lack the lowest changes.

    Notes
    -----
    1. The scan classifies every sample (batched eigenvalues) by its
       signature (complex pairs, negative roots) and records the indicators
       of :func:`_nearness` with their slopes.
    2. An interval whose end signatures differ is shrunk by batched
       bisection on "the signature equals the one at the upper end"
       (:func:`stabmap.numerics.brackets.bisect_flag`): bisection rather than
       a secant method because at a coalescence the imaginary part grows like
       the square root of the distance, and the signature is discrete; about
       log2(step/(rtol·T)) ≈ 30 batched calls for all brackets together.
    3. An interval with equal end signatures is searched for a hidden region
       (:func:`_hidden_changes`); a point found inside splits it in two.
    4. What is left of an interval on either side of a located change goes
       back to 2-3, so several changes within one sample step are separated.
    """
    control_gain = np.asarray(control_gain, dtype=float)
    sensor_station = np.asarray(sensor_station, dtype=float)
    samples = np.asarray(samples, dtype=float)
    k, s = control_gain.shape[0], samples.shape[0]
    pairs, negative, near, slope = _scan(modes, control_gain, sensor_station, samples, basis=basis)
    row, column = np.nonzero(np.ones((k, max(s - 1, 0)), dtype=bool))
    work = _Intervals(
        row, samples[column], samples[column + 1],
        np.stack([pairs[row, column], negative[row, column]]),
        np.stack([pairs[row, column + 1], negative[row, column + 1]]),
        near[row, column], slope[row, column], near[row, column + 1], slope[row, column + 1])
    model = (modes, control_gain, sensor_station)
    events: list[tuple[np.ndarray, ...]] = []
    unresolved = np.zeros(k, dtype=bool)
    for _ in range(_MAX_PASSES):  # each pass separates one more change per interval
        if work.row.size == 0:
            break
        changed = (work.sig_a != work.sig_b).any(axis=0)
        # equal ends: look for hidden regions, split where one is found
        wide = work.b - work.a > 2 * _tolerance(work.a, work.b, rtol)
        clean = np.nonzero(~changed & wide)[0]
        pieces = _split_at_hidden(model, work, clean, rtol, basis)
        # different ends: locate the change to the upper signature
        ch = np.nonzero(changed)[0]
        if ch.size:
            event, rest = _locate_changes(model, work, ch, rtol, basis)
            events.append(event)
            pieces += rest
        if not pieces:
            break
        work = _Intervals.concatenate(pieces)
    else:
        # changes left unseparated: never a shorter list that looks complete
        unresolved[work.row] = True
    return (*_sorted_events(events), unresolved)



@dataclass(frozen=True)
class _Intervals:
    """Thrust intervals still to search: row, ends, end signatures and nearness data.

    ``sig_a``, ``sig_b``: (2, n) signatures (complex pairs, negative roots) at
    the ends ``a`` < ``b``; ``near_*``, ``slope_*``: the :func:`_nearness`
    indicators and their slopes there.
    """

    row: np.ndarray
    a: np.ndarray
    b: np.ndarray
    sig_a: np.ndarray
    sig_b: np.ndarray
    near_a: np.ndarray
    slope_a: np.ndarray
    near_b: np.ndarray
    slope_b: np.ndarray

    @staticmethod
    def concatenate(pieces: list[tuple[np.ndarray, ...]]) -> _Intervals:
        """Pieces as (row, a, b, sig_a, sig_b, near_a, slope_a, near_b, slope_b)."""
        row, a, b = (np.concatenate([piece[i] for piece in pieces]) for i in range(3))
        sig_a, sig_b = (np.concatenate([piece[i] for piece in pieces], axis=1)
                        for i in (3, 4))
        near_a, slope_a, near_b, slope_b = (np.concatenate([piece[i] for piece in pieces])
                                            for i in range(5, 9))
        return _Intervals(row, a, b, sig_a, sig_b, near_a, slope_a, near_b, slope_b)


def _split_at_hidden(model: tuple[int, np.ndarray, np.ndarray], work: _Intervals,
                     clean: np.ndarray, rtol: float, basis: Basis
                     ) -> list[tuple[np.ndarray, ...]]:
    """Intervals with equal end signatures split at a hidden change, if one is found."""
    modes, control_gain, sensor_station = model
    w = work
    index, inside, inside_sig = _hidden_changes(
        modes, control_gain, sensor_station, w.row[clean], w.a[clean], w.b[clean],
        w.sig_a[:, clean], w.near_a[clean], w.slope_a[clean], w.near_b[clean], w.slope_b[clean],
        rtol, basis=basis)
    if not index.size:
        return []
    hidden = clean[index]
    _, _, n_in, d_in = _probe(modes, w.row[hidden], inside, control_gain, sensor_station,
                              basis=basis)
    return [(w.row[hidden], w.a[hidden], inside, w.sig_a[:, hidden], inside_sig,
             w.near_a[hidden], w.slope_a[hidden], n_in, d_in),
            (w.row[hidden], inside, w.b[hidden], inside_sig, w.sig_b[:, hidden],
             n_in, d_in, w.near_b[hidden], w.slope_b[hidden])]


def _locate_changes(model: tuple[int, np.ndarray, np.ndarray], work: _Intervals,
                    ch: np.ndarray, rtol: float, basis: Basis
                    ) -> tuple[tuple[np.ndarray, ...], list[tuple[np.ndarray, ...]]]:
    """Bisect the intervals whose ends differ; the event, and what is left on either side."""
    modes, control_gain, sensor_station = model
    w = work
    refined = _bisect_to_target(modes, control_gain, sensor_station, w.row[ch], w.a[ch],
                                w.b[ch], w.sig_b[:, ch], rtol, basis=basis)
    p_lo, q_lo, n_lo, d_lo = _probe(modes, w.row[ch], refined.lower, control_gain,
                                    sensor_station, basis=basis)
    _, _, n_hi, d_hi = _probe(modes, w.row[ch], refined.upper, control_gain,
                              sensor_station, basis=basis)
    at_lower = np.stack([p_lo, q_lo])
    event = (w.row[ch], refined.lower, refined.upper, at_lower, w.sig_b[:, ch])
    below = refined.lower - w.a[ch] > 2 * _tolerance(w.a[ch], refined.lower, rtol)
    above = w.b[ch] - refined.upper > 2 * _tolerance(refined.upper, w.b[ch], rtol)
    rest: list[tuple[np.ndarray, ...]] = [
        (w.row[ch][below], w.a[ch][below], refined.lower[below],
         w.sig_a[:, ch][:, below], at_lower[:, below], w.near_a[ch][below],
         w.slope_a[ch][below], n_lo[below], d_lo[below]),
        (w.row[ch][above], refined.upper[above], w.b[ch][above],
         w.sig_b[:, ch][:, above], w.sig_b[:, ch][:, above], n_hi[above],
         d_hi[above], w.near_b[ch][above], w.slope_b[ch][above])]
    return event, rest


def _sorted_events(events: list[tuple[np.ndarray, ...]]
                   ) -> tuple[Brackets, np.ndarray, np.ndarray]:
    """The located events as brackets, rows ascending and thrust ascending within a row."""
    if not events:
        empty = np.zeros(0, dtype=int)
        return (Brackets(empty, np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool)),
                np.zeros((2, 0), dtype=int), np.zeros((2, 0), dtype=int))
    e_row, e_lower, e_upper = (np.concatenate([e[i] for e in events]) for i in range(3))
    before, after = (np.concatenate([e[i] for e in events], axis=1) for i in (3, 4))
    order = np.lexsort((e_lower, e_row))
    located = Brackets(row=e_row[order], lower=e_lower[order], upper=e_upper[order],
                       rising=np.ones(order.shape, dtype=bool))
    return located, before[:, order], after[:, order]


def _bisect_to_target(modes: int, control_gain: np.ndarray, sensor_station: np.ndarray,
                      row: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                      target: np.ndarray, rtol: float, basis: Basis = BASIS_FREE_FREE
                      ) -> Brackets:
    """Shrink each [lower, upper] onto the change to the ``target`` signature, to
    ``rtol`` relative to the thrust there (:func:`_tolerance`)."""
    # bisect_flag hands its predicate the bracket's ``row``: give it the bracket
    # number so the predicate knows each bracket's point and target signature
    numbered = Brackets(row=np.arange(row.shape[0]), lower=lower, upper=upper,
                        rising=np.ones(row.shape, dtype=bool))

    def same_as_target(bracket: np.ndarray, x: np.ndarray) -> np.ndarray:
        p, q, _ = _signature(modes, row[bracket], x, control_gain, sensor_station, basis=basis)
        return (p == target[0, bracket]) & (q == target[1, bracket])

    return bisect_flag(same_as_target, numbered, xtol=THRUST_FLOOR, rtol=rtol)


def _event_kind(delta_complex: np.ndarray, delta_negative: np.ndarray) -> np.ndarray:
    """EVENT_CODES from the count changes; a new complex pair dominates."""
    return np.select(
        [delta_complex > 0, delta_complex < 0, delta_negative > 0, delta_negative < 0],
        [1, -1, 2, -2],
        0,
    ).astype(np.int8)

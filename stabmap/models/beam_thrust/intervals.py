"""Stable and unstable thrust intervals of each row, from the located stability changes."""

from __future__ import annotations

import numpy as np

from stabmap.models.base import (
    STATUS_NOT_CONVERGED,
    STATUS_OK,
)
from stabmap.models.beam_thrust.basis import BASIS_FREE_FREE, Basis
from stabmap.models.beam_thrust.events import (
    MECHANISM_COALESCENCE,
    MECHANISM_DIVERGENCE,
    _event_kind,
    _signature,
    locate_events,
)
from stabmap.models.beam_thrust.spectrum import IMAG_TOLERANCE

STATUS_TRUNCATED = 10


def _rank_in_row(row: np.ndarray) -> np.ndarray:
    """0, 1, 2, ... within each run of equal (sorted) ``row`` values."""
    if row.size == 0:
        return row.copy()
    starts = np.r_[0, np.nonzero(np.diff(row))[0] + 1]
    first = np.repeat(starts, np.diff(np.r_[starts, row.size]))
    return np.arange(row.size) - first


def stability_intervals(
    modes: int,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    samples: np.ndarray,
    rtol: float = 1e-8,
    max_intervals: int = 8,
    max_events: int = 16,
    basis: Basis = BASIS_FREE_FREE,
) -> dict[str, np.ndarray]:
    """Critical thrust, unstable thrust intervals and spectrum events, batched.

    Parameters
    ----------
    modes
        Number N of bending modes.
    control_gain, sensor_station
        Kθ and ξ_G of each point, shape (k,).
    samples
        Increasing thrusts of the scan, shape (s,); the scan ends at
        ``samples[-1]``.
    rtol
        Relative accuracy of every located thrust.
    max_intervals, max_events
        Widths of the interval and event arrays (NaN / 0 padded).
    basis
        Galerkin basis (:data:`BASES`), as :func:`constant_thrust_matrix`.

    Returns
    -------
    dict
        ``critical_thrust`` (k,), ``mechanism`` (k,) int8 (MECHANISM_CODES),
        ``critical_omega_sq`` (k,): ω̄² of the destabilising root there
        (the coalescence value, 0 for a divergence); ``unstable_lo``,
        ``unstable_hi``, ``onset_mechanism``, ``end_mechanism``
        (k, max_intervals); ``event_thrust``, ``event_kind`` (k, max_events);
        ``status`` (k,) int8 (STATUS_TRUNCATED where a list overflowed,
        STATUS_NOT_CONVERGED where the changes could not all be separated).

    Notes
    -----
    Stable means every vibratory ω̄² real and positive (Beal 1965, Part I);
    an unstable interval opens where that first fails and closes where it
    holds again (a coalescence region can close, Fig. 4a-b).  An interval
    still open at the end of the scan has ``unstable_hi = samples[-1]`` and
    ``end_mechanism = 0``.
    """
    samples = np.asarray(samples, dtype=float)
    k = np.asarray(control_gain).shape[0]
    out = {
        "critical_thrust": np.full(k, np.nan),
        "mechanism": np.zeros(k, dtype=np.int8),
        "critical_omega_sq": np.full(k, np.nan),
        "unstable_lo": np.full((k, max_intervals), np.nan),
        "unstable_hi": np.full((k, max_intervals), np.nan),
        "onset_mechanism": np.zeros((k, max_intervals), dtype=np.int8),
        "end_mechanism": np.zeros((k, max_intervals), dtype=np.int8),
        "event_thrust": np.full((k, max_events), np.nan),
        "event_kind": np.zeros((k, max_events), dtype=np.int8),
        "status": np.zeros(k, dtype=np.int8),
    }
    located, before, after, unresolved = locate_events(modes, control_gain, sensor_station,
                                                       samples, rtol, basis=basis)
    delta_complex, delta_negative = after - before
    where = 0.5 * (located.lower + located.upper)
    kind = _event_kind(delta_complex, delta_negative)
    truncated = np.zeros(k, dtype=bool)
    _store_events(out, located.row, where, kind, max_events, truncated)
    # stability changes are the events across which "stable" flips
    first = _signature(modes, np.arange(k), np.full(k, samples[0]), control_gain,
                       sensor_station, basis=basis)[2]
    initially = ~first.stable
    unstable_before = np.asarray((before > 0).any(axis=0))
    unstable_after = np.asarray((after > 0).any(axis=0))
    flip = np.nonzero(unstable_before != unstable_after)[0]
    f_row, f_where, f_rising = located.row[flip], where[flip], unstable_after[flip]
    f_mechanism = np.where(np.abs(kind[flip]) == 1, MECHANISM_COALESCENCE,
                           MECHANISM_DIVERGENCE).astype(np.int8)
    slot, rising = _store_intervals(out, f_row, f_where, f_rising, f_mechanism, initially,
                                    samples, max_intervals, truncated)
    # the critical thrust is the first onset; find the root that causes it
    out["critical_thrust"] = out["unstable_lo"][:, 0].copy()
    out["mechanism"] = out["onset_mechanism"][:, 0].copy()
    onset = np.nonzero(rising & (slot == 0))[0]
    if onset.size:
        points = f_row[onset]
        out["critical_omega_sq"][points] = _critical_omega_sq(
            modes, points, located.upper[flip][onset], f_mechanism[onset], control_gain,
            sensor_station, basis)
    out["status"] = np.select([unresolved, truncated], [STATUS_NOT_CONVERGED, STATUS_TRUNCATED],
                              STATUS_OK).astype(np.int8)
    return out


def _store_events(out: dict[str, np.ndarray], row: np.ndarray, where: np.ndarray,
                  kind: np.ndarray, max_events: int, truncated: np.ndarray) -> None:
    """Every event's thrust and kind, in its row's next slot; a full row is truncated."""
    rank = _rank_in_row(row)
    keep = rank < max_events
    truncated[row[~keep]] = True
    out["event_thrust"][row[keep], rank[keep]] = where[keep]
    out["event_kind"][row[keep], rank[keep]] = kind[keep]


def _store_intervals(out: dict[str, np.ndarray], f_row: np.ndarray, f_where: np.ndarray,
                     f_rising: np.ndarray, f_mechanism: np.ndarray, initially: np.ndarray,
                     samples: np.ndarray, max_intervals: int, truncated: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Unstable intervals from the stability flips: a rising flip opens one, a falling
    flip closes it; open at the start or the end of the scan takes the scan's end.

    Returns each flip's interval slot and which flips opened an interval that fits.
    """
    slot = (_rank_in_row(f_row) + initially[f_row]) // 2
    keep = slot < max_intervals
    truncated[f_row[~keep]] = True
    rising, falling = keep & f_rising, keep & ~f_rising
    out["unstable_lo"][f_row[rising], slot[rising]] = f_where[rising]
    out["onset_mechanism"][f_row[rising], slot[rising]] = f_mechanism[rising]
    out["unstable_hi"][f_row[falling], slot[falling]] = f_where[falling]
    out["end_mechanism"][f_row[falling], slot[falling]] = f_mechanism[falling]
    out["unstable_lo"][initially, 0] = samples[0]
    lo, hi = out["unstable_lo"], out["unstable_hi"]
    out["unstable_hi"] = np.where(np.isfinite(lo) & ~np.isfinite(hi), samples[-1], hi)
    return slot, rising


def _critical_omega_sq(modes: int, points: np.ndarray, thrust: np.ndarray,
                       mechanism: np.ndarray, control_gain: np.ndarray,
                       sensor_station: np.ndarray, basis: Basis) -> np.ndarray:
    """ω̄² of the root that destabilises each point just above its critical thrust:
    the real part of the pair that has just coalesced, 0 for a divergence."""
    spectrum = _signature(modes, points, thrust, control_gain, sensor_station, basis=basis)[2]
    values = np.where(spectrum.vibratory, spectrum.values, np.nan)
    coalesced = np.abs(values.imag) > IMAG_TOLERANCE * np.maximum(1.0, np.abs(values))
    # the pair that has just appeared has the smallest |Im|
    newest = np.argmin(np.where(coalesced, np.abs(values.imag), np.inf), axis=1)
    return np.where(
        mechanism == MECHANISM_COALESCENCE,
        values[np.arange(points.size), newest].real,
        0.0,
    )

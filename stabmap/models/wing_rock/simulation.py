"""Batched numerical simulation of the exact equations and the measures of a settled cycle."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from stabmap.models.wing_rock.equations import ExactSystem
from stabmap.numerics.scalar_ode import ScalarSystem


class _PointwiseField:
    """:meth:`ExactSystem.derivative` for :func:`integrate`: elementwise per point.

    Same formula and operation order as ``derivative`` (powers by repeated
    products, monomials as products over the four variables), but the monomial
    sums use ``np.add.accumulate``: ``np.sum`` over the monomial axis of an
    (m, 1) array sums pairwise and of an (m, n > 1) array sequentially, so a
    point's derivative would depend on whether it is alone.  The tables are
    built once per active set, which keeps the numpy calls per evaluation few.
    """

    def __init__(self, system: ExactSystem) -> None:
        self.max_power = int(system.exponents.max())
        # row of x_j^p in the stacked table [x^0; x^1; ...; x^max] of shape (4 (max+1), n)
        self.rows = system.exponents * 4 + np.arange(4)  # (m, 4)
        self.coefficients = system.coefficients  # (2, m, n)
        self.n1, self.n2 = system.n1, system.n2
        self.n1n2, self.ratio = system.n1 * system.n2, system.izz_over_iyy

    def __call__(self, state: np.ndarray) -> np.ndarray:
        powers = [np.ones_like(state), state]
        for _ in range(2, self.max_power + 1):
            powers.append(powers[-1] * state)
        table = np.concatenate(powers[: self.max_power + 1])[self.rows]  # (m, 4, n)
        monomials = table[:, 0] * table[:, 1] * table[:, 2] * table[:, 3]
        f1, f2 = np.add.accumulate(self.coefficients * monomials, axis=1)[:, -1]
        phi = state[0]
        # exact inverse of [[1, n1 φ], [n2 φ, 1 + (n2/n3) φ²]] (Eq. 14), as in derivative()
        m22 = 1.0 + self.ratio * phi * phi
        det = m22 - self.n1n2 * phi * phi
        out = np.empty_like(state)
        out[0] = state[1]
        out[1] = (m22 * f1 - self.n1 * phi * f2) / det
        out[2] = state[3]
        out[3] = (f2 - self.n2 * phi * f1) / det
        return out


# Below this many points a batch is integrated point by point in plain floats
# (numerics/scalar_ode.py): numpy's per-call overhead then costs more than the
# arithmetic.  Both routes give bitwise the same states, so the threshold only
# moves the cost (measured in docs/performance.md).
SCALAR_POINTS = 16


def scalar_system(system: ExactSystem, point: int = 0) -> ScalarSystem:
    """:class:`_PointwiseField` of one point as plain-float source for :func:`integrate_point`.

    The same operations in the same order: powers by repeated products, each
    monomial the left-to-right product of its non-trivial powers (the batched
    code multiplies by the exact 1.0 of ``x^0`` as well), f̂1, f̂2 summed in
    monomial order (``np.add.accumulate``), and the exact inverse of the mass
    matrix as in :meth:`_PointwiseField.__call__`.  Terms whose coefficient is
    0.0 at this point are left out: adding their ±0.0 to a sum leaves it
    unchanged but for the sign of an exactly zero sum (a state at rest, where
    -0.0 and 0.0 compare and compute alike downstream) and for non-finite
    monomials (in steps that are rejected either way).
    """
    exponents = tuple(tuple(int(e) for e in row) for row in system.exponents)
    zeros = tuple(tuple(bool(c == 0.0) for c in row) for row in system.coefficients[:, :, point])
    top = max(max(row) for row in exponents)
    body = [f"{{t}}p{i}_1 = {{x}}{i}" for i in range(4)]
    for power in range(2, top + 1):
        body += [f"{{t}}p{i}_{power} = {{t}}p{i}_{power - 1} * {{x}}{i}" for i in range(4)]
    for m, row in enumerate(exponents):
        if zeros[0][m] and zeros[1][m]:
            continue
        factors = [f"{{t}}p{i}_{e}" for i, e in enumerate(row) if e]
        body.append(f"{{t}}m{m} = {' * '.join(factors) if factors else '1.0'}")
    for name, letter, zero in (("f1", "a", zeros[0]), ("f2", "b", zeros[1])):
        terms = " + ".join(f"{letter}{m} * {{t}}m{m}" for m in range(len(exponents))
                           if not zero[m])
        body.append(f"{{t}}{name} = {terms or '0.0'}")
    body += [
        "{t}m22 = 1.0 + ratio * {x}0 * {x}0",
        "{t}det = {t}m22 - n1n2 * {x}0 * {x}0",
        "{out}0 = {x}1",
        "{out}1 = ({t}m22 * {t}f1 - n1 * {x}0 * {t}f2) / {t}det",
        "{out}2 = {x}3",
        "{out}3 = ({t}f2 - n2 * {x}0 * {t}f1) / {t}det",
    ]
    names = tuple(f"a{m}" for m in range(len(exponents))) + tuple(
        f"b{m}" for m in range(len(exponents))
    )
    return ScalarSystem(4, tuple(body), names + ("ratio", "n1n2", "n1", "n2"),
                        ("wing-rock exact system", exponents, zeros))


def _scalar_parameters(system: ExactSystem) -> list[list[float]]:
    """Per point: f̂1 and f̂2 coefficients, n2/n3, n1 n2, n1, n2 as the batched field has them."""
    n1n2 = system.n1 * system.n2
    return [
        system.coefficients[0, :, j].tolist() + system.coefficients[1, :, j].tolist()
        + [float(system.izz_over_iyy[j]), float(n1n2[j]), float(system.n1[j]),
           float(system.n2[j])]
        for j in range(system.size)
    ]


def integrate(
    system: ExactSystem,
    initial_state: np.ndarray,
    time: np.ndarray,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    divergence_bound: float = 1.5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate the exact equations for a batch, sampled at ``time``.

    Parameters
    ----------
    system
        Batched exact system (n points).
    initial_state
        Shape (4, n) [rad, rad/s].
    time
        Output times [s], increasing, ``time[0]`` the initial time.
    rtol, atol
        Tolerances of DOP853 for each point (its own RMS error norm over its four
        components, :func:`stabmap.numerics.batched_ode.integrate_batch`).
    divergence_bound
        |φ| or |θ| [rad] beyond which a point is declared divergent and frozen.

    Returns
    -------
    states, diverged, failed
        States of shape (4, n, len(time)), and two flags per point: diverged
        (beyond ``divergence_bound``), failed (the integrator stopped before
        the last time: step-size underflow or its step limit; NaN after).

    Notes
    -----
    Every point has its own steps and error control, and the right-hand side is
    elementwise per point, so a point's states are bitwise identical whatever
    the other points of the batch (chunk size, ``--jobs``, order).  A point that
    fails (step-size underflow) is NaN from there on.
    """
    from stabmap.numerics.batched_ode import (
        STATUS_DIVERGED,
        STATUS_MAX_STEPS,
        STATUS_STEP_UNDERFLOW,
        integrate_batch,
    )

    if system.size <= SCALAR_POINTS:
        return _integrate_points(system, initial_state, time, rtol, atol, divergence_bound)
    cache: dict[str, Any] = {"index": None, "field": None}

    def rhs(_t: np.ndarray, state: np.ndarray, index: np.ndarray) -> np.ndarray:
        if cache["index"] is not index:  # the active set changed: subset once
            cache["index"] = index
            subset = system if index.size == system.size else system.subset(index)
            cache["field"] = _PointwiseField(subset)
        return cache["field"](state)

    def beyond(_t: np.ndarray, state: np.ndarray, _index: np.ndarray) -> np.ndarray:
        return ~((np.abs(state[0]) < divergence_bound) & (np.abs(state[2]) < divergence_bound))

    result = integrate_batch(
        rhs,
        np.asarray(initial_state, dtype=float),
        np.asarray(time, dtype=float),
        rtol=rtol,
        atol=atol,
        diverged=beyond,
    )
    states = result.y
    diverged = (result.status == STATUS_DIVERGED) | np.any(
        (np.abs(states[0]) >= divergence_bound) | (np.abs(states[2]) >= divergence_bound), axis=1
    )
    # the integrator's own failure codes, kept apart from divergence: such a
    # point has NaN samples after the failure and must never be called ok
    failed = np.isin(result.status, (STATUS_STEP_UNDERFLOW, STATUS_MAX_STEPS)) & ~diverged
    return states, diverged, failed


def _integrate_points(
    system: ExactSystem,
    initial_state: np.ndarray,
    time: np.ndarray,
    rtol: float,
    atol: float,
    divergence_bound: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`integrate` point by point in plain floats (bitwise the batched route)."""
    from stabmap.numerics.batched_ode import (
        STATUS_DIVERGED,
        STATUS_MAX_STEPS,
        STATUS_STEP_UNDERFLOW,
    )
    from stabmap.numerics.scalar_ode import integrate_point

    start = np.asarray(initial_state, dtype=float)
    times = np.asarray(time, dtype=float)
    states = np.empty((4, system.size, times.size))
    status = np.empty(system.size, dtype=np.int8)
    for j, parameters in enumerate(_scalar_parameters(system)):
        states[:, j], status[j], _, _, _ = integrate_point(
            scalar_system(system, j), parameters, start[:, j].tolist(), times, rtol, atol,
            divergence_bound=divergence_bound, divergence_components=(0, 2),
        )
    diverged = (status == STATUS_DIVERGED) | np.any(
        (np.abs(states[0]) >= divergence_bound) | (np.abs(states[2]) >= divergence_bound), axis=1
    )
    failed = np.isin(status, (STATUS_STEP_UNDERFLOW, STATUS_MAX_STEPS)) & ~diverged
    return states, diverged, failed


def _peaks(signal: np.ndarray, sign: float) -> np.ndarray:
    """Parabola-refined local extrema (maxima for sign=+1) per row, NaN elsewhere."""
    y = sign * signal
    left, middle, right = y[:, :-2], y[:, 1:-1], y[:, 2:]
    is_peak = (middle > left) & (middle >= right)
    curvature = left - 2 * middle + right
    with np.errstate(invalid="ignore", divide="ignore"):
        vertex = middle - 0.125 * (right - left) ** 2 / curvature
    return np.where(is_peak, sign * vertex, np.nan)


@dataclass(frozen=True)
class CycleMeasures:
    """Measures of a settled oscillation over a sampling window, shape (n,).

    Attributes
    ----------
    roll_amplitude, roll_mean
        Half peak-to-peak (max φ − min φ)/2 and mean (max φ + min φ)/2 of φ
        [rad], max and min averaged over the window's parabola-refined peaks.
    roll_max_abs
        max |φ| = max(|max φ|, |min φ|) [rad], the same extrema; larger than
        ``roll_amplitude`` by |``roll_mean``| on an asymmetric cycle.
    roll_frequency
        From the upward crossings of the mean of φ [rad/s].
    pitch_mean, pitch_first_harmonic, pitch_second_harmonic
        Least-squares fit of θ = θ̄ + Σ_k (a_k cos kω t + b_k sin kω t), k = 1, 2:
        θ̄ and √(a_k² + b_k²) [rad].
    """

    roll_amplitude: np.ndarray
    roll_mean: np.ndarray
    roll_max_abs: np.ndarray
    roll_frequency: np.ndarray
    pitch_mean: np.ndarray
    pitch_first_harmonic: np.ndarray
    pitch_second_harmonic: np.ndarray


def measure_cycle(time: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> CycleMeasures:
    """Amplitude, frequency and pitch harmonics of sampled oscillations (n, k)."""
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: no peaks found
        maxima = np.nanmean(_peaks(roll, 1.0), axis=1)
        minima = np.nanmean(_peaks(roll, -1.0), axis=1)
        amplitude = 0.5 * (maxima - minima)
        mean = 0.5 * (maxima + minima)
        centred = roll - mean[:, None]
        up = (centred[:, :-1] < 0) & (centred[:, 1:] >= 0)
        fraction = centred[:, :-1] / (centred[:, :-1] - centred[:, 1:])
        crossing = np.where(up, time[None, :-1] + fraction * np.diff(time)[None, :], np.nan)
        count = np.sum(up, axis=1)
        first, last = np.nanmin(crossing, axis=1), np.nanmax(crossing, axis=1)
        frequency = np.where(count >= 2, 2 * np.pi * (count - 1) / (last - first), np.nan)
    # least squares for the pitch harmonics, batched normal equations
    phase = frequency[:, None] * (time - time[0])[None, :]
    basis = np.stack(
        [np.ones_like(phase), np.cos(phase), np.sin(phase), np.cos(2 * phase), np.sin(2 * phase)],
        axis=1,
    )  # (n, 5, k)
    good = np.isfinite(frequency)
    fit = np.full((roll.shape[0], 5), np.nan)
    if good.any():
        b = basis[good]
        normal = np.einsum("nik,njk->nij", b, b)
        rhs = np.einsum("nik,nk->ni", b, pitch[good])
        fit[good] = np.linalg.solve(normal, rhs[..., None])[..., 0]
    small = amplitude < 1e-9  # at rest: no oscillation to measure
    zero_or = lambda x: np.where(small, 0.0, x)  # noqa: E731
    return CycleMeasures(
        roll_amplitude=zero_or(amplitude),
        roll_mean=zero_or(mean),
        roll_max_abs=zero_or(np.maximum(np.abs(maxima), np.abs(minima))),
        roll_frequency=np.where(small, np.nan, frequency),
        pitch_mean=np.where(small, np.mean(pitch, axis=1), fit[:, 0]),
        pitch_first_harmonic=zero_or(np.hypot(fit[:, 1], fit[:, 2])),
        pitch_second_harmonic=zero_or(np.hypot(fit[:, 3], fit[:, 4])),
    )


@dataclass(frozen=True)
class SettledResponse:
    """Long-time simulation of a batch from one initial state.

    Attributes
    ----------
    measures
        Cycle measures over the last segment (NaN where diverged).
    diverged, settled
        Flags per point.
    settle_time
        Simulated time at which the point was declared settled (or stopped) [s].
    final_state
        State at ``settle_time``, shape (4, n) (a point on the attractor).
    failed
        The integrator stopped early (step-size underflow, step limit) or
        returned NaN; such a point's measures are NaN and it is neither
        settled nor diverged.
    """

    measures: CycleMeasures
    diverged: np.ndarray
    settled: np.ndarray
    settle_time: np.ndarray
    final_state: np.ndarray
    failed: np.ndarray


def simulate_to_attractor(
    system: ExactSystem,
    initial_state: np.ndarray,
    segment: float = 20.0,
    max_duration: float = 600.0,
    sample_interval: float = 0.02,
    settle_tolerance: float = 1e-4,
    settle_floor: float = 2e-4,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    divergence_bound: float = 1.0,
) -> SettledResponse:
    """Integrate segment by segment until each point's oscillation stops changing.

    A point is *settled* when amplitude and mean of φ over a segment differ from
    those of the previous segment by less than ``settle_tolerance`` × max(amplitude,
    ``settle_floor``) [rad]; settled and diverged points leave the batch, so the
    cost follows the slowest point only while it runs.  Transients are thereby
    discarded: the measures are those of the last segment.
    """
    n = system.size
    active = np.arange(n)
    state = np.asarray(initial_state, dtype=float).copy()
    previous: CycleMeasures | None = None
    keys = CycleMeasures.__dataclass_fields__
    result = {k: np.full(n, np.nan) for k in keys}
    diverged = np.zeros(n, dtype=bool)
    failed = np.zeros(n, dtype=bool)
    settled = np.zeros(n, dtype=bool)
    settle_time = np.full(n, np.nan)
    samples = int(round(segment / sample_interval)) + 1
    start = 0.0
    while active.size and start < max_duration - 1e-9:
        time = start + np.linspace(0.0, segment, samples)
        states, went, broke = integrate(
            system.subset(active), state[:, active], time, rtol, atol, divergence_bound
        )
        # an integrator failure (or any NaN) ends the point like a divergence
        # (NaN measures) but is recorded apart as a failure, not a divergence
        broke |= ~went & ~np.all(np.isfinite(states), axis=(0, 2))
        failed[active[broke]] = True
        went |= broke
        measures = measure_cycle(time, states[0], states[2])
        done = went.copy()
        if previous is not None:
            scale = settle_tolerance * np.maximum(measures.roll_amplitude, settle_floor)
            steady = (np.abs(measures.roll_amplitude - previous.roll_amplitude) <= scale) & (
                np.abs(measures.roll_mean - previous.roll_mean) <= scale
            )
            settled[active[steady & ~went]] = True
            done |= steady
        start = time[-1]
        end_of_run = start >= max_duration - 1e-9
        record = done | end_of_run
        for key in keys:
            values = getattr(measures, key)
            result[key][active[record]] = np.where(went[record], np.nan, values[record])
        diverged[active[went & ~broke]] = True
        settle_time[active[record]] = start
        state[:, active] = states[:, :, -1]
        keep = ~done
        previous = CycleMeasures(**{k: getattr(measures, k)[keep] for k in keys})
        active = active[keep]
    return SettledResponse(CycleMeasures(**result), diverged, settled, settle_time, state, failed)

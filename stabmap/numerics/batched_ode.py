"""Batched explicit Runge-Kutta integration with per-point step-size control.

A batch of ``n`` independent initial-value problems ``y' = f(t, y)`` of the same
dimension ``dim`` is integrated together, but every point has its *own* time,
step size, error norm, accept/reject decision and step-size controller: the
points share numpy calls, not numerics.  The result of a point is therefore
**bitwise identical** whether it is integrated alone or inside any batch, in
any order, provided the right-hand side satisfies the contract below.

Method
------
Dormand-Prince 8(5,3) (``DOP853``), with the coefficients of scipy's published
tableau (:mod:`scipy.integrate._ivp.dop853_coefficients`, read at import), the
same error estimate, step-size controller and initial step selection as
``scipy.integrate.solve_ivp(method="DOP853")`` applied to one point, and the
7th-order dense output (three extra stages per accepted step) to sample all
points on a common time grid ``t_eval``.

Layout and the contract on ``f``
--------------------------------
States are ``(dim, n)``: component first, point last (column ``j`` is point
``j``).  ``f(t, y, index)`` receives the times ``t`` of shape ``(m,)``, the
states ``y`` of shape ``(dim, m)`` and ``index`` (``(m,)`` int), the positions
in the full batch of the ``m`` still active points, and returns ``(dim, m)``.
It must be *elementwise per point*: column ``j`` of the result may depend only
on ``t[j]``, ``y[:, j]`` and ``index[j]``, and its rounding must not depend on
``m`` or on the other columns.  Elementwise ufuncs (``+ - * /``, ``sqrt``,
``exp``, ``sin``...) qualify; matrix products (BLAS), and numpy reductions over
an axis of the ``(..., m)`` arrays do **not** in general (``np.sum`` over axis 0
of an ``(k, 1)`` array uses pairwise summation, of ``(k, m > 1)`` a sequential
one); use ``np.add.accumulate`` or explicit loops instead.  The same ``index``
object is passed until the active set shrinks, so ``f`` may cache per-subset
parameters keyed on ``index`` identity.

The integrator itself never reduces across points: norms are sums over the
``dim`` components of one point, written as explicit loops.

References
----------
E. Hairer, S. P. Norsett, G. Wanner, *Solving Ordinary Differential Equations
I: Nonstiff Problems*, 2nd ed., Springer (1993), Sec. II.4 (initial step),
II.5 (DOP853), II.6 (dense output).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from stabmap.numerics.dop853_tableau import dop853_coefficients as _dop853

__all__ = [
    "STATUS_DIVERGED",
    "STATUS_MAX_STEPS",
    "STATUS_OK",
    "STATUS_STEP_UNDERFLOW",
    "BatchedOdeResult",
    "integrate_batch",
]

STATUS_OK = 0
STATUS_STEP_UNDERFLOW = 1
STATUS_MAX_STEPS = 2
STATUS_DIVERGED = 3

STATUS_MEANINGS = {
    STATUS_OK: "reached the last output time",
    STATUS_STEP_UNDERFLOW: "step size fell below 10 ulp of t (stiff or singular)",
    STATUS_MAX_STEPS: "max_steps accepted steps without reaching the end",
    STATUS_DIVERGED: "stopped by the divergence callback; later samples hold the stopped state",
}

# controller constants of scipy.integrate._ivp.rk (same values, one point at a time)
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_ERROR_ESTIMATOR_ORDER = 7
_ERROR_EXPONENT = -1.0 / (_ERROR_ESTIMATOR_ORDER + 1)

_N_STAGES = _dop853.N_STAGES  # 12
_C = _dop853.C
_A = _dop853.A
_B = _dop853.B
_E3 = _dop853.E3
_E5 = _dop853.E5
_D = _dop853.D

RightHandSide = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
DivergenceTest = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class BatchedOdeResult:
    """States of a batch on a common time grid, with a status per point.

    Attributes
    ----------
    t
        Output times, shape (k,).
    y
        States, shape (dim, n, k).  NaN after a failure (underflow, max steps);
        after divergence, the state at which the point was stopped.
    status
        int8 per point, one of ``STATUS_*`` (see ``STATUS_MEANINGS``).
    steps, rejected
        Accepted and rejected steps per point.
    t_stop
        Time each point reached [units of t].
    """

    t: np.ndarray
    y: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    rejected: np.ndarray
    t_stop: np.ndarray

    @property
    def success(self) -> np.ndarray:
        """True where the point reached ``t[-1]``."""
        return self.status == STATUS_OK


class _Weights:
    """Rows of tableau weights, applied to stacked stages in a fixed stage order."""

    def __init__(self, rows: np.ndarray) -> None:
        rows = np.atleast_2d(rows)
        self.columns = np.flatnonzero(np.any(rows != 0, axis=0))
        self.weights = rows[:, self.columns, None, None]  # (r, k, 1, 1)

    def __call__(self, stages: np.ndarray) -> np.ndarray:
        """Σ_j w_rj K_j, shape (r, dim, m), summed in the order j = 0, 1, ....

        ``np.add.accumulate`` is sequential by definition whatever the shape, so the
        rounding of a point does not depend on the number of points (``np.sum`` may
        switch to pairwise summation when the point axis has length 1).
        """
        return np.add.accumulate(self.weights * stages[self.columns], axis=1)[:, -1]


_STAGE_WEIGHTS = {s: _Weights(_A[s]) for s in range(1, _dop853.N_STAGES_EXTENDED)}
_SOLUTION_WEIGHTS = _Weights(np.concatenate([_B, [0.0] * 4]))
_ERROR_WEIGHTS = _Weights(np.stack([np.concatenate([e, [0.0] * 3]) for e in (_E5, _E3)]))
_DENSE_WEIGHTS = _Weights(_D)


def _squared_norm(x: np.ndarray) -> np.ndarray:
    """Σ_i x_i² over the components (axis 0) of each point, in a fixed order."""
    total = x[0] * x[0]
    for i in range(1, x.shape[0]):
        total = total + x[i] * x[i]
    return total


def _initial_step(
    fun: RightHandSide,
    t0: np.ndarray,
    y0: np.ndarray,
    f0: np.ndarray,
    index: np.ndarray,
    interval: float,
    max_step: float,
    rtol: float,
    atol: float,
) -> np.ndarray:
    """Per-point initial step (Hairer et al. II.4, as scipy's ``select_initial_step``)."""
    dim = y0.shape[0]
    scale = atol + np.abs(y0) * rtol
    d0 = np.sqrt(_squared_norm(y0 / scale) / dim)
    d1 = np.sqrt(_squared_norm(f0 / scale) / dim)
    with np.errstate(divide="ignore", invalid="ignore"):
        h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / d1)
    h0 = np.minimum(h0, interval)
    f1 = fun(t0 + h0, y0 + h0 * f0, index)
    d2 = np.sqrt(_squared_norm((f1 - f0) / scale) / dim) / h0
    small = (d1 <= 1e-15) & (d2 <= 1e-15)
    with np.errstate(divide="ignore"):
        h1 = np.where(
            small,
            np.maximum(1e-6, h0 * 1e-3),
            (0.01 / np.maximum(d1, d2)) ** (1.0 / (_ERROR_ESTIMATOR_ORDER + 1)),
        )
    return np.minimum(np.minimum(100 * h0, h1), min(interval, max_step))


def integrate_batch(
    fun: RightHandSide,
    y0: np.ndarray,
    t_eval: np.ndarray,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_step: float = np.inf,
    first_step: float | None = None,
    max_steps: int = 1_000_000,
    diverged: DivergenceTest | None = None,
) -> BatchedOdeResult:
    """Integrate a batch of ODEs with DOP853, each point with its own steps.

    Parameters
    ----------
    fun
        ``fun(t, y, index) -> dy/dt``: times (m,), states (dim, m), positions of
        the active points in the batch (m,) int; returns (dim, m).  Must be
        elementwise per point (see the module notes) for the bitwise
        batch-independence to hold.
    y0
        Initial states, shape (dim, n).
    t_eval
        Output times, shape (k,), strictly increasing; ``t_eval[0]`` is the
        initial time and ``t_eval[-1]`` the final one, common to all points.
    rtol, atol
        Relative and absolute tolerances of each point: the local error
        estimate ``e`` of a point is accepted when the RMS over its own ``dim``
        components of ``e_i / (atol + rtol max(|y_i|, |y_i,new|))`` is below 1
        (scipy's DOP853 norm).
    max_step
        Largest step [units of t].
    first_step
        Initial step for every point; default: chosen per point (Hairer II.4).
    max_steps
        Accepted steps per point before it is stopped with ``STATUS_MAX_STEPS``.
    diverged
        Optional ``diverged(t, y, index) -> bool (m,)``, elementwise per point,
        checked on every accepted state; a point for which it is true stops with
        ``STATUS_DIVERGED`` and its later samples hold that state.

    Returns
    -------
    BatchedOdeResult
        States (dim, n, k), status, step counts.

    Notes
    -----
    Each iteration takes one step attempt for every active point at that
    point's (t, h); points that finish, diverge or fail leave the active set
    (the arrays are compacted), so they cost nothing afterwards.  The loop
    stays in one function because its ten per-point arrays are compacted
    together; the attempt (:func:`_dop853_attempt`), the step control
    (:func:`_step_control`) and the dense output (:func:`_sample`) are apart.
    """
    y0 = np.array(y0, dtype=float, ndmin=2)
    t_eval = np.asarray(t_eval, dtype=float)
    if y0.ndim != 2:
        raise ValueError(f"y0 must have shape (dim, n), got {y0.shape}")
    if t_eval.ndim != 1 or t_eval.size < 1 or np.any(np.diff(t_eval) <= 0):
        raise ValueError("t_eval must be a non-empty, strictly increasing 1-D array")
    if not (rtol > 0 and atol >= 0):
        raise ValueError(f"need rtol > 0 and atol >= 0, got {rtol}, {atol}")
    dim, n = y0.shape
    k = t_eval.size
    t0, t_end = float(t_eval[0]), float(t_eval[-1])
    out = np.full((dim, n, k), np.nan)
    out[:, :, 0] = y0
    status = np.full(n, STATUS_OK, dtype=np.int8)
    steps_out = np.zeros(n, dtype=np.int64)
    rejected_out = np.zeros(n, dtype=np.int64)
    t_stop = np.full(n, t0)
    if k == 1 or n == 0:
        return BatchedOdeResult(t_eval, out, status, steps_out, rejected_out, t_stop)

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        index = np.arange(n)
        t = np.full(n, t0)
        y = y0.copy()
        f = fun(t, y, index)
        if first_step is None:
            h_abs = _initial_step(fun, t, y, f, index, t_end - t0, max_step, rtol, atol)
        else:
            h_abs = np.full(n, min(float(first_step), t_end - t0, max_step))
        stages = np.empty((_dop853.N_STAGES_EXTENDED, dim, n))
        retry = np.zeros(n, dtype=bool)  # the last attempt of this step was rejected
        steps = np.zeros(n, dtype=np.int64)
        rejected = np.zeros(n, dtype=np.int64)
        next_out = np.ones(n, dtype=np.int64)  # next output sample to fill
        if diverged is not None:
            stop = np.asarray(diverged(t, y, index), dtype=bool)
            status[stop] = STATUS_DIVERGED

        while True:
            # points that are done leave the active set
            done = (t >= t_end) | (status[index] != STATUS_OK)
            if done.any():
                gone = index[done]
                steps_out[gone], rejected_out[gone], t_stop[gone] = (
                    steps[done],
                    rejected[done],
                    t[done],
                )
                for j, point in zip(np.flatnonzero(done), gone, strict=True):
                    if status[point] == STATUS_DIVERGED:
                        out[:, point, next_out[j] :] = y[:, j, None]
                keep = ~done
                if not keep.any():
                    break
                index, t, y, f, h_abs = index[keep], t[keep], y[:, keep], f[:, keep], h_abs[keep]
                retry, steps, rejected, next_out = (
                    retry[keep],
                    steps[keep],
                    rejected[keep],
                    next_out[keep],
                )

            # step size: clipped on a fresh step, underflow on a retry (as scipy)
            min_step = 10 * np.abs(np.nextafter(t, np.inf) - t)
            fresh = ~retry
            h_abs = np.where(fresh & (h_abs > max_step), max_step, h_abs)
            h_abs = np.where(fresh & (h_abs < min_step), min_step, h_abs)
            underflow = ~(h_abs >= min_step)  # also catches NaN
            if underflow.any():
                status[index[underflow]] = STATUS_STEP_UNDERFLOW
                continue
            t_new = t + h_abs
            t_new = np.where(t_new > t_end, t_end, t_new)
            h = t_new - t

            if stages.shape[2] != index.size:
                stages = np.empty((_dop853.N_STAGES_EXTENDED, dim, index.size))
            y_new, f_new = _dop853_attempt(fun, stages, t, y, f, h, t_new, index)
            accept, factor = _step_control(stages, y, y_new, h, retry, rtol, atol)
            h_abs = h_abs * factor
            retry = ~accept
            rejected = rejected + retry

            if accept.any():
                _sample(
                    stages, fun, t, t_new, h, y, y_new, f_new, accept, index, t_eval, next_out, out
                )
                t = np.where(accept, t_new, t)
                y = np.where(accept, y_new, y)
                f = np.where(accept, f_new, f)
                steps = steps + accept
                over = accept & (steps >= max_steps) & (t < t_end)
                status[index[over]] = STATUS_MAX_STEPS
                if diverged is not None:
                    stop = index[accept & np.asarray(diverged(t, y, index), dtype=bool)]
                    status[stop[status[stop] == STATUS_OK]] = STATUS_DIVERGED
    return BatchedOdeResult(t_eval, out, status, steps_out, rejected_out, t_stop)


def _dop853_attempt(fun: RightHandSide, stages: np.ndarray, t: np.ndarray, y: np.ndarray,
                    f: np.ndarray, h: np.ndarray, t_new: np.ndarray, index: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """One DOP853 step attempt of every active point: ``stages`` filled in place.

    The 12 stages (stage 12 is f at the new state, FSAL); returns the new state
    and f there.
    """
    stages[0] = f
    for s in range(1, _N_STAGES):
        dy = _STAGE_WEIGHTS[s](stages)[0] * h
        stages[s] = fun(t + _C[s] * h, y + dy, index)
    y_new = y + h * _SOLUTION_WEIGHTS(stages)[0]
    f_new = fun(t_new, y_new, index)
    stages[_N_STAGES] = f_new
    return y_new, f_new


def _step_control(stages: np.ndarray, y: np.ndarray, y_new: np.ndarray, h: np.ndarray,
                  retry: np.ndarray, rtol: float, atol: float) -> tuple[np.ndarray, np.ndarray]:
    """Accepted attempts and the factor of each point's next step (scipy's DOP853 rules).

    The error norm of each point is taken over its own components; the step
    may not grow right after a rejection.
    """
    dim = y.shape[0]
    scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
    error = _ERROR_WEIGHTS(stages) / scale
    err5 = _squared_norm(error[0])
    err3 = _squared_norm(error[1])
    zero = (err5 == 0) & (err3 == 0)
    with np.errstate(divide="ignore"):
        error_norm = np.where(zero, 0.0, h * err5 / np.sqrt((err5 + 0.01 * err3) * dim))
        power = _SAFETY * error_norm**_ERROR_EXPONENT
    finite = np.isfinite(error_norm) & np.all(np.isfinite(y_new), axis=0)
    accept = finite & (error_norm < 1)
    grow = np.where(error_norm == 0, _MAX_FACTOR, np.minimum(_MAX_FACTOR, power))
    grow = np.where(retry, np.minimum(1.0, grow), grow)
    shrink = np.where(finite, np.maximum(_MIN_FACTOR, power), _MIN_FACTOR)
    return accept, np.where(accept, grow, shrink)


def _sample(
    stages: np.ndarray,
    fun: RightHandSide,
    t: np.ndarray,
    t_new: np.ndarray,
    h: np.ndarray,
    y: np.ndarray,
    y_new: np.ndarray,
    f_new: np.ndarray,
    accept: np.ndarray,
    index: np.ndarray,
    t_eval: np.ndarray,
    next_out: np.ndarray,
    out: np.ndarray,
) -> None:
    """Fill the output samples in (t, t_new] of accepted points (DOP853 dense output)."""
    k = t_eval.size
    pending = accept & (next_out < k)
    pending[pending] = t_eval[next_out[pending]] <= t_new[pending]
    if not pending.any():
        return
    # extra stages 13..15 and the interpolant: for all active points (the cost is
    # in the number of numpy calls, and ``fun`` keeps seeing the same ``index``)
    for s in range(_N_STAGES + 1, _dop853.N_STAGES_EXTENDED):
        dy = _STAGE_WEIGHTS[s](stages)[0] * h
        stages[s] = fun(t + _C[s] * h, y + dy, index)
    delta = y_new - y
    f_old = stages[0]
    coefficients = np.empty((_D.shape[0] + 3,) + y.shape)
    coefficients[0] = delta
    coefficients[1] = h * f_old - delta
    coefficients[2] = 2 * delta - h * (f_new + f_old)
    coefficients[3:] = h * _DENSE_WEIGHTS(stages)
    # every (point, sample) pair of this step at once: a point's samples are the
    # consecutive slots next_out .. (last t_eval <= t_new); the interpolant is
    # elementwise, so each value is that of a one-sample-at-a-time evaluation
    sel = np.flatnonzero(pending)
    first = next_out[sel]
    counts = np.searchsorted(t_eval, t_new[sel], side="right") - first
    owner = np.repeat(np.arange(sel.size), counts)
    slot = first[owner] + (np.arange(owner.size) - (np.cumsum(counts) - counts)[owner])
    point = sel[owner]
    x = (t_eval[slot] - t[point]) / h[point]
    complement = 1 - x
    coefficients = coefficients[:, :, point]
    value = coefficients[-1] * x  # Horner in x and 1 - x (scipy's Dop853DenseOutput)
    for i in range(1, coefficients.shape[0]):
        value = (value + coefficients[-1 - i]) * (x if i % 2 == 0 else complement)
    exact = t_eval[slot] == t_new[point]
    out[:, index[point], slot] = np.where(exact, y_new[:, point], y[:, point] + value)
    next_out[sel] += counts

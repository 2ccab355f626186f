"""One point of :func:`~stabmap.numerics.batched_ode.integrate_batch` in plain Python floats.

For a handful of points numpy's per-call overhead (a microsecond per call, some
700 calls per DOP853 step of the batched integrator) costs far more than the
arithmetic of a 4-dimensional system.  This module integrates *one* point with
the same method, the same error norm, step-size controller, initial step,
divergence stop and dense output as ``integrate_batch``, written out as
straight-line Python float code: the twelve (plus three dense-output) stages,
the right-hand side inlined in each stage, generated once per right-hand side
structure and compiled.

Every floating-point operation is the batched integrator's operation on that
point's column, in the same order (tableau sums over the nonzero weights in
stage order, ``(sum) * h`` then ``y + dy``, RMS norms summed over the components
in order, the same ``pow``/``sqrt``); the results are therefore **bitwise**
those of ``integrate_batch`` (``tests/unit/test_batched_ode.py`` and
``tests/unit/test_wing_rock.py`` compare them on full simulations).  The only
deviations are where numpy would produce NaN or inf from a division by zero or
``0 ** -x``: such values only ever feed a rejected step or a stopped point in
both versions (the guards are commented where they are).

References
----------
E. Hairer, S. P. Norsett, G. Wanner, *Solving Ordinary Differential Equations
I: Nonstiff Problems*, 2nd ed., Springer (1993), Sec. II.4-II.6.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from stabmap.numerics.batched_ode import (
    _ERROR_ESTIMATOR_ORDER,
    _ERROR_EXPONENT,
    _MAX_FACTOR,
    _MIN_FACTOR,
    _SAFETY,
    STATUS_DIVERGED,
    STATUS_MAX_STEPS,
    STATUS_OK,
    STATUS_STEP_UNDERFLOW,
)
from stabmap.numerics.dop853_tableau import dop853_coefficients as _dop853

__all__ = ["ScalarSystem", "integrate_point"]

_N_STAGES = _dop853.N_STAGES  # 12; stage 12 is f at the new state
_N_EXTENDED = _dop853.N_STAGES_EXTENDED  # 16: stages 13..15 for the dense output


@dataclass(frozen=True)
class ScalarSystem:
    """A right-hand side as Python source, for :func:`integrate_point`.

    Attributes
    ----------
    dim
        Number of state components.
    body
        Function body lines (no indentation) computing ``{out}0 .. {out}{dim-1}``
        from ``{x}0 .. {x}{dim-1}``; ``{x}`` and ``{out}`` are substituted with
        the stage's variable prefixes, ``{t}`` with a temporary prefix (prefix
        every other name the body assigns with it).  It may read the names in
        ``parameters``, which must not be of the integrator's own forms
        (``y0``, ``w0``, ``k0_0``, ``x1_0``, ``d0``, ``c1_0``, ``e5``, ``h``).
    parameters
        Names of the plain-float parameters the body reads, passed per point
        to :func:`integrate_point`.
    key
        Hashable identity of the body (the compiled code is cached on it).
    """

    dim: int
    body: tuple[str, ...]
    parameters: tuple[str, ...]
    key: object


def _number(value: float) -> str:
    return f"({float(value)!r})"


def _weighted(row: np.ndarray, columns: np.ndarray, component: int) -> str:
    """The sequential sum Σ_j w_j K_j over the nonzero columns, as ``_Weights`` does it."""
    return " + ".join(f"{_number(row[j])} * k{j}_{component}" for j in columns)


def _rhs(system: ScalarSystem, x: str, out: str, temporary: str) -> list[str]:
    return ["    " + line.format(x=x, out=out, t=temporary) for line in system.body]


def _source(system: ScalarSystem) -> str:
    """``attempt`` (stages 1..12, y_new, error sums) and ``dense`` (stages 13..15)."""
    dim = system.dim
    unpack = ", ".join(system.parameters) + ("," if len(system.parameters) == 1 else "")
    rows = [f"y{i}" for i in range(dim)]
    lines = [
        "def attempt(y, f, h, scale_of, parameters):",
        f"    {unpack} = parameters",
        f"    {', '.join(rows)}, = y",
        f"    {', '.join(f'k0_{i}' for i in range(dim))}, = f",
    ]
    columns = {s: np.flatnonzero(_dop853.A[s]) for s in range(1, _N_EXTENDED)}
    for s in range(1, _N_STAGES):
        for i in range(dim):
            lines.append(f"    x{s}_{i} = y{i} + ({_weighted(_dop853.A[s], columns[s], i)}) * h")
        lines += _rhs(system, f"x{s}_", f"k{s}_", f"s{s}_")
    b_columns = np.flatnonzero(_dop853.B)
    for i in range(dim):
        lines.append(f"    w{i} = y{i} + h * ({_weighted(_dop853.B, b_columns, i)})")
    lines += _rhs(system, "w", "k12_", "s12_")
    # error estimates: both rows' sums divided by the scale (as _step_control)
    e_columns = np.flatnonzero((_dop853.E5 != 0) | (_dop853.E3 != 0))
    lines.append("    scale = scale_of(y, (" + ", ".join(f"w{i}" for i in range(dim)) + ",))")
    for name, row in (("e5", _dop853.E5), ("e3", _dop853.E3)):
        for i in range(dim):
            lines.append(f"    {name}_{i} = ({_weighted(row, e_columns, i)}) / scale[{i}]")
        squares = " + ".join(f"{name}_{i} * {name}_{i}" for i in range(dim))
        lines.append(f"    {name} = {squares}")
    stages = ", ".join(f"k{s}_{i}" for s in range(_N_STAGES + 1) for i in range(dim))
    lines.append(f"    return ({', '.join(f'w{i}' for i in range(dim))},), "
                 f"({', '.join(f'k12_{i}' for i in range(dim))},), e5, e3, ({stages},)")
    # dense output: stages 13..15, then the seven interpolant coefficient rows
    lines += [
        "",
        "def dense(y, y_new, h, stages, parameters):",
        f"    {unpack} = parameters",
        f"    {', '.join(rows)}, = y",
        f"    {', '.join(f'w{i}' for i in range(dim))}, = y_new",
        f"    {stages}, = stages",
    ]
    for s in range(_N_STAGES + 1, _N_EXTENDED):
        for i in range(dim):
            lines.append(f"    x{s}_{i} = y{i} + ({_weighted(_dop853.A[s], columns[s], i)}) * h")
        lines += _rhs(system, f"x{s}_", f"k{s}_", f"s{s}_")
    d_columns = np.flatnonzero(np.any(_dop853.D != 0, axis=0))
    out = []
    for i in range(dim):
        lines += [
            f"    d{i} = w{i} - y{i}",
            f"    c1_{i} = h * k0_{i} - d{i}",
            f"    c2_{i} = 2 * d{i} - h * (k12_{i} + k0_{i})",
        ]
        for r in range(_dop853.D.shape[0]):
            lines.append(f"    c{3 + r}_{i} = h * ({_weighted(_dop853.D[r], d_columns, i)})")
        out.append("(" + ", ".join([f"d{i}"] + [f"c{r}_{i}" for r in range(1, 7)]) + ")")
    lines.append(f"    return ({', '.join(out)},)")
    return "\n".join(lines) + "\n"


_COMPILED: dict[object, tuple[Callable, Callable]] = {}


def _compiled(system: ScalarSystem) -> tuple[Callable, Callable]:
    if system.key not in _COMPILED:
        namespace: dict[str, object] = {}
        code = compile(_source(system), "<scalar DOP853>", "exec")
        exec(code, namespace)  # noqa: S102 - our own generated source
        _COMPILED[system.key] = (namespace["attempt"], namespace["dense"])  # type: ignore[assignment]
    return _COMPILED[system.key]


def _squared_norm(values: Sequence[float]) -> float:
    total = values[0] * values[0]
    for value in values[1:]:
        total = total + value * value
    return total


def integrate_point(
    system: ScalarSystem,
    parameters: Sequence[float],
    y0: Sequence[float],
    t_eval: np.ndarray,
    rtol: float,
    atol: float,
    divergence_bound: float | None = None,
    divergence_components: Sequence[int] = (),
    max_steps: int = 1_000_000,
) -> tuple[np.ndarray, int, int, int, float]:
    """Integrate one point as ``integrate_batch`` would, sampled at ``t_eval``.

    Parameters
    ----------
    system
        The right-hand side as Python source (:class:`ScalarSystem`).
    parameters
        Its parameter values for this point (plain floats).
    y0
        Initial state (dim,).
    t_eval
        Output times, strictly increasing, ``t_eval[0]`` the initial time.
    rtol, atol
        DOP853 tolerances (the RMS norm of ``integrate_batch``).
    divergence_bound, divergence_components
        The point stops with ``STATUS_DIVERGED`` once any of these components
        is not ``abs(y_i) < divergence_bound`` (the wing-rock ``beyond`` test).
    max_steps
        Accepted steps before ``STATUS_MAX_STEPS``.

    The right-hand side is autonomous (``system.body`` does not see t), the
    largest step unbounded and the first step chosen per point: the settings
    of ``integrate_batch`` that this function reproduces.

    Returns
    -------
    states, status, steps, rejected, t_stop
        States (dim, k) (NaN after a failure; the stopped state after
        divergence) and the batched integrator's per-point results.
    """
    attempt, dense = _compiled(system)
    dim = system.dim
    times = [float(v) for v in np.asarray(t_eval, dtype=float)]
    k = len(times)
    t0, t_end = times[0], times[-1]
    out = np.full((dim, k), np.nan)
    out[:, 0] = y0
    y = tuple(float(v) for v in y0)
    status = STATUS_OK
    if k == 1:
        return out, status, 0, 0, t0

    def scale_of(a: Sequence[float], b: Sequence[float]) -> list[float]:
        # np.maximum would give NaN for a NaN y_new; that step is rejected either way
        return [atol + max(abs(a[i]), abs(b[i])) * rtol for i in range(dim)]

    bound = math.inf if divergence_bound is None else divergence_bound

    def beyond(state: Sequence[float]) -> bool:
        return not all(abs(state[i]) < bound for i in divergence_components)

    check = divergence_bound is not None and len(divergence_components) > 0
    f = _field(system, parameters, y)
    h_abs = _initial_step(system, parameters, t0, y, f, t_end - t0, rtol, atol)
    if check and beyond(y):
        status = STATUS_DIVERGED
    t = t0
    retry = False
    steps = rejected = 0
    next_out = 1
    slots: list[int] = []
    samples: list[tuple[float, ...]] = []
    with np.errstate(all="ignore"):
        while status == STATUS_OK and t < t_end:
            min_step = 10 * abs(math.nextafter(t, math.inf) - t)
            if not retry:
                h_abs = min_step if h_abs < min_step else h_abs
            if not h_abs >= min_step:  # also catches NaN
                status = STATUS_STEP_UNDERFLOW
                break
            t_new = t + h_abs
            t_new = t_end if t_new > t_end else t_new
            h = t_new - t
            y_new, f_new, err5, err3, stages = attempt(y, f, h, scale_of, parameters)
            if err5 == 0 and err3 == 0:
                error_norm = 0.0
            else:
                denominator = math.sqrt((err5 + 0.01 * err3) * dim)
                # numpy: h err5 / 0 = inf (or NaN); Python raises, the step fails either way
                error_norm = h * err5 / denominator if denominator != 0 else math.nan
            finite = math.isfinite(error_norm) and all(math.isfinite(v) for v in y_new)
            accept = finite and error_norm < 1
            power = _SAFETY * error_norm**_ERROR_EXPONENT if error_norm != 0 else math.inf
            if accept:
                grow = _MAX_FACTOR if error_norm == 0 else min(_MAX_FACTOR, power)
                factor = min(1.0, grow) if retry else grow
            else:
                factor = max(_MIN_FACTOR, power) if finite else _MIN_FACTOR
            h_abs = h_abs * factor
            retry = not accept
            rejected += retry
            if not accept:
                continue
            if next_out < k and times[next_out] <= t_new:
                rows = dense(y, y_new, h, stages, parameters)
                while next_out < k and times[next_out] <= t_new:
                    x = (times[next_out] - t) / h
                    if times[next_out] == t_new:
                        samples.append(y_new)
                    else:
                        samples.append(tuple(y[i] + _horner(rows[i], x) for i in range(dim)))
                    slots.append(next_out)
                    next_out += 1
            t, y, f = t_new, y_new, f_new
            steps += 1
            if steps >= max_steps and t < t_end:
                status = STATUS_MAX_STEPS
            elif check and beyond(y):
                status = STATUS_DIVERGED
    if samples:
        out[:, slots] = np.array(samples).T
    if status == STATUS_DIVERGED:
        out[:, next_out:] = np.array(y)[:, None]
    return out, status, steps, rejected, t


def _horner(row: Sequence[float], x: float) -> float:
    """scipy's Dop853DenseOutput polynomial in x and 1 - x (as ``_sample``)."""
    complement = 1 - x
    value = row[-1] * x
    for i in range(1, len(row)):
        value = (value + row[-1 - i]) * (x if i % 2 == 0 else complement)
    return value


def _field(system: ScalarSystem, parameters: Sequence[float],
           y: tuple[float, ...]) -> tuple[float, ...]:
    """f(y) alone, through the compiled right-hand side of a one-off function."""
    key = ("field", system.key)
    if key not in _COMPILED:
        lines = ["def field(y, parameters):"]
        unpack = ", ".join(system.parameters) + ("," if len(system.parameters) == 1 else "")
        lines += [f"    {unpack} = parameters",
                  f"    {', '.join(f'x{i}' for i in range(system.dim))}, = y"]
        lines += _rhs(system, "x", "k", "s_")
        lines.append(f"    return ({', '.join(f'k{i}' for i in range(system.dim))},)")
        namespace: dict[str, object] = {}
        exec(compile("\n".join(lines) + "\n", "<scalar field>", "exec"), namespace)  # noqa: S102
        _COMPILED[key] = (namespace["field"], namespace["field"])  # type: ignore[assignment]
    return _COMPILED[key][0](y, parameters)  # type: ignore[no-any-return]


def _initial_step(system: ScalarSystem, parameters: Sequence[float],
                  t0: float, y0: tuple[float, ...], f0: tuple[float, ...], interval: float,
                  rtol: float, atol: float) -> float:
    """Hairer II.4 as ``batched_ode._initial_step`` (max_step infinite)."""
    dim = system.dim
    scale = [atol + abs(v) * rtol for v in y0]
    d0 = math.sqrt(_squared_norm([y0[i] / scale[i] for i in range(dim)]) / dim)
    d1 = math.sqrt(_squared_norm([f0[i] / scale[i] for i in range(dim)]) / dim)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    f1 = _field(system, parameters, tuple(y0[i] + h0 * f0[i] for i in range(dim)))
    d2 = math.sqrt(_squared_norm([(f1[i] - f0[i]) / scale[i] for i in range(dim)]) / dim) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (_ERROR_ESTIMATOR_ORDER + 1))
    return min(min(100 * h0, h1), interval)

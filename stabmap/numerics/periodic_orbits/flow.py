"""The flow of x' = f(x, p) with its variational equations, integrated by scipy ``solve_ivp``.

Phi' = Df(x) Phi, Phi(0) = I, and the parameter sensitivity s' = Df s + f_p
are integrated alongside x; Df and f_p by the given callables or by central
finite differences."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

Rhs = Callable[[np.ndarray, float], np.ndarray]
JacobianFunction = Callable[[np.ndarray, float], np.ndarray]
Measure = Callable[[np.ndarray], np.ndarray | float]

INTEGRATORS: tuple[str, ...] = ("DOP853", "Radau", "BDF", "LSODA", "RK45")
"""Names accepted as ``integrator`` (scipy ``solve_ivp`` methods). DOP853 for
non-stiff systems at tight tolerances; Radau/BDF for stiff ones (they get the
block-diagonal Jacobian of the augmented system)."""

_EPS = np.finfo(float).eps
_DIFFERENCE_STEP = _EPS ** (1.0 / 3.0)  # central differences: O(h^2) + O(eps/h)




class _VectorField:
    """f, Df and df/dp of x' = f(x, p), exact where given, else central differences."""

    def __init__(
        self,
        rhs: Rhs,
        jacobian: JacobianFunction | None,
        parameter_derivative: JacobianFunction | None,
        vectorized: bool,
    ) -> None:
        self.rhs = rhs
        self.jacobian = jacobian
        self.parameter_derivative = parameter_derivative
        self.vectorized = vectorized
        # an rhs object may compute f, Df and df/dp together (``rhs.linearise``,
        # the same values as its three methods); used only where the
        # derivatives given are that object's own methods
        fused = getattr(rhs, "linearise", None)
        own_jacobian = getattr(jacobian, "__self__", None) is rhs
        self.fused: Callable[..., tuple] | None = (
            fused if callable(fused) and own_jacobian else None
        )
        self.fused_sensitivity = getattr(parameter_derivative, "__self__", None) is rhs

    def value(self, state: np.ndarray, parameter: float) -> np.ndarray:
        return np.asarray(self.rhs(state, parameter), dtype=float)

    def matrix(self, state: np.ndarray, parameter: float) -> np.ndarray:
        return self.linearise(state, parameter, False)[1]

    def linearise(
        self, state: np.ndarray, parameter: float, with_sensitivity: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """f, Df and (optionally) df/dp at (x, p), with as few calls of ``rhs`` as possible.

        Without an exact Jacobian: central differences with step
        eps^(1/3) max(1, |x_j|) (error ~eps^(2/3)), all 2n + 1 states in one
        call when ``vectorized``. df/dp by a central difference in p (two calls).
        """
        n = state.size
        if self.fused is not None and (self.fused_sensitivity or not with_sensitivity):
            return self.fused(state, parameter, with_sensitivity)  # type: ignore[no-any-return]
        if self.jacobian is not None:
            value = self.value(state, parameter)
            matrix = np.asarray(self.jacobian(state, parameter), dtype=float)
        else:
            h = _DIFFERENCE_STEP * np.maximum(1.0, np.abs(state))
            offsets = np.diag(h)
            stack = np.concatenate([state[None, :], state + offsets, state - offsets])
            if self.vectorized:
                values = np.asarray(self.rhs(stack, parameter), dtype=float)
            else:
                values = np.array([self.rhs(s, parameter) for s in stack], dtype=float)
            value = values[0]
            matrix = ((values[1 : n + 1] - values[n + 1 :]) / (2.0 * h)[:, None]).T
        if not with_sensitivity:
            return value, matrix, None
        if self.parameter_derivative is not None:
            sensitivity = np.asarray(self.parameter_derivative(state, parameter), dtype=float)
        else:
            # central, not forward: the integrator must see a right-hand side
            # smooth to ~rtol, and a forward difference's ~sqrt(eps) noise
            # makes DOP853 at rtol 1e-10 collapse its step
            step = _DIFFERENCE_STEP * max(1.0, abs(parameter))
            sensitivity = (
                self.value(state, parameter + step) - self.value(state, parameter - step)
            ) / (2.0 * step)
        return value, matrix, sensitivity


@dataclass(frozen=True)
class _Flow:
    end: np.ndarray
    transition: np.ndarray
    sensitivity: np.ndarray
    success: bool


def _flow(
    field_: _VectorField,
    start: np.ndarray,
    duration: float,
    parameter: float,
    with_sensitivity: bool,
    integrator: str,
    rtol: float,
    atol: float,
) -> _Flow:
    """x(duration), Phi(duration) and dx/dp(duration) from x(0) = start."""
    n = start.size
    size = n + n * n + (n if with_sensitivity else 0)
    identity = np.eye(n)

    def augmented(_time: float, y: np.ndarray) -> np.ndarray:
        value, a, sensitivity = field_.linearise(y[:n], parameter, with_sensitivity)
        transition = (a @ y[n : n + n * n].reshape(n, n)).ravel()
        if sensitivity is None:
            return np.concatenate((value, transition))
        return np.concatenate((value, transition, a @ y[n + n * n :] + sensitivity))

    def augmented_jacobian(_time: float, y: np.ndarray) -> np.ndarray:
        # second derivatives dropped: exact enough for the implicit solvers' Newton
        a = field_.matrix(y[:n], parameter)
        blocks = [a, np.kron(a, identity)] + ([a] if with_sensitivity else [])
        out = np.zeros((size, size))
        offset = 0
        for block in blocks:
            k = block.shape[0]
            out[offset : offset + k, offset : offset + k] = block
            offset += k
        return out

    # an rhs with a fused linearise may also give the whole right-hand side
    # (``rhs.variational(p, with_sensitivity)``, bitwise ``augmented``): fewer
    # interpreter calls per evaluation
    variational = getattr(field_.rhs, "variational", None)
    fused = field_.fused is not None and (field_.fused_sensitivity or not with_sensitivity)
    if fused and callable(variational) and n == 4:
        augmented = variational(parameter, with_sensitivity)
    y0 = np.concatenate([start, identity.ravel(), np.zeros(n if with_sensitivity else 0)])
    if not (np.isfinite(duration) and duration > 0.0 and np.all(np.isfinite(start))):
        # solve_ivp would loop forever on a NaN end time
        nan = np.full(n, np.nan)
        return _Flow(nan, np.full((n, n), np.nan), nan, False)
    options: dict[str, object] = {}
    if integrator in ("Radau", "BDF", "LSODA"):
        options["jac"] = augmented_jacobian
    try:
        solution = solve_ivp(
            augmented, (0.0, duration), y0, method=integrator, rtol=rtol, atol=atol, **options
        )
        success = bool(solution.success)
        final = solution.y[:, -1]
    except (ValueError, FloatingPointError, np.linalg.LinAlgError):
        success, final = False, np.full(size, np.nan)
    success = success and bool(np.all(np.isfinite(final)))
    return _Flow(
        end=final[:n],
        transition=final[n : n + n * n].reshape(n, n),
        sensitivity=final[n + n * n :] if with_sensitivity else np.zeros(n),
        success=success,
    )


def sample_orbit(
    rhs: Rhs,
    state: np.ndarray,
    period: float,
    parameter: float,
    samples: int = 256,
    integrator: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> np.ndarray:
    """States of the orbit through ``state`` at ``samples`` equispaced times in [0, T).

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``.
    state
        x(0), shape (n,).
    period
        T [time units].
    parameter
        p.
    samples
        Number of samples.
    integrator, rtol, atol
        As :func:`find_periodic_orbit`.

    Returns
    -------
    numpy.ndarray
        x(k T / samples), shape (samples, n); NaN if the integration failed.
    """
    _check_integrator(integrator)
    x0 = np.asarray(state, dtype=float)
    if not (np.isfinite(period) and period > 0.0 and np.all(np.isfinite(x0))):
        return np.full((samples, x0.size), np.nan)
    times = np.linspace(0.0, period, samples, endpoint=False)
    solution = solve_ivp(
        lambda _t, x: np.asarray(rhs(x, parameter), dtype=float),
        (0.0, period), x0, method=integrator, rtol=rtol, atol=atol, t_eval=times,
    )
    if not solution.success or solution.y.shape[1] != samples:
        return np.full((samples, x0.size), np.nan)
    return solution.y.T


def _check_integrator(integrator: str) -> None:
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; valid: {', '.join(INTEGRATORS)}")

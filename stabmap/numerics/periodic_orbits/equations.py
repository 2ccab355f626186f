"""The m-segment shooting equations of a periodic orbit, their Jacobian and a Newton correction.

Unknowns (x_0, ..., x_{m-1}, T), optionally p::

    phi_{T/m}(x_j) - x_{j+1} = 0  (j < m-1),   phi_{T/m}(x_{m-1}) - x_0 = 0,
    <f(x_ref, p_ref), x_0 - x_ref> = 0          (Poincare phase condition)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabmap.numerics.periodic_orbits.flow import _Flow, _flow, _VectorField


class _Shooting:
    """Residual and Jacobian of the m-segment shooting equations in y = (X, T, p)."""

    def __init__(
        self,
        field_: _VectorField,
        n: int,
        segments: int,
        symmetry: np.ndarray | None,
        enforce_half_period_symmetry: bool,
        integrator: str,
        rtol: float,
        atol: float,
    ) -> None:
        self.field = field_
        self.n = n
        self.segments = segments
        self.symmetry = symmetry
        self.half = enforce_half_period_symmetry
        # boundary condition phi(x_{m-1}) = R x_0 over the fraction c of the period
        self.boundary: np.ndarray = (
            symmetry if (self.half and symmetry is not None) else np.eye(n)
        )
        self.fraction = 0.5 if self.half else 1.0
        self.integrator = integrator
        self.rtol = rtol
        self.atol = atol

    @property
    def size(self) -> int:
        """Number of unknowns: m n states, T and p."""
        return self.segments * self.n + 2

    def split(self, y: np.ndarray) -> tuple[np.ndarray, float, float]:
        m, n = self.segments, self.n
        return y[: m * n].reshape(m, n), float(y[m * n]), float(y[m * n + 1])

    def pack(self, states: np.ndarray, period: float, parameter: float) -> np.ndarray:
        return np.concatenate([np.ravel(states), [period, parameter]])

    def evaluate(
        self, y: np.ndarray, with_sensitivity: bool
    ) -> tuple[np.ndarray, np.ndarray, list[_Flow]] | None:
        """Residual (m n,) and Jacobian (m n, m n + 2), or None if integration failed."""
        states, period, parameter = self.split(y)
        m, n = self.segments, self.n
        duration = self.fraction * period / m
        flows = [
            _flow(self.field, states[j], duration, parameter, with_sensitivity,
                  self.integrator, self.rtol, self.atol)
            for j in range(m)
        ]
        if not all(flow.success for flow in flows):
            return None
        residual = np.empty(m * n)
        matrix = np.zeros((m * n, m * n + 2))
        for j, flow in enumerate(flows):
            rows = slice(j * n, (j + 1) * n)
            following = states[j + 1] if j < m - 1 else self.boundary @ states[0]
            residual[rows] = flow.end - following
            matrix[rows, j * n : (j + 1) * n] += flow.transition
            if j < m - 1:
                matrix[rows, (j + 1) * n : (j + 2) * n] -= np.eye(n)
            else:
                matrix[rows, 0:n] -= self.boundary
            matrix[rows, m * n] = (self.fraction / m) * self.field.value(flow.end, parameter)
            matrix[rows, m * n + 1] = flow.sensitivity
        return residual, matrix, flows


@dataclass
class _Correction:
    y: np.ndarray
    iterations: int
    status: int
    residual: float
    jacobian: np.ndarray  # shooting + phase rows, (m n + 1, m n + 2)
    flows: list[_Flow]

"""Andronov–Hopf points of equilibria: critical pair, normalised eigenvectors, l1.

Vehicle-agnostic: everything is a callable ``rhs(state, parameter) -> array``
of an autonomous system x' = f(x, p) with a scalar parameter p (other
parameters live in the closure). Nothing here knows what the states mean.

API in brief (what a model calls)::

    from stabmap.numerics.hopf import hopf_analysis, locate_hopf

    # at a known Hopf point (x*, p*):
    point = hopf_analysis(rhs, equilibrium, parameter)
    # or: find p* in [lower, upper] where Re(lambda) of the critical pair
    # changes sign; ``equilibrium`` is x*(p) as a callable, or a guess that is
    # refined by Newton at every p
    point = locate_hopf(rhs, equilibrium, lower, upper)
    if point.status == 0:
        point.parameter, point.frequency            # p*, omega [rad / time unit]
        point.first_lyapunov_coefficient            # l1 (Kuznetsov), < 0: supercritical
        point.transversality                        # d Re(lambda) / dp at p*
        point.cycle_side                            # +1/-1: sign of p - p* with cycles
        point.predicted_radius(p)                   # rho(p) in the normalised q coordinate
        point.predicted_amplitude(p)                # per-state amplitude 2 rho |q_i|
        point.predicted_cycle(p, phase)             # states x* + 2 rho Re(q e^{i phase})

Optional callables: ``jacobian(state, parameter) -> (n, n)``,
``bilinear(state, parameter, u, v) -> (n,)`` and
``trilinear(state, parameter, u, v, w) -> (n,)`` (the second and third
derivatives B, C of f applied to complex vectors); without them they come from
finite differences (see :func:`bilinear_form`). ``vectorized=True`` declares
that ``rhs`` also accepts a stack of states of shape (k, n) and returns (k, n),
so each difference stencil is one call.

Conventions (Kuznetsov 2004, sec. 3.5 and 8.7): the critical eigenvalue is
lambda = mu + i omega with omega > 0, A q = lambda q, A^T p = conj(lambda) p,
<q, q> = 1, <p, q> = 1, where <a, b> = conj(a)^T b. On the centre manifold
x = x* + z q + conj(z q) + O(|z|^2) and

    z' = lambda z + c1 z |z|^2 + ...,     l1 = Re(c1) / omega,

so in polar form rho' = mu rho + omega l1 rho^3. The cycle radius is therefore

    rho(p)^2 = -mu(p) / (omega l1) ~ -(d mu/dp) (p - p*) / (omega l1),

NOTE the factor omega: rho^2 = -mu / c holds for the "cubic coefficient"
c = Re(c1) = omega l1, which :class:`HopfPoint` reports as
``cubic_coefficient``; with l1 itself it is rho^2 = -mu / (omega l1).

l1 and c scale with |q|^2, so they depend on the normalisation (only their
sign is invariant): with <q, q> = 1 (Kuznetsov, MatCont) the Cartesian normal
form x' = mu x - w y + a x r^2, y' = w x + mu y + a y r^2 has q = (1, -i)/sqrt 2,
r = sqrt(2) rho, hence c = 2 a and l1 = 2 a / w (Guckenheimer & Holmes's
coefficient a belongs to z = x + i y, i.e. |q|^2 = 1/2). The physical
prediction, amplitude 2 rho |q_i| of state i, is normalisation-free.

Status codes (``HopfPoint.status``)::

    0  ok
    1  no complex-conjugate pair of eigenvalues
    2  equilibrium not converged (Newton) at some parameter value
    3  no sign change of Re(lambda) in the bracket, or root not converged
    4  non-finite values (f, Jacobian or l1)
    5  A or 2 i omega I - A singular (fold-Hopf, 1:2 resonance): l1 undefined

References
----------
Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., Springer
2004: eq. (3.20) and sec. 8.7.2 (l1 in n dimensions, eq. (8.23) in the 2nd ed.).
J. Guckenheimer, P. Holmes, *Nonlinear Oscillations, Dynamical Systems, and
Bifurcations of Vector Fields*, Springer 1983, eq. (3.4.11).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import product

import numpy as np
from scipy.optimize import brentq

Rhs = Callable[[np.ndarray, float], np.ndarray]
JacobianFunction = Callable[[np.ndarray, float], np.ndarray]
BilinearFunction = Callable[[np.ndarray, float, np.ndarray, np.ndarray], np.ndarray]
TrilinearFunction = Callable[
    [np.ndarray, float, np.ndarray, np.ndarray, np.ndarray], np.ndarray
]

STATUS_MESSAGES: dict[int, str] = {
    0: "ok",
    1: "no complex-conjugate pair of eigenvalues",
    2: "equilibrium not converged",
    3: "no sign change of Re(lambda) in the bracket, or root not converged",
    4: "non-finite values",
    5: "singular A or 2 i omega I - A (zero or 2 i omega eigenvalue: codimension-two point)",
}

# Finite-difference steps, relative to max(1, |x|), after Richardson
# extrapolation (error O(h^4) + O(eps / h^k) for the k-th derivative):
# h ~ eps^(1/(4+k)) balances the two.
_EPS = np.finfo(float).eps
JACOBIAN_STEP = _EPS ** (1.0 / 3.0)  # plain central difference: O(h^2) + O(eps/h)
BILINEAR_STEP = _EPS ** (1.0 / 6.0)  # ~2.4e-3, error ~ eps^(2/3) ~ 4e-11
TRILINEAR_STEP = _EPS ** (1.0 / 7.0)  # ~5.8e-3, error ~ eps^(4/7) ~ 1e-9


def _evaluate_many(rhs: Rhs, states: np.ndarray, parameter: float, vectorized: bool) -> np.ndarray:
    """f at each row of ``states`` (k, n): one call if vectorized, else a loop."""
    if vectorized:
        return np.asarray(rhs(states, parameter), dtype=float)
    return np.array([np.asarray(rhs(s, parameter), dtype=float) for s in states])


def jacobian_matrix(
    rhs: Rhs,
    state: np.ndarray,
    parameter: float,
    step: float | None = None,
    vectorized: bool = False,
) -> np.ndarray:
    """Jacobian A = Df(x, p) by central differences.

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``.
    state
        x, shape (n,).
    parameter
        p.
    step
        Relative step (default eps^(1/3) ~ 6e-6, optimal for O(h^2) central
        differences); the step in x_j is ``step * max(1, |x_j|)``.
    vectorized
        ``rhs`` accepts (k, n) stacks.

    Returns
    -------
    numpy.ndarray
        A, shape (n, n), A[i, j] = d f_i / d x_j; error O(h^2 |f'''|) + O(eps |f| / h).
    """
    x = np.asarray(state, dtype=float)
    n = x.size
    h = (JACOBIAN_STEP if step is None else step) * np.maximum(1.0, np.abs(x))
    offsets = np.diag(h)
    values = _evaluate_many(rhs, np.concatenate([x + offsets, x - offsets]), parameter, vectorized)
    return ((values[:n] - values[n:]) / (2.0 * h)[:, None]).T


def _real_bilinear(
    rhs: Rhs, x: np.ndarray, parameter: float, u: np.ndarray, v: np.ndarray,
    step: float, vectorized: bool,
) -> np.ndarray:
    """B(u, v) for real u, v: four-point mixed difference with Richardson."""
    norm_u, norm_v = np.linalg.norm(u), np.linalg.norm(v)
    if norm_u == 0.0 or norm_v == 0.0:
        return np.zeros_like(x)
    uh, vh = u / norm_u, v / norm_v
    h = step * max(1.0, float(np.linalg.norm(x)))
    signs = [(1, 1, 1.0), (1, -1, -1.0), (-1, 1, -1.0), (-1, -1, 1.0)]
    points = [x + k * h * (a * uh + b * vh) for k in (1, 2) for a, b, _ in signs]
    values = _evaluate_many(rhs, np.array(points), parameter, vectorized)
    weights = np.array([w for _, _, w in signs])
    d_h = weights @ values[:4] / (4.0 * h**2)
    d_2h = weights @ values[4:] / (16.0 * h**2)
    # the stencil's error is c h^2 + O(h^4): (4 D(h) - D(2h)) / 3 cancels c
    return norm_u * norm_v * (4.0 * d_h - d_2h) / 3.0


def _real_trilinear(
    rhs: Rhs, x: np.ndarray, parameter: float, u: np.ndarray, v: np.ndarray, w: np.ndarray,
    step: float, vectorized: bool,
) -> np.ndarray:
    """C(u, v, w) for real u, v, w: eight-point mixed difference with Richardson."""
    norms = [np.linalg.norm(u), np.linalg.norm(v), np.linalg.norm(w)]
    if min(norms) == 0.0:
        return np.zeros_like(x)
    uh, vh, wh = u / norms[0], v / norms[1], w / norms[2]
    h = step * max(1.0, float(np.linalg.norm(x)))
    signs = list(product((1, -1), repeat=3))
    weights = np.array([a * b * c for a, b, c in signs], dtype=float)
    points = [x + k * h * (a * uh + b * vh + c * wh) for k in (1, 2) for a, b, c in signs]
    values = _evaluate_many(rhs, np.array(points), parameter, vectorized)
    d_h = weights @ values[:8] / (8.0 * h**3)
    d_2h = weights @ values[8:] / (64.0 * h**3)
    return norms[0] * norms[1] * norms[2] * (4.0 * d_h - d_2h) / 3.0


def _split(vector: np.ndarray) -> list[tuple[complex, np.ndarray]]:
    """A complex vector as (1, Re) and (i, Im) terms, dropping zero parts."""
    vector = np.asarray(vector)
    parts = [(1.0 + 0j, np.real(vector).astype(float)), (1j, np.imag(vector).astype(float))]
    return [(factor, part) for factor, part in parts if np.any(part != 0.0)]


def bilinear_form(
    rhs: Rhs,
    state: np.ndarray,
    parameter: float,
    u: np.ndarray,
    v: np.ndarray,
    step: float | None = None,
    vectorized: bool = False,
) -> np.ndarray:
    """Second derivative B(u, v) = D^2 f(x, p)[u, v] for complex u, v.

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``, real.
    state
        x, shape (n,).
    parameter
        p.
    u, v
        Directions, shape (n,), real or complex.
    step
        Relative step h (default eps^(1/6) ~ 2.4e-3), scaled by max(1, |x|);
        directions are normalised to unit length before differencing.
    vectorized
        ``rhs`` accepts (k, n) stacks.

    Returns
    -------
    numpy.ndarray
        B(u, v), shape (n,), complex.

    Notes
    -----
    For real unit u, v: D(h) = [f(x+hu+hv) - f(x+hu-hv) - f(x-hu+hv)
    + f(x-hu-hv)] / (4h^2) = B(u, v) + O(h^2), and Richardson
    (4 D(h) - D(2h)) / 3 leaves O(h^4) + O(eps/h^2). Complex arguments by
    bilinearity: B(a + ib, c + id) = B(a,c) - B(b,d) + i (B(a,d) + B(b,c)).
    Exact (to rounding) for f quadratic or cubic in x.
    """
    x = np.asarray(state, dtype=float)
    h = BILINEAR_STEP if step is None else step
    total = np.zeros(x.size, dtype=complex)
    for (fu, pu), (fv, pv) in product(_split(u), _split(v)):
        total += fu * fv * _real_bilinear(rhs, x, parameter, pu, pv, h, vectorized)
    return total


def trilinear_form(
    rhs: Rhs,
    state: np.ndarray,
    parameter: float,
    u: np.ndarray,
    v: np.ndarray,
    w: np.ndarray,
    step: float | None = None,
    vectorized: bool = False,
) -> np.ndarray:
    """Third derivative C(u, v, w) = D^3 f(x, p)[u, v, w] for complex u, v, w.

    Parameters
    ----------
    rhs, state, parameter, vectorized
        As :func:`bilinear_form`.
    u, v, w
        Directions, shape (n,), real or complex.
    step
        Relative step h (default eps^(1/7) ~ 5.8e-3), scaled by max(1, |x|).

    Returns
    -------
    numpy.ndarray
        C(u, v, w), shape (n,), complex.

    Notes
    -----
    For real unit directions, D(h) = sum over signs s in {+-1}^3 of
    s1 s2 s3 f(x + h (s1 u + s2 v + s3 w)) / (8 h^3) = C(u, v, w) + O(h^2);
    Richardson (4 D(h) - D(2h)) / 3 leaves O(h^4) + O(eps/h^3), about 1e-9
    relative at the default step. Complex arguments by trilinearity.
    """
    x = np.asarray(state, dtype=float)
    h = TRILINEAR_STEP if step is None else step
    total = np.zeros(x.size, dtype=complex)
    for (fu, pu), (fv, pv), (fw, pw) in product(_split(u), _split(v), _split(w)):
        total += fu * fv * fw * _real_trilinear(rhs, x, parameter, pu, pv, pw, h, vectorized)
    return total


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium f(x*, p) = 0 found by Newton's method.

    Attributes
    ----------
    state
        x*, shape (n,).
    parameter
        p.
    residual
        max |f(x*, p)|.
    converged
        True when the Newton step fell below the tolerance.
    """

    state: np.ndarray
    parameter: float
    residual: float
    converged: bool


def solve_equilibrium(
    rhs: Rhs,
    guess: np.ndarray,
    parameter: float,
    jacobian: JacobianFunction | None = None,
    tolerance: float = 1e-12,
    max_iterations: int = 50,
    vectorized: bool = False,
) -> Equilibrium:
    """Equilibrium of x' = f(x, p) near ``guess`` by Newton's method.

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``.
    guess
        Starting state, shape (n,).
    parameter
        p.
    jacobian
        Optional ``jacobian(state, parameter) -> (n, n)``; finite differences otherwise.
    tolerance
        Convergence when |dx| <= tolerance * max(1, |x|).
    max_iterations
        Upper bound on Newton steps.
    vectorized
        ``rhs`` accepts (k, n) stacks (used by the finite-difference Jacobian).

    Returns
    -------
    Equilibrium
        ``converged`` False (never an exception) on failure.
    """
    x = np.asarray(guess, dtype=float).copy()
    converged = False
    for _ in range(max_iterations):
        value = np.asarray(rhs(x, parameter), dtype=float)
        matrix = (
            np.asarray(jacobian(x, parameter), dtype=float)
            if jacobian is not None
            else jacobian_matrix(rhs, x, parameter, vectorized=vectorized)
        )
        try:
            delta = np.linalg.solve(matrix, -value)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(delta)):
            break
        x += delta
        if np.linalg.norm(delta) <= tolerance * max(1.0, float(np.linalg.norm(x))):
            converged = True
            break
    residual = float(np.max(np.abs(np.asarray(rhs(x, parameter), dtype=float))))
    return Equilibrium(x, float(parameter), residual, converged and np.isfinite(residual))


@dataclass(frozen=True)
class HopfPoint:
    """A Hopf point and its normal-form data (Kuznetsov's normalisation).

    Attributes
    ----------
    parameter
        p* [parameter units].
    equilibrium
        x*, shape (n,).
    jacobian
        A = Df(x*, p*), shape (n, n).
    eigenvalue
        Critical eigenvalue mu + i omega (mu ~ 0 at a located point).
    frequency
        omega = Im(lambda) > 0 [rad per time unit]; the period of the
        emerging cycle is 2 pi / omega.
    right_eigenvector
        q, A q = lambda q, <q, q> = 1, shape (n,), complex.
    left_eigenvector
        p, A^T p = conj(lambda) p, <p, q> = 1, shape (n,), complex.
    first_lyapunov_coefficient
        l1 = Re(c1) / omega, Kuznetsov eq. (3.20); l1 < 0: supercritical
        (stable cycles on the side where mu > 0).
    cubic_coefficient
        a = Re(c1) = omega l1, the coefficient of rho' = mu rho + a rho^3.
    transversality
        d mu / dp at p* (NaN when not computed, e.g. by :func:`hopf_analysis`).
    status
        0 ok, else a code of :data:`STATUS_MESSAGES`.
    message
        Text for ``status``.
    eigenvalues
        All eigenvalues of A, shape (n,).
    """

    parameter: float
    equilibrium: np.ndarray
    jacobian: np.ndarray
    eigenvalue: complex
    frequency: float
    right_eigenvector: np.ndarray
    left_eigenvector: np.ndarray
    first_lyapunov_coefficient: float
    cubic_coefficient: float
    transversality: float = float("nan")
    status: int = 0
    message: str = "ok"
    eigenvalues: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=complex))

    @property
    def period(self) -> float:
        """Period 2 pi / omega of the emerging cycle [time units]."""
        return 2.0 * np.pi / self.frequency

    @property
    def cycle_side(self) -> float:
        """+1 or -1: the sign of p - p* on which the normal form has cycles.

        rho^2 = -(d mu/dp)(p - p*) / (omega l1) > 0 needs sign(p - p*) =
        -sign(d mu/dp * l1); NaN if either is NaN or zero.
        """
        side = -np.sign(self.transversality * self.cubic_coefficient)
        return float(side) if side != 0 else float("nan")

    def predicted_radius(self, parameter: float | np.ndarray) -> np.ndarray:
        """Cycle radius rho(p) in the normalised centre-manifold coordinate z.

        rho^2 = -(d mu/dp)(p - p*) / (omega l1) (leading order); NaN on the
        side of p* where the normal form has no cycle.
        """
        p = np.asarray(parameter, dtype=float)
        rho_squared = -self.transversality * (p - self.parameter) / self.cubic_coefficient
        with np.errstate(invalid="ignore"):
            return np.where(rho_squared >= 0.0, np.sqrt(np.abs(rho_squared)), np.nan)

    def predicted_amplitude(self, parameter: float | np.ndarray) -> np.ndarray:
        """Amplitude of each state, 2 rho(p) |q_i|, shape p.shape + (n,)."""
        radius = np.asarray(self.predicted_radius(parameter))
        return 2.0 * radius[..., None] * np.abs(self.right_eigenvector)

    def predicted_cycle(self, parameter: float, phase: np.ndarray) -> np.ndarray:
        """Leading-order cycle x* + 2 rho Re(q e^{i phase}), shape phase.shape + (n,).

        ``phase`` = omega t [rad]; the O(rho^2) shift of the cycle's centre is
        not included.
        """
        radius = float(self.predicted_radius(parameter))
        rotation = np.exp(1j * np.asarray(phase, dtype=float))[..., None]
        return self.equilibrium + 2.0 * radius * np.real(self.right_eigenvector * rotation)


def _critical_index(eigenvalues: np.ndarray, nearest_axis: bool) -> int | None:
    """Index of the critical eigenvalue with Im > 0, or None if all are real."""
    scale = max(1.0, float(np.max(np.abs(eigenvalues))))
    candidates = np.nonzero(eigenvalues.imag > 1e-10 * scale)[0]
    if candidates.size == 0:
        return None
    real = eigenvalues.real[candidates]
    pick = np.argmin(np.abs(real)) if nearest_axis else np.argmax(real)
    return int(candidates[pick])


def _normal_form(
    rhs: Rhs,
    state: np.ndarray,
    parameter: float,
    matrix: np.ndarray,
    eigenvalues: np.ndarray,
    index: int,
    bilinear: BilinearFunction | None,
    trilinear: TrilinearFunction | None,
    step: tuple[float | None, float | None],
    vectorized: bool,
) -> HopfPoint:
    """Normalised eigenvectors and l1 at a given critical eigenvalue."""
    n = state.size
    eigenvalue = complex(eigenvalues[index])
    omega = eigenvalue.imag
    # right eigenvector from the null space of A - lambda I: smallest singular vector
    _, _, vh = np.linalg.svd(matrix - eigenvalue * np.eye(n))
    q = vh[-1].conj()
    q = q / np.linalg.norm(q)
    # fix the free phase so that the largest component is real: reproducible output
    q = q * np.exp(-1j * np.angle(q[np.argmax(np.abs(q))]))
    _, _, vh = np.linalg.svd(matrix.T - np.conj(eigenvalue) * np.eye(n))
    p = vh[-1].conj()
    p = p / np.conj(np.vdot(p, q))  # <p, q> = conj(p)^T q = 1

    def form2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        if bilinear is not None:
            return np.asarray(bilinear(state, parameter, u, v), dtype=complex)
        return bilinear_form(rhs, state, parameter, u, v, step[0], vectorized)

    def form3(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        if trilinear is not None:
            return np.asarray(trilinear(state, parameter, u, v, w), dtype=complex)
        return trilinear_form(rhs, state, parameter, u, v, w, step[1], vectorized)

    q_bar = q.conj()
    # Kuznetsov (3.20)/(8.23): l1 = Re[<p,C(q,q,qb)> - 2<p,B(q,A^-1 B(q,qb))>
    #                                  + <p,B(qb,(2i w I - A)^-1 B(q,q))>] / (2 w)
    b_q_qbar = form2(q, q_bar)
    b_q_q = form2(q, q)
    try:
        h11 = np.linalg.solve(matrix.astype(complex), b_q_qbar)
        h20 = np.linalg.solve(2j * omega * np.eye(n) - matrix, b_q_q)
    except np.linalg.LinAlgError:
        return _failed(5, state, parameter)
    bracket = (
        np.vdot(p, form3(q, q, q_bar))
        - 2.0 * np.vdot(p, form2(q, h11))
        + np.vdot(p, form2(q_bar, h20))
    )
    cubic = 0.5 * float(np.real(bracket))  # Re(c1)
    l1 = cubic / omega
    finite = np.isfinite(l1) and np.all(np.isfinite(q)) and np.all(np.isfinite(p))
    return HopfPoint(
        parameter=float(parameter),
        equilibrium=state.copy(),
        jacobian=matrix,
        eigenvalue=eigenvalue,
        frequency=omega,
        right_eigenvector=q,
        left_eigenvector=p,
        first_lyapunov_coefficient=l1,
        cubic_coefficient=cubic,
        status=0 if finite else 4,
        message=STATUS_MESSAGES[0 if finite else 4],
        eigenvalues=eigenvalues,
    )


def _failed(status: int, state: np.ndarray, parameter: float) -> HopfPoint:
    n = state.size
    nan_vector = np.full(n, np.nan + 0j)
    return HopfPoint(
        parameter=float(parameter),
        equilibrium=state.copy(),
        jacobian=np.full((n, n), np.nan),
        eigenvalue=complex(np.nan, np.nan),
        frequency=float("nan"),
        right_eigenvector=nan_vector,
        left_eigenvector=nan_vector,
        first_lyapunov_coefficient=float("nan"),
        cubic_coefficient=float("nan"),
        status=status,
        message=STATUS_MESSAGES[status],
    )


def hopf_analysis(
    rhs: Rhs,
    equilibrium: np.ndarray,
    parameter: float,
    *,
    jacobian: JacobianFunction | None = None,
    bilinear: BilinearFunction | None = None,
    trilinear: TrilinearFunction | None = None,
    bilinear_step: float | None = None,
    trilinear_step: float | None = None,
    vectorized: bool = False,
) -> HopfPoint:
    """Critical pair, normalised eigenvectors and first Lyapunov coefficient at (x*, p).

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``, f of x' = f(x, p).
    equilibrium
        x*, shape (n,), with f(x*, p) = 0 (not checked; see :func:`solve_equilibrium`).
    parameter
        p, normally the Hopf value p*.
    jacobian
        Optional ``jacobian(state, parameter) -> (n, n)``.
    bilinear, trilinear
        Optional exact second/third derivatives ``B(state, parameter, u, v)``,
        ``C(state, parameter, u, v, w)`` accepting complex directions.
    bilinear_step, trilinear_step
        Relative finite-difference steps (see :func:`bilinear_form`).
    vectorized
        ``rhs`` accepts (k, n) stacks.

    Returns
    -------
    HopfPoint
        ``transversality`` is NaN (use :func:`locate_hopf` for it). The critical
        eigenvalue is the one with Im > 0 nearest the imaginary axis.

    Notes
    -----
    With A q = i omega q, A^T p = -i omega p, <q, q> = <p, q> = 1
    (Kuznetsov 2004, eq. (3.20) and sec. 8.7.2)::

        l1 = 1/(2 omega) Re[ <p, C(q, q, qb)> - 2 <p, B(q, A^-1 B(q, qb))>
                             + <p, B(qb, (2 i omega I - A)^-1 B(q, q))> ].

    Off the Hopf point (Re lambda != 0) the same expression with omega = Im lambda
    is returned; it tends to l1(p*) as p -> p*.
    """
    x = np.asarray(equilibrium, dtype=float)
    matrix = (
        np.asarray(jacobian(x, parameter), dtype=float)
        if jacobian is not None
        else jacobian_matrix(rhs, x, parameter, vectorized=vectorized)
    )
    if not np.all(np.isfinite(matrix)):
        return _failed(4, x, parameter)
    eigenvalues = np.linalg.eigvals(matrix)
    index = _critical_index(eigenvalues, nearest_axis=True)
    if index is None:
        return _failed(1, x, parameter)
    return _normal_form(
        rhs, x, parameter, matrix, eigenvalues, index, bilinear, trilinear,
        (bilinear_step, trilinear_step), vectorized,
    )


def locate_hopf(
    rhs: Rhs,
    equilibrium: Callable[[float], np.ndarray] | np.ndarray,
    lower: float,
    upper: float,
    *,
    jacobian: JacobianFunction | None = None,
    bilinear: BilinearFunction | None = None,
    trilinear: TrilinearFunction | None = None,
    xtol: float = 1e-12,
    parameter_step: float | None = None,
    vectorized: bool = False,
) -> HopfPoint:
    """Locate p* in [lower, upper] where the critical pair crosses the imaginary axis.

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``.
    equilibrium
        Either a callable ``p -> x*(p)`` (exact equilibrium branch) or an array,
        used as the Newton guess at each p (the last solution seeds the next).
    lower, upper
        Parameter bracket; Re of the critical eigenvalue (the complex one with
        Im > 0 and the largest real part) must change sign across it.
    jacobian, bilinear, trilinear, vectorized
        As :func:`hopf_analysis`.
    xtol
        Absolute tolerance on p* (Brent's method).
    parameter_step
        Step of the central difference for d mu/dp (default 1e-4 max(1, |p*|),
        balancing O(h^2) truncation against the O(1e-11 / h) noise of a
        finite-difference Jacobian).

    Returns
    -------
    HopfPoint
        With ``transversality`` = d Re(lambda)/dp at p*, the total derivative
        along the equilibrium branch; failures as ``status`` > 0.

    Notes
    -----
    Brent's method (scipy ``brentq``) on g(p) = max{Re lambda : Im lambda > 0}
    of A(p) = Df(x*(p), p); g is smooth near a simple Hopf point. The
    transversality is the central difference of Re(lambda) of the selected
    eigenvalue, d mu/dp = Re <p, A'(p*) q> (Kuznetsov 2004, eq. (3.14)).
    """
    branch = _EquilibriumBranch(rhs, equilibrium, jacobian, vectorized)
    reference = np.asarray(equilibrium(lower) if callable(equilibrium) else equilibrium, float)
    try:
        g_lower, g_upper = branch.growth(lower), branch.growth(upper)
        if not g_lower * g_upper <= 0.0:
            return _failed(3, reference, lower)
        root = float(brentq(branch.growth, lower, upper, xtol=xtol, rtol=4 * _EPS))
        point = _hopf_point_at(branch, root, bilinear, trilinear, vectorized)
        h = (1e-4 if parameter_step is None else parameter_step) * max(1.0, abs(root))
        slope = (branch.growth(root + h) - branch.growth(root - h)) / (2.0 * h)
    except _Failure as failure:
        return _failed(failure.status, reference, lower)
    except (ValueError, RuntimeError):
        return _failed(3, reference, lower)
    return _with_transversality(point, slope)


class _Failure(Exception):
    """A Hopf-point search failed with ``status`` (see STATUS_MESSAGES)."""

    def __init__(self, status: int) -> None:
        self.status = status


class _EquilibriumBranch:
    """The equilibrium x*(p), its Jacobian and the critical growth rate along p.

    ``equilibrium`` is a callable ``p -> x*(p)`` or a Newton guess; with a guess
    the last solution seeds the next (so the order of the calls matters).
    """

    def __init__(self, rhs: Rhs, equilibrium: Callable[[float], np.ndarray] | np.ndarray,
                 jacobian: JacobianFunction | None, vectorized: bool) -> None:
        self.rhs = rhs
        self.equilibrium = equilibrium
        self.jacobian = jacobian
        self.vectorized = vectorized
        self.guess_holder: dict[str, np.ndarray] = {}
        if not callable(equilibrium):
            self.guess_holder["last"] = np.asarray(equilibrium, dtype=float)

    def equilibrium_at(self, parameter: float) -> np.ndarray | None:
        if callable(self.equilibrium):
            return np.asarray(self.equilibrium(parameter), dtype=float)
        solved = solve_equilibrium(
            self.rhs, self.guess_holder["last"], parameter, self.jacobian,
            vectorized=self.vectorized
        )
        if not solved.converged:
            return None
        self.guess_holder["last"] = solved.state
        return solved.state

    def matrix_at(self, parameter: float) -> tuple[np.ndarray, np.ndarray] | None:
        x = self.equilibrium_at(parameter)
        if x is None:
            return None
        matrix = (
            np.asarray(self.jacobian(x, parameter), dtype=float)
            if self.jacobian is not None
            else jacobian_matrix(self.rhs, x, parameter, vectorized=self.vectorized)
        )
        return x, matrix

    def growth(self, parameter: float) -> float:
        """max{Re lambda : Im lambda > 0} of Df(x*(p), p); raises :class:`_Failure`."""
        evaluated = self.matrix_at(parameter)
        if evaluated is None:
            raise _Failure(2)
        if not np.all(np.isfinite(evaluated[1])):
            raise _Failure(4)
        eigenvalues = np.linalg.eigvals(evaluated[1])
        index = _critical_index(eigenvalues, nearest_axis=False)
        if index is None:
            raise _Failure(1)
        return float(eigenvalues[index].real)


def _hopf_point_at(branch: _EquilibriumBranch, root: float,
                   bilinear: BilinearFunction | None, trilinear: TrilinearFunction | None,
                   vectorized: bool) -> HopfPoint:
    """Eigenvectors and normal form at the located root; raises :class:`_Failure`."""
    evaluated = branch.matrix_at(root)
    if evaluated is None:
        raise _Failure(2)
    x, matrix = evaluated
    eigenvalues = np.linalg.eigvals(matrix)
    index = _critical_index(eigenvalues, nearest_axis=False)
    if index is None:
        raise _Failure(1)
    return _normal_form(
        branch.rhs, x, root, matrix, eigenvalues, index, bilinear, trilinear,
        (None, None), vectorized,
    )


def _with_transversality(point: HopfPoint, slope: float) -> HopfPoint:
    """The point with its transversality d Re(lambda)/dp (status 4 if not finite)."""
    status = point.status if np.isfinite(slope) else 4
    return HopfPoint(
        parameter=point.parameter,
        equilibrium=point.equilibrium,
        jacobian=point.jacobian,
        eigenvalue=point.eigenvalue,
        frequency=point.frequency,
        right_eigenvector=point.right_eigenvector,
        left_eigenvector=point.left_eigenvector,
        first_lyapunov_coefficient=point.first_lyapunov_coefficient,
        cubic_coefficient=point.cubic_coefficient,
        transversality=slope,
        status=status,
        message=STATUS_MESSAGES[status],
        eigenvalues=point.eigenvalues,
    )

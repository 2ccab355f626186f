"""Limit cycles of the exact equations: Hopf normal form and continuation of the cycle branches.

The generic numerics (:mod:`stabmap.numerics.hopf`,
:mod:`stabmap.numerics.periodic_orbits`) see the model through
:class:`ParameterisedSystem`, ``rhs(state, alpha0_deg)``.

References
----------
"Analysis of the Two-Degree-of-Freedom Wing Rock in Advanced Aircraft".
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from stabmap.models.base import EarlyTask
from stabmap.models.wing_rock.aero import (
    AeroModel,
)
from stabmap.models.wing_rock.cubic import CubicModel, asymmetric_terms
from stabmap.models.wing_rock.equations import (
    PITCH_MONOMIALS,
    ROLL_MONOMIALS,
    ExactSystem,
    Vehicle,
    exact_system,
)
from stabmap.models.wing_rock.parameters import ContinuationOptions
from stabmap.models.wing_rock.scalar_field import compiled_field, jacobian_matrix

PARAMETER_STEP_DEG = 1e-4  # central difference of ∂f/∂α0 (see parameter_derivative)


class ParameterisedSystem:
    """``rhs(state, alpha0_deg)`` of the exact equations for the generic numerics.

    Accepts a state (4,) or a stack (k, 4) (``vectorized=True`` in
    :mod:`stabmap.numerics.periodic_orbits` and :mod:`stabmap.numerics.hopf`);
    the batched system of each α0 is built once and cached.
    """

    def __init__(self, aero: AeroModel, vehicle: Vehicle, cache_size: int = 16) -> None:
        self.aero = aero
        self.vehicle = vehicle
        self.cache_size = cache_size
        self._cache: dict[float, ExactSystem] = {}
        self._scalar_cache: dict[float, tuple] = {}
        self._linear_cache: dict[float, tuple] = {}

    def system(self, alpha0_deg: float) -> ExactSystem:
        key = float(alpha0_deg)
        if key not in self._cache:
            self._build([key])
        return self._cache[key]

    def _build(self, keys: list[float]) -> None:
        """The exact systems of several α0 [deg] from one batched :func:`exact_system`.

        Its coefficients are elementwise in α0, so each point's system is
        bitwise the one built alone (tested).
        """
        batch = exact_system(self.aero, self.vehicle, np.radians(keys))
        for i, key in enumerate(keys):
            if len(self._cache) >= self.cache_size:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = batch.subset(np.array([i]))

    def _scalar(self, alpha0_deg: float) -> tuple:
        """Plain-float form of one point's system: the shooting calls it per state,
        where numpy's per-call overhead would dominate (about 5x slower).

        (coefficients interleaved f̂1, f̂2 per monomial, (n2/n3, n1, n2), f, Df):
        the compiled straight-line code of :mod:`.scalar_field` and its arguments.
        """
        key = float(alpha0_deg)
        if key not in self._scalar_cache:
            if len(self._scalar_cache) >= self.cache_size:
                self._scalar_cache.pop(next(iter(self._scalar_cache)))
            system = self.system(key)
            coefficients = tuple(system.coefficients[:, :, 0].T.ravel().tolist())
            exponents = tuple(tuple(int(e) for e in row) for row in system.exponents)
            ratios = (float(system.izz_over_iyy[0]), float(system.n1[0]), float(system.n2[0]))
            zeros = tuple(tuple(bool(c == 0.0) for c in row)
                          for row in system.coefficients[:, :, 0])
            self._scalar_cache[key] = (
                coefficients,
                ratios,
                compiled_field(exponents, False, zeros),  # type: ignore[arg-type]
                compiled_field(exponents, True, zeros),  # type: ignore[arg-type]
            )
        return self._scalar_cache[key]

    def __call__(self, state: np.ndarray, alpha0_deg: float) -> np.ndarray:
        x = np.asarray(state, dtype=float)
        if x.ndim == 2:
            return self.system(alpha0_deg).derivative(x.T).T
        coefficients, ratios, field, _ = self._scalar(alpha0_deg)
        return np.array(field(x.tolist(), coefficients, ratios))

    def jacobian(self, state: np.ndarray, alpha0_deg: float) -> np.ndarray:
        """Exact Df, shape (4, 4) (plain-float evaluation, see :meth:`_scalar`)."""
        coefficients, ratios, _, field = self._scalar(alpha0_deg)
        values = np.asarray(state, dtype=float).tolist()
        _, row_1, row_3 = field(values, coefficients, ratios)  # type: ignore[misc]
        return jacobian_matrix(row_1, row_3)

    def linearise(
        self, state: np.ndarray, alpha0_deg: float, with_sensitivity: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(f, Df, ∂f/∂α0 or None) in one pass: bitwise ``self(state)``,
        :meth:`jacobian` and :meth:`parameter_derivative`.

        The shooting's variational equations ask for the three at every stage
        of every step; one compiled call gives f and Df together (the same
        operations as the separate calls), two more give f at α0 ± the step.
        :class:`~stabmap.numerics.periodic_orbits.flow._VectorField` calls
        this instead of the three when the Jacobian and parameter derivative
        it was given are this object's own.
        """
        centre, plus, minus = self._linearisation_terms(alpha0_deg)
        coefficients, ratios, _, field = centre
        values = np.asarray(state, dtype=float).tolist()
        value, row_1, row_3 = field(values, coefficients, ratios)  # type: ignore[misc]
        matrix = jacobian_matrix(row_1, row_3)
        if not with_sensitivity:
            return np.array(value), matrix, None
        two_steps = 2 * PARAMETER_STEP_DEG
        forward = plus[2](values, plus[0], plus[1])  # type: ignore[operator]
        backward = minus[2](values, minus[0], minus[1])  # type: ignore[operator]
        # the IEEE operations of parameter_derivative's numpy (f+ - f-) / (2 step)
        sensitivity = [(a - b) / two_steps for a, b in zip(forward, backward, strict=True)]
        return np.array(value), matrix, np.array(sensitivity)

    def variational(
        self, alpha0_deg: float, with_sensitivity: bool
    ) -> Callable[[float, np.ndarray], np.ndarray]:
        """``(t, y) -> y'`` of the variational system at one α0, y = (x, Φ, s) (4 + 16 + 4).

        x' = f, Φ' = Df Φ, s' = Df s + ∂f/∂α0 (the last without
        ``with_sensitivity``): bitwise
        :func:`~stabmap.numerics.periodic_orbits.flow._flow`'s generic
        right-hand side with :meth:`linearise` (the same floating-point
        operations, the matrix products by the same numpy calls), which
        uses this one instead.  It is called about 240,000 times in the
        wing-rock diagram's continuation: the three systems are looked up
        once per flow instead of per call, and f, Df and the differences
        go straight from the compiled field into the output.
        """
        centre, plus, minus = self._linearisation_terms(alpha0_deg)
        coefficients, ratios, _, field = centre
        plus_coefficients, plus_ratios, plus_field = plus[0], plus[1], plus[2]
        minus_coefficients, minus_ratios, minus_field = minus[0], minus[1], minus[2]
        two_steps = 2 * PARAMETER_STEP_DEG
        array, concatenate = np.array, np.concatenate

        def augmented(_time: float, y: np.ndarray) -> np.ndarray:
            values = y[:4].tolist()
            value, row_1, row_3 = field(values, coefficients, ratios)
            matrix = array([(0.0, 1.0, 0.0, 0.0), row_1, (0.0, 0.0, 0.0, 1.0), row_3])
            transition = (matrix @ y[4:20].reshape(4, 4)).ravel()
            if not with_sensitivity:
                return concatenate((value, transition))  # type: ignore[no-any-return]
            forward = plus_field(values, plus_coefficients, plus_ratios)
            backward = minus_field(values, minus_coefficients, minus_ratios)
            # the IEEE operations of parameter_derivative's numpy (f+ - f-) / (2 step)
            f0, f1, f2, f3 = forward
            b0, b1, b2, b3 = backward
            sensitivity = array(((f0 - b0) / two_steps, (f1 - b1) / two_steps,
                                 (f2 - b2) / two_steps, (f3 - b3) / two_steps))
            return concatenate(  # type: ignore[no-any-return]
                (value, transition, matrix @ y[20:] + sensitivity)
            )

        return augmented

    def _linearisation_terms(self, alpha0_deg: float) -> tuple[tuple, tuple, tuple]:
        """:meth:`_scalar` at α0 and α0 ± the difference step, the three systems built
        together (one batched :func:`exact_system` for those not cached)."""
        key = float(alpha0_deg)
        entry = self._linear_cache.get(key)
        if entry is None:
            step = PARAMETER_STEP_DEG
            keys = [key, float(alpha0_deg + step), float(alpha0_deg - step)]
            missing = [k for k in keys if k not in self._scalar_cache and k not in self._cache]
            if missing:
                self._build(missing)
            entry = (self._scalar(keys[0]), self._scalar(keys[1]), self._scalar(keys[2]))
            if len(self._linear_cache) >= self.cache_size:
                self._linear_cache.pop(next(iter(self._linear_cache)))
            self._linear_cache[key] = entry
        return entry

    def parameter_derivative(self, state: np.ndarray, alpha0_deg: float) -> np.ndarray:
        """∂f/∂α0 [per deg] by a central difference of the polynomial coefficients.

        The coefficients are polynomials in α0 and sin α0 (smooth), so a step of
        1e-4 deg gives ~1e-9 relative error, far below the shooting tolerance.
        """
        step = PARAMETER_STEP_DEG
        return (self(state, alpha0_deg + step) - self(state, alpha0_deg - step)) / (2 * step)


def cubic_rhs(
    model: CubicModel,
    index: int,
    roll_damping: float | None = None,
    pitch_damping: float | None = None,
) -> Any:
    """``rhs(state, parameter)`` of the truncated Eq. (16) at one point of a batch.

    ``roll_damping``/``pitch_damping`` replace μ̃ and ν̃ (e.g. 0 for the MTS ordering,
    in which both are O(ε)); the parameter argument is ignored.
    """
    mu = model.roll_damping[index] if roll_damping is None else roll_damping
    nu = model.pitch_damping[index] if pitch_damping is None else pitch_damping
    roll_terms = np.array(ROLL_MONOMIALS)
    pitch_terms = np.array(PITCH_MONOMIALS)
    c = model.roll[:, index]
    d = model.pitch[:, index]
    w2 = model.omega_sq[index]
    big2 = model.pitch_frequency_sq[index]

    def rhs(state: np.ndarray, _parameter: float) -> np.ndarray:
        x = np.atleast_2d(np.asarray(state, dtype=float))  # (k, 4)
        roll_monomials = np.prod(x[:, None, :] ** roll_terms[None], axis=2)
        pitch_monomials = np.prod(x[:, None, :] ** pitch_terms[None], axis=2)
        phi, phi_dot, theta, theta_dot = x.T
        out = np.stack(
            [
                phi_dot,
                -w2 * phi + mu * phi_dot + roll_monomials @ c,
                theta_dot,
                -big2 * theta + nu * theta_dot + pitch_monomials @ d,
            ],
            axis=1,
        )
        return out if np.ndim(state) == 2 else out[0]

    return rhs


def p1_from_normal_form(point: Any) -> float:
    """p̃1 [1/(s rad²)] from a :class:`stabmap.numerics.hopf.HopfPoint`.

    On the centre manifold x = z q + c.c., ρ' = Re(c1) ρ³, and the roll amplitude
    is A = 2ρ|q_φ|, so dA/dt = Re(c1)/(4|q_φ|²) A³.
    """
    q_roll = abs(point.right_eigenvector[0])
    return float(point.cubic_coefficient / (4 * q_roll**2))


def p1_normal_form(model: CubicModel, relative_damping: float = 1e-3) -> np.ndarray:
    """p̃1 from the first Lyapunov coefficient of Eq. (16) in the MTS ordering (third route).

    The Hopf normal form (Kuznetsov's l1, finite-difference multilinear forms of
    :mod:`stabmap.numerics.hopf`) of the 4-D truncated system with μ̃ = 0 and the
    pitch damping ν̃ → 0 (both O(ε) in the MTS ordering).  ν̃ = 0 exactly would put
    the pitch pair on the imaginary axis too, so l1 is evaluated at
    ν̃ = −δΩ and −2δΩ (δ = ``relative_damping``) and extrapolated linearly to
    ν̃ = 0 (error O(δ²)).  One Hopf analysis per point and damping (cheap).
    """
    from stabmap.numerics.hopf import hopf_analysis

    out = np.full(model.omega_sq.shape, np.nan)
    for index in range(out.size):
        if not (model.omega_sq[index] > 0 and model.pitch_frequency_sq[index] > 0):
            continue
        values = []
        for factor in (1.0, 2.0):
            damping = -factor * relative_damping * model.pitch_frequency[index]
            point = hopf_analysis(
                cubic_rhs(model, index, 0.0, damping), np.zeros(4), 0.0, vectorized=True
            )
            values.append(p1_from_normal_form(point) if point.status == 0 else np.nan)
        out[index] = 2 * values[0] - values[1]
    return out


BIFURCATION_KINDS: dict[str, int] = {
    "hopf": 0,
    "fold": 1,
    "period_doubling": 2,
    "symmetry_breaking": 3,
    "branch_point": 4,
    "neimark_sacker": 5,
}
MIRROR = np.diag([-1.0, -1.0, 1.0, 1.0])  # (φ, φ̇, θ, θ̇) -> (−φ, −φ̇, θ, θ̇)


def _roll_measure(states: np.ndarray) -> np.ndarray:
    """Roll half peak-to-peak, mean and max |φ| [deg] of one sampled period (samples, 4).

    The extrema of φ are those of the trigonometric interpolant of the samples
    (:func:`~stabmap.numerics.periodic_orbits.periodic_extrema`), not
    the extreme samples: those are low by ~1e-4 relative at 256 samples.
    Half peak-to-peak (max φ − min φ)/2 is what the MTS amplitude A1 (Eq. 50)
    approximates; max |φ| exceeds it on an asymmetric cycle.
    """
    from stabmap.numerics.periodic_orbits import periodic_extrema

    maximum, minimum = periodic_extrema(states[:, 0])
    return np.degrees(
        [0.5 * (maximum - minimum), 0.5 * (maximum + minimum), max(abs(maximum), abs(minimum))]
    )


# A start of a branch through a known cycle: (α0 [deg], state (4,), period [s]),
# or a module-level callable (e.g. a functools.partial) that finds one, or None
CycleStart = tuple[float, np.ndarray, float]
HOPF_TASK = "hopf"


def continue_cycles(
    aero: AeroModel,
    vehicle: Vehicle,
    onset_deg: float,
    upper_deg: float,
    options: ContinuationOptions,
    extra_starts: list[CycleStart] | None = None,
    tasks: Callable[[Callable[..., Any], list[tuple[Any, ...]]], list[Any]] | None = None,
    simulated_starts: list[tuple[float, Callable[[], CycleStart | None]]] | None = None,
    early: Mapping[str, tuple[bool, Any]] | None = None,
) -> dict[str, Any]:
    """Periodic-orbit branches in α0 from the Hopf point, and from extra starting cycles.

    Parameters
    ----------
    aero, vehicle
        The model.
    onset_deg
        Onset estimate [deg] (μ̃ = 0); the Hopf point is re-located on the exact system.
    upper_deg
        Upper α0 bound of the continuation [deg].
    options
        Step and size of the continuation.
    extra_starts
        (α0 [deg], state (4,), period [s]) near other cycles (e.g. a simulated
        asymmetric attractor) to continue in both directions.
    tasks
        ``tasks(function, arguments) -> results in order``, e.g. the engine's
        ``evaluate.tasks`` (the run's workers).  The Hopf branch with its
        period doubling and each direction of each extra start are
        independent sequential continuations, one task each
        (:func:`continuation_plan`); None: one after the other here.  Each
        task builds its own :class:`ParameterisedSystem` and locates the Hopf
        point itself (a pure function of the inputs), so the branches are
        bitwise the same either way.
    simulated_starts
        (α0 [deg], ``find()``) after the extra starts: ``find()`` (module-level,
        picklable) returns the starting cycle or None, and runs inside the
        two tasks of that start (e.g. a simulation to the attractor).
    early
        Outcomes of tasks of :func:`continuation_plan` already run, by key
        (the engine's ``evaluate.early``): those are not run again.

    Returns
    -------
    dict
        ``hopf`` (HopfPoint) and ``branches`` (list of PeriodicOrbitBranch):
        the Hopf branch, the extra starts' branches (up, then down), then the
        period-doubled branch.
    """
    from stabmap.models.base import run_tasks

    planned = continuation_plan(aero, vehicle, onset_deg, upper_deg, options, extra_starts,
                                simulated_starts)
    # handed out longest first, as workers free up: the Hopf branch with its
    # period doubling and the branches down take 4-5 s each in the diagram,
    # the branch up ends after about 12 orbits (1.3 s) and fills a gap
    results = dict(zip([task.key for task in planned],
                       run_tasks(planned, tasks, early), strict=True))
    hopf, primary, doubled = results.pop(HOPF_TASK)
    found: list[tuple[Any, str]] = list(primary)
    for task in sorted((task for task in planned if task.key != HOPF_TASK),
                       key=lambda task: task.arguments[-1]):  # plan order: up, then down
        found.extend(results[task.key])
    if options.period_doubled_branch and found and not primary:
        # no Hopf branch: the period doubling is looked for on the first branch found
        rhs = ParameterisedSystem(aero, vehicle)
        doubled = _period_doubled_branch(rhs, found[0][0], options,
                                         _Settings.of(rhs, aero, options))
    return {
        "hopf": hopf,
        "branches": [branch for branch, _ in found + doubled],
        "origins": [origin for _, origin in found + doubled],
    }


def continuation_plan(
    aero: AeroModel,
    vehicle: Vehicle,
    onset_deg: float,
    upper_deg: float,
    options: ContinuationOptions,
    extra_starts: list[CycleStart] | None = None,
    simulated_starts: list[tuple[float, Callable[[], CycleStart | None]]] | None = None,
) -> list[EarlyTask]:
    """The independent continuations of :func:`continue_cycles`, longest first.

    The Hopf branch with its period doubling (key ``"hopf"``), then for each
    start the branch down, then for each start the branch up (the short
    ones).  The last argument of a cycle task is its plan position (up before
    down, start by start), the order of the branches in the result.
    """
    common = (aero, vehicle, options, onset_deg, upper_deg)
    planned = [EarlyTask(HOPF_TASK, _hopf_task, common)]
    starts: list[tuple[list[str], Any]] = [
        ([f"start {number}, {way}" for way in ("up", "down")], start)
        for number, start in enumerate(extra_starts or [])]
    starts += [(simulated_start_keys(alpha0_deg), find)
               for alpha0_deg, find in simulated_starts or []]
    cycles: list[EarlyTask] = []
    for number, (keys, start) in enumerate(starts):
        for offset, direction in enumerate((1.0, -1.0)):
            cycles.append(EarlyTask(keys[offset], _cycle_task,
                                    (*common, start, direction, 2 * number + offset)))
    planned += sorted(cycles, key=lambda task: task.arguments[-2] > 0)  # down first
    return planned


def simulated_start_keys(alpha0_deg: float) -> list[str]:
    """The task keys (up, down) of the branches through the simulated cycle at α0 [deg]."""
    return [f"simulated cycle at {alpha0_deg!r} deg, {way}" for way in ("up", "down")]


def _located_hopf(rhs: ParameterisedSystem, onset_deg: float) -> Any:
    """The Hopf point on the exact system near the onset estimate (±0.5 deg)."""
    from stabmap.numerics.hopf import locate_hopf

    return locate_hopf(
        rhs, np.zeros(4), onset_deg - 0.5, onset_deg + 0.5, vectorized=True, jacobian=rhs.jacobian
    )


def _hopf_task(
    aero: AeroModel,
    vehicle: Vehicle,
    options: ContinuationOptions,
    onset_deg: float,
    upper_deg: float,
) -> tuple[Any, list[tuple[Any, str]], list[tuple[Any, str]]]:
    """The Hopf point, the primary branch and the period-doubled branch born on it
    (module-level: a task on a worker).  Returns (HopfPoint, branches, doubled
    branches), each branch as (branch, origin)."""
    hopf = _located_hopf(ParameterisedSystem(aero, vehicle), onset_deg)
    if hopf.status != 0:
        return hopf, [], []
    primary, doubled = _continuation_task(aero, vehicle, options, (hopf.parameter, upper_deg),
                                          ("hopf", hopf))
    return hopf, primary, doubled


def _cycle_task(
    aero: AeroModel,
    vehicle: Vehicle,
    options: ContinuationOptions,
    onset_deg: float,
    upper_deg: float,
    start: CycleStart | Callable[[], CycleStart | None],
    direction: float,
    position: int,
) -> list[tuple[Any, str]]:
    """The branch through one starting cycle in one direction (a task on a worker).

    The cycle is shot from ``start`` (called first if it is a function) and
    the branch continued between the Hopf point and ``upper_deg``; no branch
    if the start or its shooting fails.  ``position`` orders the result only.
    """
    from stabmap.numerics.periodic_orbits import find_periodic_orbit

    del position
    cycle = start() if callable(start) else start
    if cycle is None:
        return []
    alpha0_deg, state, period = cycle
    rhs = ParameterisedSystem(aero, vehicle)
    settings = _Settings.of(rhs, aero, options)
    hopf = _located_hopf(rhs, onset_deg)
    orbit = find_periodic_orbit(rhs, state, period, alpha0_deg, **settings.shooting)
    if orbit.status != 0:
        return []
    return _continuation_task(aero, vehicle, options, (hopf.parameter, upper_deg),
                              ("cycle", alpha0_deg, orbit.state, orbit.period, direction))[0]


def _continuation_task(
    aero: AeroModel,
    vehicle: Vehicle,
    options: ContinuationOptions,
    bounds: tuple[float, float],
    start: tuple[Any, ...],
) -> tuple[list[tuple[Any, str]], list[tuple[Any, str]]]:
    """One independent continuation (run inside :func:`_hopf_task`, :func:`_cycle_task`).

    ``start`` is ``("hopf", HopfPoint)``, the primary branch and then the
    period-doubled branch born on it, or ``("cycle", α0 [deg], state, period,
    direction)``, the branch through a converged cycle in one direction.
    Returns (branches, period-doubled branches), each a list of (branch, origin).
    """
    rhs = ParameterisedSystem(aero, vehicle)
    settings = _Settings.of(rhs, aero, options)
    if start[0] == "hopf":
        primary = _branch_from_hopf(rhs, start[1], bounds, options, settings)
        doubled = []
        if options.period_doubled_branch and primary:
            doubled = _period_doubled_branch(rhs, primary[0][0], options, settings)
        return primary, doubled
    _, alpha0_deg, state, period, direction = start
    return _branch_from_cycle(rhs, alpha0_deg, state, period, direction, bounds, options,
                              settings), []


@dataclass(frozen=True)
class _Settings:
    """Keyword arguments of the generic continuation (``common``) and shooting."""

    common: dict[str, Any]
    shooting: dict[str, Any]

    @classmethod
    def of(
        cls, rhs: ParameterisedSystem, aero: AeroModel, options: ContinuationOptions
    ) -> _Settings:
        symmetric = not asymmetric_terms(aero)
        common: dict[str, Any] = dict(
            symmetry=MIRROR if symmetric else None,
            measure=_roll_measure,
            max_points=options.max_points,
            max_step=4 * options.step_deg,
            min_step=1e-3 * options.step_deg,  # a lost corrector fails fast, not in 1e-6 steps
            vectorized=True,
            max_period=100.0,
            rtol=options.rtol,
            atol=options.atol,
            tolerance=options.tolerance,
            jacobian=rhs.jacobian,
            parameter_derivative=rhs.parameter_derivative,
        )
        shooting: dict[str, Any] = dict(
            vectorized=True,
            symmetry=common["symmetry"],
            jacobian=rhs.jacobian,
            rtol=options.rtol,
            atol=options.atol,
            tolerance=options.tolerance,
        )
        return cls(common, shooting)


def _branch_from_hopf(
    rhs: ParameterisedSystem,
    hopf: Any,
    bounds: tuple[float, float],
    options: ContinuationOptions,
    settings: _Settings,
) -> list[tuple[Any, str]]:
    """The primary branch, started from the normal form's cycle just past the Hopf point."""
    from stabmap.numerics.periodic_orbits import (
        continue_periodic_orbits,
        find_periodic_orbit,
        hopf_cycle_guess,
    )

    start = hopf.parameter + 0.1 * options.step_deg
    guess = hopf_cycle_guess(
        np.zeros(4),
        hopf.right_eigenvector,
        hopf.frequency,
        float(hopf.predicted_radius(start)),
    )
    orbit = find_periodic_orbit(rhs, guess.state, guess.period, start, **settings.shooting)
    if orbit.status != 0:
        return []
    branch = continue_periodic_orbits(
        rhs, orbit.state, orbit.period, start, bounds, step=options.step_deg, **settings.common
    )
    return [(branch, "from the Hopf point")]


def _branch_from_cycle(
    rhs: ParameterisedSystem,
    alpha0_deg: float,
    state: np.ndarray,
    period: float,
    direction: float,
    bounds: tuple[float, float],
    options: ContinuationOptions,
    settings: _Settings,
) -> list[tuple[Any, str]]:
    """The branch through the converged cycle (α0, state, period), continued up
    (``direction`` +1) or down (-1)."""
    from stabmap.numerics.periodic_orbits import continue_periodic_orbits

    branch = continue_periodic_orbits(
        rhs,
        state,
        period,
        alpha0_deg,
        bounds,
        step=direction * options.step_deg,
        **settings.common,
    )
    way = "up" if direction > 0 else "down"
    return [(branch, f"from the simulated cycle at {alpha0_deg:g} deg, {way}")]


def _period_doubled_branch(
    rhs: ParameterisedSystem, primary: Any, options: ContinuationOptions, settings: _Settings
) -> list[tuple[Any, str]]:
    """The period-doubled cycles born at the primary branch's first period doubling.

    Followed for one degree (enough to see the next doubling of the cascade).
    """
    from stabmap.numerics.periodic_orbits import switch_branch

    doubling = [
        event for event in primary.bifurcations if event.kind == "period_doubling" and event.located
    ]
    if not doubling:
        return []
    branch = switch_branch(
        rhs,
        doubling[0],
        (doubling[0].parameter, doubling[0].parameter + 1.0),
        step=0.4 * options.step_deg,
        **settings.shooting,
        parameter_derivative=rhs.parameter_derivative,
        measure=_roll_measure,
        max_points=options.max_points,
        max_step=2 * options.step_deg,
        min_step=1e-3 * options.step_deg,
    )
    return [(branch, f"period-doubled, from {doubling[0].parameter:.3f} deg")]

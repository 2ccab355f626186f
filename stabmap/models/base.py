"""The contract between a physics model and the generic sweep engine.

A model module exposes one :class:`Analysis` object per analysis.  The engine
(``stabmap.sweep``) validates the case against ``Analysis.parameters`` and
``Analysis.solver_options``, splits the Cartesian grid into chunks, calls
``Analysis.evaluate`` on each chunk (a *batch* of points, numpy over the
leading axis) and, once the grid is complete, calls ``Analysis.finalize`` for
whole-grid post-processing (located boundaries, onset points, continuation).

Nothing here imports h5py, matplotlib, typer or the case loader.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stabmap.models.options import Options

# Status codes stored in the ``status`` variable (int8).  0 is success.  Codes
# 1-9 are engine-wide; a model may define its own from 10 up and must list them
# in ``Analysis.status_codes`` (they are written to the HDF5 attributes).
STATUS_OK = 0
STATUS_EXCEPTION = 1  # the solver raised at this point
STATUS_NONFINITE = 2  # the solver returned NaN or inf where a value was due
STATUS_NOT_CONVERGED = 3  # an iteration or integrator did not converge
STATUS_SINGULAR = 4  # parameters at a singularity of the model (e.g. resonance)
STATUS_DIVERGED = 5  # the trajectory left every bounded set (no attractor)

# ``flags`` of a 0/1 ``stable`` variable (CF flag_meanings words)
STABLE_FLAGS: dict[int, str] = {0: "unstable", 1: "stable"}

ENGINE_STATUS_CODES: dict[int, str] = {
    STATUS_OK: "ok",
    STATUS_EXCEPTION: "solver raised an exception at this point",
    STATUS_NONFINITE: "solver returned a non-finite value",
    STATUS_NOT_CONVERGED: "iteration or integration did not converge",
    STATUS_SINGULAR: "parameters at a singularity of the model",
    STATUS_DIVERGED: "response diverged (no bounded attractor)",
}


@dataclass(frozen=True)
class Parameter:
    """One model parameter as it may appear in a case file.

    Scalar parameters (``kind`` float or int) may be fixed or a sweep axis.
    Structured parameters (``kind`` object, e.g. an aerodynamic table) are
    fixed only; ``schema`` (a pydantic-compatible type) validates them, or
    ``schema_loader()`` returns that type when a case gives the parameter (a
    type whose module is costly to import and that most cases do not use).  A
    scalar whose ``default`` is None has a default that depends on other
    parameters: the analysis's ``prepare`` hook sets it when the case omits it.
    ``minimum``/``maximum`` are hard limits (outside: bad input);
    ``valid_minimum``/``valid_maximum`` the range the model's data are
    documented for (outside: a warning, an error under ``--strict``).
    """

    name: str
    default: Any
    units: str
    long_name: str
    kind: type = float
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    allow_inf: bool = False
    sweepable: bool = True
    schema: Any = None
    schema_loader: Callable[[], Any] | None = None
    # Why this analysis refuses it as a sweep axis (with ``sweepable=False``).
    not_sweepable_reason: str = ""
    # Non-empty: this analysis does not use the parameter, and why; a value
    # given for it is refused with that reason and it is not stored.
    unused_reason: str = ""
    # The range the model's data are documented for: a case leaving it gets a
    # warning (an error under ``--strict``) naming ``validity_note``.
    valid_minimum: float | None = None
    valid_maximum: float | None = None
    validity_note: str = ""
    # The range holds only for some fixed values (e.g. the default aerodynamic
    # data, not a user's own): ``validity_applies(fixed)``; None: always.
    validity_applies: Callable[[Mapping[str, Any]], bool] | None = None


@dataclass(frozen=True)
class Variable:
    """Description of one output data variable.

    ``dims`` are the *extra* dimensions that follow the sweep axes (e.g.
    ``("mode",)``); with ``grid=False`` the variable does not carry the sweep
    axes at all and ``dims`` is its full dimension list (finalize outputs
    such as ``("thrust", "interval")`` or a continuation branch).
    """

    name: str
    units: str
    long_name: str
    dims: tuple[str, ...] = ()
    dtype: str = "float64"
    grid: bool = True
    fill: float | int = np.nan
    # False: a NaN/inf at an ok point marks the point STATUS_NONFINITE.  Set
    # True where non-finite values are legitimate (padding, "none found").
    allow_nonfinite: bool = False
    # A categorical variable: every code and its meaning (a few words), written
    # as the CF ``flag_values``/``flag_meanings`` attributes.
    flags: Mapping[int, str] | None = None


@dataclass(frozen=True)
class Coordinate:
    """A coordinate for an extra dimension (``mode``, ``time``, ``interval``)."""

    name: str
    values: np.ndarray
    units: str
    long_name: str


@dataclass
class Finalized:
    """What ``Analysis.finalize`` adds once the whole grid is known."""

    variables: dict[str, np.ndarray] = field(default_factory=dict)
    descriptions: list[Variable] = field(default_factory=list)
    coordinates: list[Coordinate] = field(default_factory=list)
    attributes: dict[str, Any] = field(default_factory=dict)


class NoSolverOptions(Options):
    """Solver options of an analysis that has none."""


Evaluator = Callable[[Mapping[str, np.ndarray]], dict[str, np.ndarray]]


@dataclass(frozen=True)
class EarlyTask:
    """A piece of finalize work the engine may run before finalize: ``function(*arguments)``.

    ``key`` names the task: the same key always means the same function on the
    same arguments (the engine hands finalize the result under that key).
    ``function`` is module-level and its arguments and result picklable (it
    runs on a worker).
    """

    key: str
    function: Callable[..., Any]
    arguments: tuple[Any, ...] = ()


def run_tasks(planned: Sequence[EarlyTask],
              tasks: Callable[[Callable[..., Any], list[tuple[Any, ...]]], list[Any]] | None = None,
              early: Mapping[str, tuple[bool, Any]] | None = None) -> list[Any]:
    """The results of ``planned``, in order: those the engine already ran (``early``,
    ``evaluate.early``), the others through ``tasks`` (``evaluate.tasks``) or here.

    A task that raised, early or now, raises here (the first in the order of
    ``planned``), as it would have run in finalize.  The results do not depend
    on which tasks ran early: each is a pure function of its arguments.
    """
    outcomes: dict[int, tuple[bool, Any]] = {}
    for position, task in enumerate(planned):
        if early is not None and task.key in early:
            outcomes[position] = early[task.key]
    missing = [position for position in range(len(planned)) if position not in outcomes]
    run = tasks or (lambda function, arguments: [function(*a) for a in arguments])
    if missing:
        done = run(_task_outcome, [(planned[i].function, planned[i].arguments) for i in missing])
        outcomes.update(zip(missing, done, strict=True))
    results = []
    for position in range(len(planned)):
        succeeded, value = outcomes[position]
        if not succeeded:
            raise value
        results.append(value)
    return results


def _task_outcome(function: Callable[..., Any], arguments: tuple[Any, ...]) -> tuple[bool, Any]:
    """``(True, function(*arguments))``, or ``(False, the exception)`` it raised.

    An exception that does not pickle (it has to cross from a worker) is replaced
    by a ``RuntimeError`` with its type and message.
    """
    try:
        return True, function(*arguments)
    except Exception as error:  # noqa: BLE001 - handed to finalize, which decides
        import pickle

        try:
            pickle.loads(pickle.dumps(error))
        except Exception:  # noqa: BLE001
            error = RuntimeError(f"{type(error).__name__}: {error}")
        return False, error


@dataclass(frozen=True)
class Analysis:
    """One analysis of one model.

    Attributes
    ----------
    model, name
        The case-file ``model`` and ``analysis`` strings.
    parameters
        Every parameter the model accepts, with defaults.
    solver_options
        pydantic model (``extra="forbid"``) of the case's ``solver`` mapping,
        or an :class:`~stabmap.models.options.Options` subclass (numbers and
        names only, validated without importing pydantic).
    outputs
        ``outputs(fixed, axes, solver) -> list[Variable]``: the per-point
        variables ``evaluate`` returns (``status`` is implicit).
    coordinates
        ``coordinates(fixed, axes, solver) -> list[Coordinate]`` for the
        extra dimensions named in ``outputs``.
    evaluate
        ``evaluate(points, solver) -> dict[str, ndarray]``.  ``points`` maps
        every scalar parameter name to a 1-D array of length n (fixed values
        broadcast) and every structured parameter to its validated value.
        Returns each output with leading dimension n, plus ``status`` (int8,
        length n).  Must be a pure function of its inputs.
    finalize
        Optional ``finalize(axes, fixed, solver, grid, evaluate) -> Finalized``
        run once on the complete grid.  ``grid`` maps output names to arrays
        shaped (axis lengths..., extra dims...) plus ``status``; ``evaluate``
        is this analysis's ``evaluate`` bound to ``solver`` for extra batched
        points: ``evaluate(points)`` where ``points`` holds 1-D arrays for
        the parameters that vary (the rest are filled from the fixed values);
        the engine may spread a large batch over its workers.
        ``evaluate.tasks(function, arguments)`` (optional: use ``getattr``)
        runs independent pieces of finalize work, ``function(*args)`` for each
        tuple, on the run's workers, idle by then, and returns the results in
        order; ``function`` must be module-level and its arguments and result
        picklable.  ``evaluate.early`` (optional) maps the keys of the
        :attr:`early_tasks` the engine ran alongside the grid to
        ``(succeeded, result or exception)``; :func:`run_tasks` takes those
        and runs the rest.  Finalize
        variables replace grid variables of the same name.  ``axes`` and
        ``grid`` always come with every axis ascending (the engine sorts a
        descending axis and puts the finalize variables that carry an axis
        back into the case's order), so finalize may assume increasing
        abscissae.
    prepare
        Optional ``prepare(fixed) -> fixed``: derive or cross-check fixed
        parameters (raise ``ValueError("field: message")`` on bad input).
    status_codes
        Model-specific status codes (>= 10) and their meanings.
    finalize_stage
        What ``finalize`` does, in a few words (``"locating edges"``,
        ``"continuing periodic orbits"``), for the progress display.
    check_sweep
        Optional ``check_sweep(fixed, axes, solver)``: refuse, at validation
        and before any work, a case whose sweep the analysis (typically its
        finalize) cannot handle; raise ``ValueError("dotted.path: message")``
        naming the case-file field (``stabmap validate`` exits 2 with it).
    early_tasks
        Optional ``early_tasks(fixed, axes, solver, grid, known, submitted) ->
        list[EarlyTask]``: finalize work that can start before the grid is
        complete, longest first.  The engine calls it before the first chunk
        and after each finished chunk, with ``grid`` as finalize gets it but
        in the case's axis order (not sorted) and filled only where the bool
        array ``known`` (the axis shape) is True, and ``submitted`` the keys
        it already has; it runs the new tasks on the workers between the
        chunks and hands their outcomes to finalize (``evaluate.early``).  A
        task may be returned only once its arguments are those finalize will
        plan with the whole grid (e.g. decided by the points already known);
        finalize plans its tasks itself and runs any the engine did not
        (:func:`run_tasks`), so the result is the same whether, when and
        where a task ran.  Early outcomes are not checkpointed: a resumed
        run computes them again.  With one local job (all in this process)
        the engine runs none: finalize does.
    releases_gil
        Optional ``releases_gil(solver) -> bool``: True if ``evaluate`` with
        these options spends most of its time in code that releases the GIL
        (a compiled kernel).  The engine then evaluates the chunks in threads
        of its own process instead of worker processes, which saves each
        worker's start-up (imports, loading the compiled code); results are
        the same either way (``evaluate`` is pure and pointwise).
    """

    model: str
    name: str
    parameters: Sequence[Parameter]
    outputs: Callable[..., list[Variable]]
    evaluate: Callable[..., dict[str, np.ndarray]]
    solver_options: type[Any] = NoSolverOptions
    coordinates: Callable[..., list[Coordinate]] = lambda fixed, axes, solver: []
    finalize: Callable[..., Finalized] | None = None
    prepare: Callable[[dict[str, Any]], dict[str, Any]] | None = None
    status_codes: Mapping[int, str] = field(default_factory=dict)
    description: str = ""
    check_sweep: Callable[[Mapping[str, Any], Mapping[str, np.ndarray], Any], None] | None = None
    releases_gil: Callable[[Any], bool] | None = None
    early_tasks: Callable[..., Sequence[EarlyTask]] | None = None
    # What finalize does, as the progress display names it ("locating edges").
    finalize_stage: str = "finalizing"

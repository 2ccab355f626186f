"""The ``amplitude`` analysis: MTS and simulated limit-cycle properties over α0, onset, branches."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

import numpy as np

from stabmap.models.base import (
    STATUS_DIVERGED,
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    Analysis,
    EarlyTask,
    Finalized,
    Variable,
)
from stabmap.models.wing_rock.aero import (
    AeroModel,
    resolve_aero,
)
from stabmap.models.wing_rock.branches import store_branches
from stabmap.models.wing_rock.cubic import cubic_model
from stabmap.models.wing_rock.cycles import (
    HOPF_TASK,
    continuation_plan,
    continue_cycles,
    p1_normal_form,
    simulated_start_keys,
)
from stabmap.models.wing_rock.equations import VEHICLE_FIELDS, ExactSystem, Vehicle, exact_system
from stabmap.models.wing_rock.mts import averaged_p1, mts_amplitude, mts_coefficients, onset_angles
from stabmap.models.wing_rock.parameters import (
    PARAMETERS,
    STATUS_CODES,
    STATUS_INTERNAL_RESONANCE,
    STATUS_NO_ROLL_OSCILLATION,
    STATUS_NOT_SETTLED,
    AmplitudeOptions,
    SimulationOptions,
    _inputs,
    _v,
    prepare,
)
from stabmap.models.wing_rock.simulation import SettledResponse, simulate_to_attractor

AMPLITUDE_VARIABLES: tuple[Variable, ...] = (
    _v("roll_damping", "s-1", "roll damping parameter mu~ (Eq. 16)"),
    _v(
        "p1",
        "s-1 rad-2",
        "cubic amplitude coefficient p1~ (Eq. 34), dA1/dt = mu~A1/2 + p1~A1^3",
    ),
    _v(
        "p1_averaged",
        "s-1 rad-2",
        "p1~ by numerical averaging of Eq. (16) (second route)",
    ),
    _v(
        "p1_normal_form",
        "s-1 rad-2",
        "p1~ from the first Lyapunov coefficient of Eq. (16) with mu~ = nu~ = 0 (third route)",
        allow_nonfinite=True,
    ),
    # NaN only where omega^2 <= 0, which has its own status (11)
    _v("natural_roll_frequency", "rad s-1", "omega, linear roll frequency"),
    _v("pitch_frequency", "rad s-1", "Omega, linear pitch frequency", allow_nonfinite=True),
    _v("pitch_damping", "s-1", "pitch damping parameter nu~ (Eq. 16)"),
    _v(
        "amplitude_mts_deg",
        "degree",
        "MTS limit-cycle roll amplitude sqrt(-mu/2p1) (Eq. 50); 0 below onset, NaN if subcritical",
        allow_nonfinite=True,
    ),
    _v(
        "roll_frequency_mts",
        "rad s-1",
        "MTS roll frequency omega + p3~A1^2 (Eq. 51)",
        allow_nonfinite=True,
    ),
    _v("pitch_offset_mts_deg", "degree", "MTS pitch mean m0 A1^2 (Eq. 29)", allow_nonfinite=True),
    _v(
        "pitch_second_harmonic_mts_deg",
        "degree",
        "MTS pitch amplitude at 2 omega, A1^2 sqrt(m1^2 + m2^2) (Eq. 29)",
        allow_nonfinite=True,
    ),
    _v(
        "amplitude_simulated_deg",
        "degree",
        "simulated roll half peak-to-peak (max phi - min phi)/2 after transients, peaks "
        "refined by parabolas (the MTS amplitude's definition)",
        allow_nonfinite=True,
    ),
    _v(
        "roll_max_abs_simulated_deg",
        "degree",
        "simulated roll max |phi| after transients, peaks refined by parabolas",
        allow_nonfinite=True,
    ),
    _v(
        "roll_mean_simulated_deg",
        "degree",
        "simulated roll mean (nonzero: asymmetric cycle)",
        allow_nonfinite=True,
    ),
    _v(
        "roll_frequency",
        "rad s-1",
        "simulated roll frequency (from zero crossings)",
        allow_nonfinite=True,
    ),
    _v("pitch_offset_simulated_deg", "degree", "simulated pitch mean", allow_nonfinite=True),
    _v(
        "pitch_first_harmonic_deg",
        "degree",
        "simulated pitch amplitude at the roll frequency",
        allow_nonfinite=True,
    ),
    _v(
        "pitch_second_harmonic_deg",
        "degree",
        "simulated pitch amplitude at twice the roll frequency",
        allow_nonfinite=True,
    ),
    _v(
        "settle_time",
        "s",
        "simulated time until the oscillation stopped changing",
        allow_nonfinite=True,
    ),
)


def _amplitude_outputs(fixed: Any, axes: Any, solver: Any) -> list[Variable]:
    return list(AMPLITUDE_VARIABLES)


def evaluate_amplitude(points: dict[str, Any], solver: AmplitudeOptions) -> dict[str, np.ndarray]:
    """Analytic (MTS) and simulated limit-cycle properties at a batch of points."""
    aero, vehicle, alpha0, initial = _inputs(points)
    n = alpha0.size
    model = cubic_model(aero, vehicle, alpha0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mts = mts_coefficients(model)
        amplitude = mts_amplitude(model.roll_damping, mts.p1)
        out: dict[str, np.ndarray] = {
            "roll_damping": model.roll_damping,
            "p1": mts.p1,
            "p1_averaged": averaged_p1(model),
            "p1_normal_form": p1_normal_form(model)
            if solver.p1_by_normal_form
            else np.full(n, np.nan),
            "natural_roll_frequency": model.omega,
            "pitch_frequency": model.pitch_frequency,
            "pitch_damping": model.pitch_damping,
            "amplitude_mts_deg": np.degrees(amplitude),
            "roll_frequency_mts": model.omega + mts.p3 * amplitude**2,
            "pitch_offset_mts_deg": np.degrees(mts.m0 * amplitude**2),
            "pitch_second_harmonic_mts_deg": np.degrees(np.hypot(mts.m1, mts.m2) * amplitude**2),
        }
    status = np.full(n, STATUS_OK, dtype=np.int8)
    no_roll_mode = ~(model.omega_sq > 0)
    resonance = np.abs(model.pitch_frequency_sq - 4 * model.omega_sq) < 1e-6 * model.omega_sq
    for key in (
        "amplitude_simulated_deg",
        "roll_max_abs_simulated_deg",
        "roll_mean_simulated_deg",
        "roll_frequency",
        "pitch_offset_simulated_deg",
        "pitch_first_harmonic_deg",
        "pitch_second_harmonic_deg",
        "settle_time",
    ):
        out[key] = np.full(n, np.nan)
    if solver.simulate:
        options = solver.simulation
        run = settle_batch(exact_system(aero, vehicle, alpha0), initial, options)
        m = run.measures
        out["amplitude_simulated_deg"] = np.degrees(m.roll_amplitude)
        out["roll_max_abs_simulated_deg"] = np.degrees(m.roll_max_abs)
        out["roll_mean_simulated_deg"] = np.degrees(m.roll_mean)
        out["roll_frequency"] = m.roll_frequency
        out["pitch_offset_simulated_deg"] = np.degrees(m.pitch_mean)
        out["pitch_first_harmonic_deg"] = np.degrees(m.pitch_first_harmonic)
        out["pitch_second_harmonic_deg"] = np.degrees(m.pitch_second_harmonic)
        out["settle_time"] = run.settle_time
        status[~run.settled] = STATUS_NOT_SETTLED
        status[run.diverged] = STATUS_DIVERGED
        status[run.failed] = STATUS_NOT_CONVERGED
    status[resonance] = STATUS_INTERNAL_RESONANCE
    status[no_roll_mode] = STATUS_NO_ROLL_OSCILLATION
    out["status"] = status
    return out


def settle_batch(
    system: ExactSystem, initial: np.ndarray, options: SimulationOptions
) -> SettledResponse:
    """:func:`simulate_to_attractor` with the case's simulation options."""
    return simulate_to_attractor(
        system,
        initial,
        segment=options.segment,
        max_duration=options.max_duration,
        sample_interval=options.sample_interval,
        settle_tolerance=options.settle_tolerance,
        settle_floor=np.radians(options.settle_floor_deg),
        rtol=options.rtol,
        atol=options.atol,
        divergence_bound=np.radians(options.divergence_bound_deg),
    )


def _scalar_fixed(fixed: dict[str, Any], axes: dict[str, np.ndarray]) -> dict[str, Any]:
    """Fixed parameters, with swept scalars at their first axis value."""
    values = dict(fixed)
    for name, axis in axes.items():
        values[name] = float(np.asarray(axis).ravel()[0])
    return values


def finalize_amplitude(
    axes: dict[str, np.ndarray],
    fixed: dict[str, Any],
    solver: AmplitudeOptions,
    grid: dict[str, np.ndarray],
    evaluate: Any,
) -> Finalized:
    """Onset angle (root attribute) and the periodic-orbit branches."""
    values = _scalar_fixed(fixed, axes)
    aero = resolve_aero(values["aero"])
    vehicle = Vehicle.from_parameters(values)
    lower, upper = solver.onset_search_deg
    onsets = onset_angles(aero, vehicle, lower, upper)
    attributes: dict[str, Any] = {
        "onset_alpha0_deg": float(onsets[0]) if onsets.size else float("nan"),
        "onset_alpha0_deg_all": onsets.astype(float),
    }
    swept_vehicle = sorted(set(axes) & set(VEHICLE_FIELDS))
    if swept_vehicle:
        # one root attribute cannot describe a family of vehicles: say which one it is
        attributes["onset_alpha0_deg_note"] = (
            "for the first value of the swept vehicle parameters " + ", ".join(swept_vehicle)
        )
    if onsets.size:
        model = cubic_model(aero, vehicle, np.radians(onsets[:1]))
        attributes["p1_at_onset"] = float(mts_coefficients(model).p1[0])
    finalized = Finalized(attributes=attributes)
    if _continues(solver, axes) and onsets.size:
        known = np.ones(np.shape(grid["status"]), dtype=bool)
        starts = _simulated_starts(aero, vehicle, values, axes, grid, known, solver)
        try:
            # the independent branches run on the run's workers (idle by now), those
            # the engine started during the grid (early_amplitude_tasks) are taken as done
            found = continue_cycles(
                aero, vehicle, float(onsets[0]), _upper_deg(axes, onsets), solver.continuation,
                tasks=getattr(evaluate, "tasks", None), simulated_starts=starts or [],
                early=getattr(evaluate, "early", None),
            )
        except Exception as error:  # noqa: BLE001 - any numerics failure is reported
            # the grid results stand on their own: a failed continuation is reported,
            # it does not discard the sweep
            finalized.attributes["continuation_error"] = f"{type(error).__name__}: {error}"
        else:
            store_branches(finalized, found)
    return finalized


def _continues(solver: AmplitudeOptions, axes: Mapping[str, np.ndarray]) -> bool:
    """Whether finalize continues the cycle branches (over α0 alone)."""
    return bool(solver.continuation.enabled) and set(axes) <= {"alpha0_deg"}


def _upper_deg(axes: Mapping[str, np.ndarray], onsets: np.ndarray) -> float:
    """Upper α0 bound of the continuation [deg]: the sweep's, at least 1 deg past onset."""
    return max(float(np.max(axes["alpha0_deg"])), float(onsets[0]) + 1.0)


def early_amplitude_tasks(
    fixed: dict[str, Any],
    axes: dict[str, np.ndarray],
    solver: AmplitudeOptions,
    grid: dict[str, np.ndarray],
    known: np.ndarray,
    submitted: frozenset[str],
) -> list[EarlyTask]:
    """The continuations finalize will run that can start during the grid
    (``Analysis.early_tasks``).

    The Hopf branch depends on the model alone: it is returned at once.  The
    branches through the first simulated asymmetric attractor are returned
    once the points up to it are known (on an ascending α0 axis; on another
    order finalize runs them).  Their arguments are those finalize plans with
    the whole grid (:func:`finalize_amplitude`, the same functions).
    """
    if not _continues(solver, axes):
        return []
    alpha0 = np.asarray(axes["alpha0_deg"], dtype=float)
    # None: not decided by the points known so far (or not ascending: finalize's)
    decided = (_simulated_starts(None, None, fixed, axes, grid, known, solver)
               if np.all(np.diff(alpha0) > 0) else None)
    if decided is None and np.all(np.diff(alpha0) > 0):
        # the Hopf task waits for the asymmetric start: the grid's first points,
        # which decide it, finish sooner on all the workers, and the branch down
        # from it (as long as the Hopf task) is the longest wait after the grid
        return []
    wanted = {HOPF_TASK}
    for alpha0_deg, _ in decided or []:
        wanted.update(simulated_start_keys(alpha0_deg))
    if wanted <= submitted:  # nothing new: spare the onset search
        return []
    values = _scalar_fixed(fixed, axes)
    aero = resolve_aero(values["aero"])
    vehicle = Vehicle.from_parameters(values)
    lower, upper = solver.onset_search_deg
    onsets = onset_angles(aero, vehicle, lower, upper)
    if not onsets.size:
        return []
    starts = (_simulated_starts(aero, vehicle, values, axes, grid, known, solver)
              if decided else [])
    planned = continuation_plan(aero, vehicle, float(onsets[0]), _upper_deg(axes, onsets),
                                solver.continuation, simulated_starts=starts or [])
    return [task for task in planned if task.key not in submitted]


def _simulated_starts(
    aero: AeroModel | None,
    vehicle: Vehicle | None,
    values: dict[str, Any],
    axes: Mapping[str, np.ndarray],
    grid: Mapping[str, np.ndarray],
    known: np.ndarray,
    solver: AmplitudeOptions,
) -> list[tuple[float, Any]] | None:
    """The start on the first simulated asymmetric attractor (roll mean ≠ 0), if any:
    [(α0 [deg], a picklable ``find()``)], [] if there is none, None while the
    points known so far (``known``, ascending α0) cannot tell.

    ``find()`` repeats the simulation at that one α0 to obtain a state on the
    attractor (:func:`_simulated_cycle`); the continuation then follows the
    branch it belongs to.  With ``aero`` None only the decision is made (the
    start's ``find`` is None).
    """
    if not solver.continuation.asymmetric_branch:
        return []
    if "roll_mean_simulated_deg" not in grid or not solver.simulate:
        return []
    known = np.asarray(known).ravel()
    mean = np.abs(np.asarray(grid["roll_mean_simulated_deg"])).ravel()
    amplitude = np.asarray(grid["amplitude_simulated_deg"]).ravel()
    ok = known & (np.asarray(grid["status"]).ravel() == STATUS_OK) & (
        mean > 0.1 * np.maximum(amplitude, 1e-9)
    )
    if not ok.any():
        return [] if known.all() else None
    first = int(np.argmax(ok))
    if not known[:first].all():
        return None
    alpha0_deg = float(np.asarray(axes["alpha0_deg"]).ravel()[first])
    if aero is None or vehicle is None:
        return [(alpha0_deg, None)]
    find = functools.partial(_simulated_cycle, aero, vehicle, alpha0_deg,
                             float(values["initial_roll_deg"]),
                             float(values["initial_pitch_deg"]), solver.simulation)
    return [(alpha0_deg, find)]


def _simulated_cycle(
    aero: AeroModel,
    vehicle: Vehicle,
    alpha0_deg: float,
    initial_roll_deg: float,
    initial_pitch_deg: float,
    options: SimulationOptions,
) -> tuple[float, np.ndarray, float] | None:
    """(α0 [deg], final state (4,), period [s]) of the simulation from the case's initial
    condition at one α0 (:func:`settle_batch`), None if it found no roll frequency."""
    initial = np.zeros((4, 1))
    initial[0] = np.radians(initial_roll_deg)
    initial[2] = np.radians(initial_pitch_deg)
    run = settle_batch(exact_system(aero, vehicle, np.radians([alpha0_deg])), initial, options)
    frequency = run.measures.roll_frequency[0]
    if not np.isfinite(frequency):
        return None
    return alpha0_deg, run.final_state[:, 0], 2 * np.pi / frequency


AMPLITUDE = Analysis(
    model="wing-rock",
    name="amplitude",
    parameters=PARAMETERS,
    outputs=_amplitude_outputs,
    evaluate=evaluate_amplitude,
    solver_options=AmplitudeOptions,
    finalize=finalize_amplitude,
    early_tasks=early_amplitude_tasks,
    finalize_stage="locating the onset, continuing orbits",
    prepare=prepare,
    status_codes=STATUS_CODES,
    description="wing-rock onset, MTS and simulated limit-cycle amplitude over alpha0",
)

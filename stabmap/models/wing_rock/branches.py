"""The continued cycle branches and their bifurcations as ``grid=False`` output variables.

:func:`store_branches` turns what :func:`~stabmap.models.wing_rock.cycles.continue_cycles`
found into two tables: one row per continued orbit (dimension ``branch_point``)
and one row per cycle bifurcation, the Hopf point first (``cycle_bifurcation``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from stabmap.models.base import Coordinate, Finalized, Variable
from stabmap.models.wing_rock.cycles import BIFURCATION_KINDS, p1_from_normal_form

# (variable, units, long name, column, dtype) of the two tables
POINT_VARIABLES: tuple[tuple[str, str, str, str, str], ...] = (
    ("branch_alpha0_deg", "degree", "alpha0 of the continued periodic orbit", "alpha", "float64"),
    (
        "branch_amplitude_deg",
        "degree",
        "roll half peak-to-peak (max phi - min phi)/2 of the continued orbit, extrema "
        "interpolated (the MTS amplitude's definition)",
        "amp",
        "float64",
    ),
    (
        "branch_roll_max_abs_deg",
        "degree",
        "roll max |phi| of the continued orbit, extrema interpolated",
        "max_abs",
        "float64",
    ),
    ("branch_roll_mean_deg", "degree", "roll mean of the continued orbit", "mean", "float64"),
    ("branch_period", "s", "period of the continued orbit", "period", "float64"),
    (
        "branch_stable",
        "1",
        "every Floquet multiplier inside the unit circle",
        "stable",
        "int8",
    ),
    (
        "branch_id",
        "1",
        "position along branch of the continued branch (0: from the Hopf point)",
        "branch",
        "int8",
    ),
    (
        "branch_max_multiplier",
        "1",
        "largest modulus of the nontrivial Floquet multipliers",
        "multiplier",
        "float64",
    ),
)
EVENT_VARIABLES: tuple[tuple[str, str, str, str, str], ...] = (
    ("cycle_bifurcation_alpha0_deg", "degree", "alpha0 of the bifurcation", "alpha", "float64"),
    (
        "cycle_bifurcation_amplitude_deg",
        "degree",
        "roll half peak-to-peak (max phi - min phi)/2 at the bifurcation, "
        "interpolated along its branch",
        "amp",
        "float64",
    ),
    (
        "cycle_bifurcation_roll_max_abs_deg",
        "degree",
        "roll max |phi| at the bifurcation, interpolated along its branch",
        "max_abs",
        "float64",
    ),
    (
        "cycle_bifurcation_kind",
        "1",
        "kind of the bifurcation",
        "kind",
        "int8",
    ),
    ("cycle_bifurcation_located", "1", "refined by root finding", "located", "int8"),
    ("cycle_bifurcation_branch", "1", "branch_id on which it was detected", "branch", "int8"),
)
# the categorical columns' codes (CF flag_values/flag_meanings)
FLAGS: dict[str, dict[int, str]] = {
    "branch_stable": {0: "unstable", 1: "stable"},
    "cycle_bifurcation_kind": {code: name for name, code in BIFURCATION_KINDS.items()},
    "cycle_bifurcation_located": {0: "detected_between_samples", 1: "located"},
}
POINT_DIMENSION = "branch_point"
EVENT_DIMENSION = "cycle_bifurcation"


def store_branches(finalized: Finalized, found: dict[str, Any]) -> None:
    """Branch points and cycle bifurcations as grid=False variables.

    ``found`` is the result of ``continue_cycles``: ``hopf`` (the located Hopf
    point), ``branches`` (periodic-orbit branches) and ``origins`` (how each
    branch was started).
    """
    hopf = found["hopf"]
    branches = found["branches"]
    finalized.attributes.update(_branch_attributes(hopf))
    points = _branch_points(branches)
    events = _cycle_bifurcations(hopf, branches)
    if points["alpha"]:  # no continued orbit: the point table is left out
        _add_table(finalized, POINT_VARIABLES, points, POINT_DIMENSION)
    _add_table(finalized, EVENT_VARIABLES, events, EVENT_DIMENSION)
    origins = list(found.get("origins", []))
    if points["alpha"] and origins:  # how each branch was started: the labels of `branch`
        finalized.coordinates.append(
            Coordinate("branch", np.asarray(origins, dtype=str), "1",
                       "how each continued branch was started")
        )
    for dimension, size in (
        (POINT_DIMENSION, len(points["alpha"])),
        (EVENT_DIMENSION, len(events["alpha"])),
    ):
        if size:
            finalized.coordinates.append(
                Coordinate(
                    dimension,
                    np.arange(size, dtype=np.int32),
                    "1",
                    f"index of the {dimension.replace('_', ' ')}",
                )
            )


def _branch_attributes(hopf: Any) -> dict[str, Any]:
    """Root attributes: the exactly located onset and p1 from the normal form."""
    return {
        "onset_alpha0_deg_hopf": float(hopf.parameter),
        "p1_exact_at_onset": p1_from_normal_form(hopf) if hopf.status == 0 else float("nan"),
    }


def _branch_points(branches: Sequence[Any]) -> dict[str, list]:
    """The columns of the point table: every orbit of every branch, in branch order."""
    rows: dict[str, list] = {
        k: []
        for k in ("alpha", "amp", "max_abs", "mean", "period", "stable", "branch", "multiplier")
    }
    for number, branch in enumerate(branches):
        amplitude = np.asarray(branch.amplitude)
        rows["alpha"].extend(branch.parameter)
        rows["amp"].extend(amplitude[:, 0])
        rows["mean"].extend(amplitude[:, 1])
        rows["max_abs"].extend(amplitude[:, 2])
        rows["period"].extend(branch.period)
        rows["stable"].extend(np.asarray(branch.stable, dtype=int))
        rows["branch"].extend([number] * len(branch.parameter))
        rows["multiplier"].extend(np.max(np.abs(branch.multipliers), axis=1))
    return rows


def _cycle_bifurcations(hopf: Any, branches: Sequence[Any]) -> dict[str, list]:
    """The columns of the event table: the Hopf point, then each branch's bifurcations.

    The amplitude of a bifurcation is interpolated along its branch (sorted by α0).
    """
    events: dict[str, list] = {
        "alpha": [hopf.parameter],
        "amp": [0.0],
        "max_abs": [0.0],
        "kind": [BIFURCATION_KINDS["hopf"]],
        "located": [int(hopf.status == 0)],
        "branch": [0],
    }
    for number, branch in enumerate(branches):
        amplitude = np.asarray(branch.amplitude)
        order = np.argsort(branch.parameter)
        along = branch.parameter[order]
        for event in branch.bifurcations:
            events["alpha"].append(event.parameter)
            for column, key in ((0, "amp"), (2, "max_abs")):
                value = np.interp(event.parameter, along, amplitude[order, column])
                events[key].append(float(value))
            events["kind"].append(BIFURCATION_KINDS.get(event.kind, -1))
            events["located"].append(int(event.located))
            events["branch"].append(number)
    return events


def _add_table(
    finalized: Finalized,
    variables: Sequence[tuple[str, str, str, str, str]],
    columns: dict[str, list],
    dimension: str,
) -> None:
    """One grid=False variable per column, along ``dimension``."""
    for name, units, long_name, column, dtype in variables:
        finalized.variables[name] = np.asarray(columns[column], dtype=dtype)
        finalized.descriptions.append(
            Variable(
                name,
                units,
                long_name,
                dims=(dimension,),
                dtype=dtype,
                grid=False,
                allow_nonfinite=True,
                flags=FLAGS.get(name),
            )
        )

"""The continued cycle branches and their bifurcations as ``grid=False`` output variables."""

from __future__ import annotations

from typing import Any

import numpy as np

from stabmap.models.base import (
    Coordinate,
    Finalized,
    Variable,
)
from stabmap.models.wing_rock.cycles import BIFURCATION_KINDS, p1_from_normal_form


def _store_branches(finalized: Finalized, found: dict[str, Any]) -> None:
    """Branch points and cycle bifurcations as grid=False variables."""
    hopf = found["hopf"]
    branches = found["branches"]
    finalized.attributes["onset_alpha0_deg_hopf"] = float(hopf.parameter)
    finalized.attributes["p1_exact_at_onset"] = (
        p1_from_normal_form(hopf) if hopf.status == 0 else float("nan")
    )
    finalized.attributes["branch_origins"] = "; ".join(
        f"{number}: {origin}" for number, origin in enumerate(found.get("origins", []))
    )
    finalized.attributes["cycle_bifurcation_kinds"] = ", ".join(
        f"{code} {name}" for name, code in BIFURCATION_KINDS.items()
    )
    rows: dict[str, list] = {
        k: [] for k in ("alpha", "amp", "mean", "period", "stable", "branch", "multiplier")
    }
    events: dict[str, list] = {k: [] for k in ("alpha", "amp", "kind", "located", "branch")}
    events["alpha"].append(hopf.parameter)
    events["amp"].append(0.0)
    events["kind"].append(BIFURCATION_KINDS["hopf"])
    events["located"].append(int(hopf.status == 0))
    events["branch"].append(0)
    for number, branch in enumerate(branches):
        amplitude = np.asarray(branch.amplitude)
        rows["alpha"].extend(branch.parameter)
        rows["amp"].extend(amplitude[:, 0])
        rows["mean"].extend(amplitude[:, 1])
        rows["period"].extend(branch.period)
        rows["stable"].extend(np.asarray(branch.stable, dtype=int))
        rows["branch"].extend([number] * len(branch.parameter))
        rows["multiplier"].extend(np.max(np.abs(branch.multipliers), axis=1))
        order = np.argsort(branch.parameter)
        for event in branch.bifurcations:
            events["alpha"].append(event.parameter)
            events["amp"].append(
                float(np.interp(event.parameter, branch.parameter[order], amplitude[order, 0]))
            )
            events["kind"].append(BIFURCATION_KINDS.get(event.kind, -1))
            events["located"].append(int(event.located))
            events["branch"].append(number)
    point = ("branch_point",)
    event_dim = ("cycle_bifurcation",)
    table = [
        (
            "branch_alpha0_deg",
            "deg",
            "alpha0 of the continued periodic orbit",
            rows["alpha"],
            "float64",
            point,
        ),
        (
            "branch_amplitude_deg",
            "deg",
            "roll half peak-to-peak of the continued orbit",
            rows["amp"],
            "float64",
            point,
        ),
        (
            "branch_roll_mean_deg",
            "deg",
            "roll mean of the continued orbit",
            rows["mean"],
            "float64",
            point,
        ),
        ("branch_period", "s", "period of the continued orbit", rows["period"], "float64", point),
        (
            "branch_stable",
            "1",
            "1 if every Floquet multiplier is inside the unit circle",
            rows["stable"],
            "int8",
            point,
        ),
        (
            "branch_id",
            "1",
            "index of the continued branch (0: from the Hopf point)",
            rows["branch"],
            "int8",
            point,
        ),
        (
            "branch_max_multiplier",
            "1",
            "largest modulus of the nontrivial Floquet multipliers",
            rows["multiplier"],
            "float64",
            point,
        ),
        (
            "cycle_bifurcation_alpha0_deg",
            "deg",
            "alpha0 of the bifurcation",
            events["alpha"],
            "float64",
            event_dim,
        ),
        (
            "cycle_bifurcation_amplitude_deg",
            "deg",
            "roll amplitude at the bifurcation",
            events["amp"],
            "float64",
            event_dim,
        ),
        (
            "cycle_bifurcation_kind",
            "1",
            "kind code (see attribute cycle_bifurcation_kinds)",
            events["kind"],
            "int8",
            event_dim,
        ),
        (
            "cycle_bifurcation_located",
            "1",
            "1 if refined by root finding",
            events["located"],
            "int8",
            event_dim,
        ),
        (
            "cycle_bifurcation_branch",
            "1",
            "branch_id on which it was detected",
            events["branch"],
            "int8",
            event_dim,
        ),
    ]
    for name, units, long_name, data, dtype, dims in table:
        if dims == point and not rows["alpha"]:
            continue
        finalized.variables[name] = np.asarray(data, dtype=dtype)
        finalized.descriptions.append(
            Variable(
                name, units, long_name, dims=dims, dtype=dtype, grid=False, allow_nonfinite=True
            )
        )
    for dim, size in (
        ("branch_point", len(rows["alpha"])),
        ("cycle_bifurcation", len(events["alpha"])),
    ):
        if size:
            finalized.coordinates.append(
                Coordinate(dim, np.arange(size), "1", f"index of the {dim.replace('_', ' ')}")
            )

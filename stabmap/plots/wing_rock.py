"""Wing-rock diagrams: α0–amplitude bifurcation diagram with μ̃, p̃1 (Fig. 5), responses.

Each function reads a stored :class:`~stabmap.result.Result`; nothing is recomputed.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from stabmap.plots import save_figure
from stabmap.result import Result

if TYPE_CHECKING:
    from matplotlib.figure import Figure

KIND_LABELS = {
    0: "Hopf",
    1: "fold",
    2: "period doubling",
    3: "symmetry breaking",
    4: "branch point",
    5: "Neimark-Sacker",
}


def _figure(rows: int, columns: int, size: tuple[float, float]):  # noqa: ANN202
    from matplotlib.figure import Figure  # no pyplot: no global state, no GUI backend

    figure = Figure(figsize=size, constrained_layout=True)
    axes = figure.subplots(rows, columns, squeeze=False)
    return figure, axes


def _draw_branches(ax, result: Result) -> None:  # noqa: ANN001
    """Continued periodic orbits: stable solid, unstable dashed, per branch."""
    if "branch_alpha0_deg" not in result:
        return
    alpha = np.asarray(result["branch_alpha0_deg"])
    amplitude = np.asarray(result["branch_amplitude_deg"])
    stable = np.asarray(result["branch_stable"]).astype(bool)
    branch = np.asarray(result["branch_id"])
    labelled: dict[tuple[int, bool], bool] = {}
    origins = dict(
        item.split(": ", 1)
        for item in str(result.attrs.get("branch_origins", "")).split("; ")
        if ": " in item
    )
    for number in np.unique(branch):
        index = np.nonzero(branch == number)[0]  # in continuation order
        # split into runs of equal stability so each run has one line style
        cuts = np.nonzero(np.diff(stable[index].astype(int)))[0] + 1
        for start, run in zip(np.concatenate([[0], cuts]), np.split(index, cuts), strict=True):
            if run.size == 0:
                continue
            # join to the next point so the curve has no gaps at stability changes
            end = min(start + run.size, index.size - 1)
            segment = index[start : end + 1]
            kind = bool(stable[run[0]])
            ax.plot(
                alpha[segment],
                amplitude[segment],
                color=("tab:blue", "tab:green", "tab:purple", "tab:orange")[int(number) % 4],
                linestyle="-" if kind else "--",
                linewidth=1.6,
                label=None
                if (number, kind) in labelled
                else f"{origins.get(str(number), f'branch {number}')}, "
                f"{'stable' if kind else 'unstable'}",
            )
            labelled[(number, kind)] = True


def _draw_bifurcations(ax, result: Result) -> None:  # noqa: ANN001
    if "cycle_bifurcation_alpha0_deg" not in result:
        onset = result.attrs.get("onset_alpha0_deg")
        if onset is not None and np.isfinite(onset):
            ax.plot([onset], [0.0], "k^", markersize=7)
            ax.annotate(
                f"onset {onset:.2f}°",
                (onset, 0.0),
                textcoords="offset points",
                xytext=(4, 8),
                fontsize=8,
            )
        return
    alpha = np.asarray(result["cycle_bifurcation_alpha0_deg"])
    amplitude = np.asarray(result["cycle_bifurcation_amplitude_deg"])
    kind = np.asarray(result["cycle_bifurcation_kind"])
    for number, (a, y, k) in enumerate(zip(alpha, amplitude, kind, strict=True)):
        ax.plot([a], [y], "k^" if k == 0 else "ks", markersize=5)
        label = KIND_LABELS.get(int(k), "?")
        text = f"{label} {a:.2f}°" if k else f"Hopf (onset) {a:.2f}°"
        # alternate label offsets: neighbouring bifurcations are often close
        offset = (6, 8) if number % 2 == 0 else (6, -14)
        ax.annotate(text, (a, y), textcoords="offset points", xytext=offset, fontsize=7)


def plot_amplitude(result: Result, path: str | Path | None) -> Figure:
    """α0–amplitude bifurcation diagram (top) and μ̃, p̃1 vs α0 (bottom, paper Fig. 5).

    Top: MTS amplitude √(−μ̃/2p̃1) (line), simulated amplitudes from the case's
    initial condition (markers; open markers: asymmetric cycles, crosses: not
    settled), continued periodic orbits (stable solid, unstable dashed), onset and
    cycle bifurcations labelled.  Bottom: roll damping μ̃ and p̃1 on twin axes.
    """
    alpha = np.asarray(result["alpha0_deg"])
    status = np.asarray(result["status"])
    figure, axes = _figure(2, 1, (11.0, 8.5))
    top, bottom = axes[0, 0], axes[1, 0]
    top.plot(alpha, result["amplitude_mts_deg"], "k-", linewidth=1.2, label="MTS, Eq. (50)")
    simulated = np.asarray(result["amplitude_simulated_deg"])
    if np.isfinite(simulated).any():
        mean = np.abs(np.asarray(result["roll_mean_simulated_deg"]))
        ok = status == 0
        symmetric = ok & (mean <= 0.1 * np.maximum(simulated, 1e-9))
        top.plot(
            alpha[symmetric],
            simulated[symmetric],
            "o",
            color="tab:red",
            markersize=4,
            label="simulation (symmetric cycle)",
        )
        top.plot(
            alpha[ok & ~symmetric],
            simulated[ok & ~symmetric],
            "o",
            markersize=4,
            markerfacecolor="none",
            color="tab:red",
            label="simulation (asymmetric cycle)",
        )
        drifting = status == 10
        if drifting.any():
            top.plot(
                alpha[drifting],
                simulated[drifting],
                "x",
                color="tab:red",
                label="simulation, not settled",
            )
        diverged = status == 5
        if diverged.any():
            top.axvspan(
                alpha[diverged].min(),
                alpha[diverged].max(),
                color="0.9",
                zorder=0,
                label="diverges from the initial condition",
            )
    _draw_branches(top, result)
    _draw_bifurcations(top, result)
    top.set_xlabel("nominal angle of attack α0 [deg]")
    top.set_ylabel("roll amplitude [deg]")
    top.set_title(f"wing rock: {result.attrs.get('name', '')}", fontsize=10)
    top.grid(True, linewidth=0.3)
    # outside the axes: the curves fill the diagram
    top.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    bottom.plot(alpha, result["roll_damping"], "k-", label="μ̃ [1/s]")
    bottom.axhline(0.0, color="0.5", linewidth=0.5)
    bottom.set_xlabel("nominal angle of attack α0 [deg]")
    bottom.set_ylabel("roll damping μ̃ [1/s]")
    twin = bottom.twinx()
    twin.plot(alpha, result["p1"], "k--", label="p̃1 [1/(s rad²)], Eq. (34)")
    if "p1_normal_form" in result and np.isfinite(result["p1_normal_form"]).any():
        every = max(1, alpha.size // 20)
        twin.plot(
            alpha[::every],
            np.asarray(result["p1_normal_form"])[::every],
            "o",
            color="tab:blue",
            markerfacecolor="none",
            markersize=5,
            label="p̃1 from the Hopf normal form (l1)",
        )
    twin.set_ylabel("p̃1 [1/(s rad²)]")
    lines = bottom.get_lines()[:1] + twin.get_lines()
    bottom.legend(lines, [line.get_label() for line in lines], fontsize=8, loc="upper left")
    bottom.set_title("roll damping and cubic coefficient (paper Fig. 5)", fontsize=10)
    bottom.grid(True, linewidth=0.3)
    return save_figure(figure, path, dpi=120)


def plot_response(result: Result, path: str | Path | None) -> Figure:
    """Roll and pitch time histories per α0: numerical (solid), MTS (dashed)."""
    alpha = np.atleast_1d(np.asarray(result["alpha0_deg"]))
    time = np.asarray(result["time"])
    columns = alpha.size
    figure, axes = _figure(2, columns, (5.5 * columns, 6.0))
    for column, a in enumerate(alpha):
        for row, (numerical, analytic, label) in enumerate(
            (
                ("roll_deg", "roll_mts_deg", "roll φ [deg]"),
                ("pitch_deg", "pitch_mts_deg", "pitch θ [deg]"),
            )
        ):
            ax = axes[row, column]
            ax.plot(
                time, np.asarray(result[numerical])[column], "k-", linewidth=0.9, label="numerical"
            )
            ax.plot(time, np.asarray(result[analytic])[column], "r--", linewidth=0.9, label="MTS")
            ax.set_ylabel(label)
            ax.grid(True, linewidth=0.3)
            if row == 0:
                ax.set_title(f"α0 = {a:g}°", fontsize=10)
                ax.legend(fontsize=8, loc="upper right")
            else:
                ax.set_xlabel("time [s]")
    return save_figure(figure, path, dpi=120)

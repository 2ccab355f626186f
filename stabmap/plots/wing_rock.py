"""Wing-rock diagrams: bifurcation diagram with μ̃, p̃1 (paper Fig. 5), responses.

Each function reads a stored :class:`~stabmap.result.Result`; nothing is
recomputed.  The amplitude diagram is drawn against the swept axis the result
has (α0 in the paper; airspeed, density, ... just as well); two or three axes
give one curve per value or small multiples.
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from stabmap.plots.common import (
    DPI,
    FigureOptions,
    apply_figure_slice,
    axis_label,
    draw_generic,
    figure_options,
    fixed_text,
    parameter_text,
    set_scale,
    slice_title,
    style_context,
    two_lines,
    with_si_prefixes,
)
from stabmap.result import Result

KIND_LABELS = {
    0: "Hopf",
    1: "fold",
    2: "period doubling",
    3: "symmetry breaking",
    4: "branch point",
    5: "Neimark-Sacker",
}
_BRANCH_COLOURS = ("#0072B2", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#D55E00")
_VEHICLE = ("alpha0_deg", "airspeed", "density", "span", "chord", "area", "Ixx", "Iyy",
            "Izz", "Ixz", "initial_roll_deg", "initial_pitch_deg")
_DAMPING = r"roll damping $\tilde\mu$ [s$^{-1}$]"
_CUBIC = r"cubic coefficient $\tilde p_1$ [s$^{-1}$ rad$^{-2}$]"


def _set_parameters(result: Result) -> list[str]:
    """The vehicle parameters the case file set (defaults stay unnamed)."""
    from stabmap.plots.common import _stored_case

    given = _stored_case(result).get("parameters") or {}
    return [name for name in _VEHICLE if name in given or name == "alpha0_deg"]


def _title(result: Result, what: str) -> str:
    details = fixed_text(result, _set_parameters(result))
    extra = slice_title(result)
    return two_lines(what, ", ".join(p for p in (details, extra) if p))


def _origin_words(text: str) -> str:
    """``from the simulated cycle at 31.25 deg, up`` -> ``... at α0 = 31.25°, up``."""
    return re.sub(r"at (-?[\d.]+) deg", r"at $\\alpha_0$ = \1°", text).replace(
        "from 34.554 deg", "from 34.554°")


def _draw_branches(ax: Axes, result: Result) -> list[Any]:
    """Continued periodic orbits: stable solid, unstable dashed; one colour per branch.

    Returns legend handles (one per branch, colour only).
    """
    if "branch_alpha0_deg" not in result:
        return []
    alpha = np.asarray(result["branch_alpha0_deg"])
    amplitude = np.asarray(result["branch_amplitude_deg"])
    stable = np.asarray(result["branch_stable"]).astype(bool)
    branch = np.asarray(result["branch_id"])
    if "branch" in result.data:  # the string coordinate of CF-1.10 files
        origins = {str(number): str(origin) for number, origin in enumerate(result["branch"])}
    else:  # before: a "; "-joined root attribute
        origins = dict(
            item.split(": ", 1)
            for item in str(result.attrs.get("branch_origins", "")).split("; ")
            if ": " in item
        )
    handles = []
    for number in np.unique(branch):
        colour = _BRANCH_COLOURS[int(number) % len(_BRANCH_COLOURS)]
        index = np.nonzero(branch == number)[0]  # in continuation order
        # split into runs of equal stability so each run has one line style
        cuts = np.nonzero(np.diff(stable[index].astype(int)))[0] + 1
        for start, run in zip(np.concatenate([[0], cuts]), np.split(index, cuts), strict=True):
            if run.size == 0:
                continue
            # join to the next point so the curve has no gaps at stability changes
            end = min(start + run.size, index.size - 1)
            segment = index[start : end + 1]
            ax.plot(alpha[segment], amplitude[segment], color=colour,
                    linestyle="-" if stable[run[0]] else "--", linewidth=1.1, zorder=2)
        text = _origin_words(origins.get(str(number), f"branch {number}"))
        handles.append(Line2D([], [], color=colour, lw=1.1, label=f"continued orbit, {text}"))
    return handles


def _bifurcation_texts(alpha: np.ndarray, kind: np.ndarray) -> list[str]:
    """Labels with enough decimals to tell close bifurcations apart (34.5543 vs 34.5601)."""
    texts = []
    for a, k in zip(alpha, kind, strict=True):
        closest = np.min(np.abs(np.delete(alpha, np.nonzero(alpha == a)[0][:1]) - a),
                         initial=np.inf)
        decimals = 2 if closest >= 0.02 else 4
        name = KIND_LABELS.get(int(k), "bifurcation") if k else "Hopf (onset)"
        texts.append(f"{name} {a:.{decimals}f}°")
    return texts


def _draw_bifurcations(ax: Axes, result: Result, fontsize: float) -> list[Any]:
    """Markers on the bifurcations, labels stacked in the empty lower right with leaders."""
    if "cycle_bifurcation_alpha0_deg" not in result:
        onset = result.attrs.get("onset_alpha0_deg")
        if onset is not None and np.isfinite(onset):
            ax.plot([onset], [0.0], "k^", markersize=5)
            ax.annotate(f"onset {onset:.2f}°", (onset, 0.0), textcoords="offset points",
                        xytext=(4, 6), fontsize=fontsize)
        return []
    alpha = np.asarray(result["cycle_bifurcation_alpha0_deg"], dtype=float)
    amplitude = np.asarray(result["cycle_bifurcation_amplitude_deg"], dtype=float)
    kind = np.asarray(result["cycle_bifurcation_kind"])
    texts = _bifurcation_texts(alpha, kind)
    order = np.argsort(alpha)
    for a, y, k in zip(alpha, amplitude, kind, strict=True):
        ax.plot([a], [y], "k^" if k == 0 else "ks", markersize=4, zorder=4)
    # the region below the branches right of the onset holds no curve: the
    # labels go there, highest α0 on top so that no two leaders cross
    onset_rank = [r for r in order if kind[r] == 0]
    others = [r for r in order[::-1] if kind[r] != 0]
    for rank in onset_rank:
        ax.annotate(texts[rank], (alpha[rank], amplitude[rank]), textcoords="offset points",
                    xytext=(6, 4), fontsize=fontsize, ha="left", va="bottom")
    for slot, rank in enumerate(others):
        ax.annotate(texts[rank], (alpha[rank], amplitude[rank]),
                    xytext=(0.78, 0.42 - 0.075 * slot), textcoords="axes fraction",
                    ha="left", va="center", fontsize=fontsize,
                    arrowprops={"arrowstyle": "-", "color": "0.4", "linewidth": 0.4,
                                "shrinkA": 1.0, "shrinkB": 2.0, "relpos": (0.0, 0.5)})
    return [Line2D([], [], color="k", marker="s", ls="none", ms=4,
                   label="bifurcation of the cycle")]


def _draw_amplitude_axis(top: Axes, bottom: Axes, result: Result, x_name: str,
                         options: FigureOptions) -> tuple[list[Any], list[Any]]:
    """The two panels over one swept axis; returns their legend handles."""
    x = np.asarray(result[x_name], dtype=float)
    status = np.asarray(result["status"])
    top.plot(x, result["amplitude_mts_deg"], "k-", linewidth=1.0, label="MTS, Eq. (50)")
    simulated = np.asarray(result["amplitude_simulated_deg"], dtype=float)
    if np.isfinite(simulated).any():
        mean = np.abs(np.asarray(result["roll_mean_simulated_deg"], dtype=float))
        ok = status == 0
        symmetric = ok & (mean <= 0.1 * np.maximum(simulated, 1e-9))
        top.plot(x[symmetric], simulated[symmetric], "o", color="#D55E00", markersize=2.8,
                 label="simulation, symmetric cycle", zorder=3)
        if (ok & ~symmetric).any():
            top.plot(x[ok & ~symmetric], simulated[ok & ~symmetric], "o", markersize=2.8,
                     markerfacecolor="none", color="#D55E00",
                     label="simulation, asymmetric cycle", zorder=3)
        drifting = status == 10
        if drifting.any():
            top.plot(x[drifting], simulated[drifting], "x", color="#D55E00", markersize=3,
                     label="simulation, not settled", zorder=3)
    diverged = status == 5
    if diverged.any():
        # a rug along the bottom edge: it marks the points without hiding any curve
        top.plot(x[diverged], np.full(diverged.sum(), 0.015), "|", color="0.45",
                 markersize=5, transform=top.get_xaxis_transform(),
                 label="simulation diverged from the initial condition")
    handles, _ = top.get_legend_handles_labels()
    if x_name == "alpha0_deg":
        branch_handles = _draw_branches(top, result)
        handles += _draw_bifurcations(top, result, options.style.small)
        if branch_handles:
            handles += branch_handles + [
                Line2D([], [], color="0.3", ls="-", lw=1.1, label="stable (solid)"),
                Line2D([], [], color="0.3", ls="--", lw=1.1, label="unstable (dashed)")]
    top.set_ylabel("roll amplitude [deg]")
    top.set_ylim(bottom=min(0.0, top.get_ylim()[0]))
    top.grid(True, linewidth=0.3)
    bottom.plot(x, result["roll_damping"], "k-", label=r"$\tilde\mu$")
    bottom.axhline(0.0, color="0.5", linewidth=0.5)
    bottom.set_xlabel(axis_label(result, x_name))
    bottom.set_ylabel(_DAMPING)
    twin = bottom.twinx()
    twin.plot(x, result["p1"], "k--", label=r"$\tilde p_1$, Eq. (34)")
    if "p1_normal_form" in result and np.isfinite(result["p1_normal_form"]).any():
        every = max(1, x.size // 20)
        twin.plot(x[::every], np.asarray(result["p1_normal_form"])[::every], "o",
                  color="#0072B2", markerfacecolor="none", markersize=3,
                  label=r"$\tilde p_1$ from the Hopf normal form")
    twin.set_ylabel(_CUBIC)
    bottom.grid(True, linewidth=0.3)
    for ax in (top, bottom, twin):
        set_scale(ax, options, x=x_name)
    lower = bottom.get_lines()[:1] + twin.get_lines()
    return handles, lower


@with_si_prefixes
def draw_amplitude(result: Result, options: FigureOptions) -> Figure:
    """Bifurcation diagram (top) and μ̃, p̃1 (bottom, paper Fig. 5) over the swept axis.

    Top: MTS amplitude √(−μ̃/2p̃1) (line), simulated amplitudes from the
    case's initial condition (markers; open: asymmetric cycles, crosses: not
    settled, grey rug: diverged), continued periodic orbits (stable solid,
    unstable dashed), onset and cycle bifurcations labelled.  Bottom: roll
    damping μ̃ and p̃1 on twin axes.  Legends sit below each panel, off the
    data.  Two or more axes: MTS amplitude as lines or a map
    (:func:`~stabmap.plots.common.draw_generic`).
    """
    result = apply_figure_slice(result, options)
    axes_names = list(result.axes)
    if len(axes_names) != 1:
        x_axis = "alpha0_deg" if "alpha0_deg" in axes_names else None
        return draw_generic(result, options, "amplitude_mts_deg",
                            _title(result, "Wing rock: MTS limit-cycle amplitude"),
                            x_axis=x_axis)
    x_name = axes_names[0]
    figure = Figure(figsize=(options.style.page_width, 1.05 * options.style.page_width),
                    layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True, height_ratios=(1.6, 1.0))
    handles, lower = _draw_amplitude_axis(top, bottom, result, x_name, options)
    top.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.04),
               ncol=2, frameon=False)
    bottom.legend(lower, [line.get_label() for line in lower], loc="upper center",
                  bbox_to_anchor=(0.5, -0.2), ncol=3, frameon=False)
    top.set_title("bifurcation diagram of the roll limit cycle" if x_name == "alpha0_deg"
                  else "roll limit-cycle amplitude")
    bottom.set_title("roll damping and cubic coefficient (paper Fig. 5)")
    figure.suptitle(_title(result, "Wing rock"))
    return figure


def plot_amplitude(result: Result, path: str | Path) -> None:
    """Draw :func:`draw_amplitude` into ``path``."""
    options = figure_options(result)
    with style_context(options):
        draw_amplitude(result, options).savefig(path, dpi=DPI)


_MAX_RESPONSES = 12  # columns of time histories; more points draw the amplitude instead


def _window(time: np.ndarray, frequency: float) -> np.ndarray:
    """The last few roll periods (at least 10 s, at most the whole record)."""
    period = 2.0 * np.pi / frequency if np.isfinite(frequency) and frequency > 0 else 5.0
    span = min(time[-1] - time[0], max(10.0, 4.0 * period))
    return time >= time[-1] - span


@with_si_prefixes
def draw_response(result: Result, options: FigureOptions) -> Figure:
    """Roll and pitch time histories per grid point: numerical and MTS.

    Per point (column): the whole roll history (numerical, thin black) inside
    the MTS amplitude envelope ±A1(t) (red dashed), then the last few roll
    periods of roll and pitch with the numerical solution solid and the MTS
    solution dashed on top of it, so both stay visible.  Works for any swept
    axis (α0, density, ...) and several axes (one column per combination, up
    to twelve; more draw the MTS amplitude as lines or a map).
    """
    result = apply_figure_slice(result, options)
    axes_names = list(result.axes)
    combinations = list(itertools.product(*[range(len(np.atleast_1d(result.data[a])))
                                            for a in axes_names]))
    if len(combinations) > _MAX_RESPONSES:
        return draw_generic(result, options, "amplitude_mts_deg",
                            _title(result, "Wing rock: MTS limit-cycle amplitude"))
    # "elapsed_time" since CF-1.10 files; "time" before
    time_name = "elapsed_time" if "elapsed_time" in result.data else "time"
    time = np.asarray(result[time_name], dtype=float)
    columns = len(combinations)
    per_row = min(columns, 4)
    blocks = int(np.ceil(columns / per_row))
    figure = Figure(figsize=(options.style.page_width,
                             blocks * 0.62 * options.style.page_width + 0.5),
                    layout="constrained")
    grid = figure.subplots(3 * blocks, per_row, squeeze=False)

    def series(name: str, combination: tuple[int, ...]) -> np.ndarray:
        values = np.asarray(result[name], dtype=float)
        # a stored result names its dims; a hand-built one has the contract's order
        dims = list(result.dims.get(name, (*axes_names, time_name)))
        order = [dims.index(a) for a in axes_names] + [dims.index(time_name)]
        return np.transpose(values, order)[combination]

    for column, combination in enumerate(combinations):
        block, place = divmod(column, per_row)
        whole, roll, pitch = (grid[3 * block + row, place] for row in range(3))
        numerical = series("roll_deg", combination)
        analytic = series("roll_mts_deg", combination)
        whole.plot(time, numerical, color="0.45", linewidth=0.3)
        if "roll_amplitude_mts_deg" in result:
            envelope = series("roll_amplitude_mts_deg", combination)
            whole.plot(time, envelope, color="#D55E00", ls=":", lw=1.2)
            whole.plot(time, -envelope, color="#D55E00", ls=":", lw=1.2)
        frequency = float(np.asarray(result["natural_roll_frequency"], dtype=float)[
            combination]) if "natural_roll_frequency" in result else np.nan
        near_end = _window(time, frequency)
        roll.plot(time[near_end], numerical[near_end], color="k", lw=1.4)
        roll.plot(time[near_end], analytic[near_end], color="#D55E00", ls="--", lw=0.8)
        pitch.plot(time[near_end], series("pitch_deg", combination)[near_end], color="k",
                   lw=1.4)
        pitch.plot(time[near_end], series("pitch_mts_deg", combination)[near_end],
                   color="#D55E00", ls="--", lw=0.8)
        whole.set_title(", ".join(parameter_text(a, np.atleast_1d(result.data[a])[i], result)
                                  for a, i in zip(axes_names, combination, strict=True)))
        for ax in (whole, roll, pitch):
            ax.grid(True, linewidth=0.3)
        whole.set_xlabel("time [s]")
        pitch.set_xlabel("time [s]")
        if place == 0:
            whole.set_ylabel(r"roll $\phi$ [deg]")
            roll.set_ylabel(r"roll $\phi$ [deg]" + "\n(last periods)")
            pitch.set_ylabel(r"pitch $\theta$ [deg]" + "\n(last periods)")
    for index in range(columns, blocks * per_row):
        block, place = divmod(index, per_row)
        for row in range(3):
            grid[3 * block + row, place].set_visible(False)
    handles = [Line2D([], [], color="k", lw=1.4, label="numerical integration"),
               Line2D([], [], color="#D55E00", ls="--", lw=0.8, label="MTS solution"),
               Line2D([], [], color="#D55E00", ls=":", lw=1.2,
                      label=r"MTS envelope $\pm A_1(t)$ (top row)")]
    if "roll_amplitude_mts_deg" not in result:
        handles = handles[:2]
    figure.legend(handles=handles, loc="outside lower center", ncol=3, frameon=False)
    figure.suptitle(_title(result, "Wing-rock response from the initial condition"))
    return figure


def plot_response(result: Result, path: str | Path) -> None:
    """Draw :func:`draw_response` into ``path``."""
    options = figure_options(result)
    with style_context(options):
        draw_response(result, options).savefig(path, dpi=DPI)


"""Diagrams of the beam-thrust model: frequency-thrust curves, critical thrust.

Both functions read a stored :class:`~stabmap.result.Result` and recompute no
physics (Beal 1965, Figs. 2, 3, 4, 6 style).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

from stabmap.plots import save_figure
from stabmap.result import Result

_LABELS = {
    "modes": "N",
    "control_gain": r"$K_\theta$",
    "sensor_station": r"$\xi_G$",
    "thrust": r"$\bar T_0 = T_0 l^2/EI$",
}
# |Im ω̄²| above this fraction of max(1, |ω̄²|) is a coalesced (complex) root,
# the same threshold the model uses to classify stability
_IMAG_FRACTION = 1e-9


def _label(name: str, value: float) -> str:
    symbol = _LABELS.get(name, name)
    return f"{symbol} = {int(value)}" if name == "modes" else f"{symbol} = {value:g}"


def _frequency_curves(real: np.ndarray, imag: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ω̄ where ω̄² is real positive, Re √ω̄² where complex; coalescence markers."""
    omega_sq = real + 1j * imag
    complex_ = np.abs(imag) > _IMAG_FRACTION * np.maximum(1.0, np.abs(omega_sq))
    with np.errstate(invalid="ignore"):
        real_frequency = np.where(~complex_ & (real > 0), np.sqrt(np.abs(real)), np.nan)
    coalesced_frequency = np.where(complex_, np.sqrt(omega_sq).real, np.nan)
    return real_frequency, coalesced_frequency, complex_


def plot_constant(result: Result, path: str | Path | None) -> Figure:
    """Frequency ω̄ = ω/ω1 against thrust T̄0 for each curve family.

    Solid: real frequencies; dotted: oscillation frequency Re √ω̄² of a
    coalesced (complex) pair; circles: coalescence points; dash-dot vertical
    lines: located critical thrust of each family; grey dashed: Euler load π².
    Panels by the slowest non-thrust axis when there are two, colours by the
    other one.  The rigid-body curve ω̄ ≡ 0 is left out, as in the paper.
    """
    if "thrust" not in result.dims.get("omega_sq_real", ()):
        raise ValueError("plot_constant: the result has no thrust axis to plot against")
    thrust = np.asarray(result.data["thrust"], dtype=float)
    dims = result.dims["omega_sq_real"]
    # the variable's own dims give the sweep order (slowest first)
    others = [name for name in dims if name not in ("thrust", "mode")]
    order = others + ["thrust"]
    permutation = [dims.index(name) for name in order] + [dims.index("mode")]
    real = np.transpose(result.data["omega_sq_real"], permutation)
    imag = np.transpose(result.data["omega_sq_imag"], permutation)
    critical = result.data.get("critical_thrust")
    if critical is not None:
        critical = np.transpose(critical, [result.dims["critical_thrust"].index(n)
                                           for n in others])

    panel_axis = others[0] if len(others) >= 2 else None
    panel_values = result.data[panel_axis] if panel_axis else [None]
    # a bare Figure (Agg canvas on save): no pyplot state, no global changes
    figure = Figure(figsize=(5.5 * len(panel_values), 4.5))
    axes = figure.subplots(1, len(panel_values), squeeze=False, sharey=True)
    colours = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
    y_top = 0.0
    for p, panel_value in enumerate(panel_values):
        ax = axes[0, p]
        families = list(itertools.product(*[range(len(result.data[n])) for n in others]))
        families = [f for f in families if panel_axis is None or f[0] == p]
        labelled: list[float] = []
        for c, family in enumerate(families):
            colour = colours[c % len(colours)]
            re, im = real[family], imag[family]
            frequency, coalesced, complex_ = _frequency_curves(re, im)
            label_parts = [_label(n, result.data[n][i]) for n, i in zip(others, family,
                                                                          strict=True)
                           if n != panel_axis]
            label = ", ".join(label_parts) or None
            for mode in range(re.shape[-1]):
                if np.all(np.nan_to_num(re[:, mode], nan=0.0) == 0.0):
                    continue  # rigid-body curve (or padding)
                ax.plot(thrust, frequency[:, mode], color=colour, lw=1.3, label=label)
                label = None
                ax.plot(thrust, coalesced[:, mode], color=colour, lw=0.9, ls=":")
                born = np.nonzero(complex_[1:, mode] & ~complex_[:-1, mode])[0] + 1
                ax.plot(thrust[born], coalesced[born, mode], "o", color=colour, ms=4,
                        mfc="none")
            if critical is not None and np.isfinite(critical[family]):
                value = float(critical[family])
                ax.axvline(value, color=colour, ls="-.", lw=0.8)
                # one label per cluster of nearly equal values (N = 3, 4, 5 ...)
                if all(abs(value - other) > 0.01 * (thrust[-1] - thrust[0])
                       for other in labelled):
                    ax.annotate(f"{value:.2f}", (value, 0.0), textcoords="offset points",
                                xytext=(2, 4), color=colour, fontsize=7, rotation=90)
                    labelled.append(value)
            # y range: up to the start of the highest curve that ever coalesces
            # (slots ascend at the first thrust), at least the two lowest curves
            start = np.where(np.isfinite(frequency[0]), frequency[0], 0.0)
            coalescing = np.nonzero(complex_.any(axis=0))[0]
            highest = max(coalescing.max() if coalescing.size else 0, 2)
            y_top = max(y_top, 1.15 * float(np.max(start[: highest + 1], initial=0.0)),
                        1.15 * float(np.nanmax(coalesced, initial=0.0)))
        euler = float(result.attrs.get("euler_load", np.pi**2))
        if thrust[0] <= euler <= thrust[-1]:
            ax.axvline(euler, color="0.5", ls="--", lw=0.8)
            ax.annotate(r"Euler $\pi^2$", (euler, 0.0), textcoords="offset points",
                        xytext=(-10, 4), color="0.4", fontsize=7, rotation=90)
        ax.set_xlabel(_LABELS["thrust"])
        ax.set_xlim(thrust[0], thrust[-1])
        ax.grid(alpha=0.3)
        if panel_axis:
            ax.set_title(_label(panel_axis, panel_value))
        if any(line.get_label()[:1] != "_" for line in ax.get_lines()):
            ax.legend(fontsize=8, loc="best")
    axes[0, 0].set_ylabel(r"$\bar\omega = \omega/\omega_1$")
    axes[0, 0].set_ylim(0.0, y_top if y_top > 0 else None)
    fixed = ", ".join(_label(k, v) for k, v in result.parameters.items()
                      if k in ("modes", "control_gain", "sensor_station"))
    if result.parameters.get("basis", "free-free") != "free-free":
        fixed += (", " if fixed else "") + f"basis {result.parameters['basis']}"
    figure.suptitle(f"{result.attrs.get('name', 'beam-thrust')}: frequency vs thrust"
                    + (f" ({fixed})" if fixed else ""), fontsize=10)
    figure.tight_layout()
    return save_figure(figure, path, dpi=120)


_MARKERS = {0: "x", 1: "o", 2: "s"}
_MECHANISMS = {0: "none found", 1: "coalescence", 2: "frequency through zero"}


def plot_critical(result: Result, path: str | Path | None) -> Figure:
    """Critical thrust against the last sweep axis (typically N), one line per
    value of the other axes; marker shape gives the mechanism; grey lines give
    the Euler load π² and Silverberg's N → ∞ limit for the controlled beam."""
    dims = result.dims["critical_thrust"]
    axes_names = list(dims)  # sweep order, slowest first
    x_name = "modes" if "modes" in axes_names else axes_names[-1]
    others = [n for n in axes_names if n != x_name]
    permutation = [dims.index(n) for n in others + [x_name]]
    critical = np.transpose(result.data["critical_thrust"], permutation)
    mechanism = np.transpose(result.data["mechanism"], permutation)
    x = np.asarray(result.data[x_name], dtype=float)
    figure = Figure(figsize=(6.5, 4.5))
    ax = figure.subplots()
    colours = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
    families = list(itertools.product(*[range(len(result.data[n])) for n in others]))
    for c, family in enumerate(families):
        colour = colours[c % len(colours)]
        label = ", ".join(_label(n, result.data[n][i]) for n, i in zip(others, family,
                                                                       strict=True))
        ax.plot(x, critical[family], color=colour, lw=1.0, label=label or None)
        for code, marker in _MARKERS.items():
            pick = mechanism[family] == code
            if pick.any():
                ax.plot(x[pick], critical[family][pick], marker, color=colour, ms=5,
                        mfc="none" if code == 1 else colour, ls="none")
    for code, marker in _MARKERS.items():
        if (mechanism == code).any():
            ax.plot([], [], marker, color="k", mfc="none" if code == 1 else "k", ls="none",
                    label=_MECHANISMS[code])
    for key, text in (("euler_load", r"Euler $\pi^2$"),
                      ("silverberg_limit", "Silverberg limit")):
        if key in result.attrs:
            ax.axhline(float(result.attrs[key]), color="0.5", ls="--", lw=0.8)
            ax.annotate(f"{text} {float(result.attrs[key]):.2f}",
                        (x[0], float(result.attrs[key])), textcoords="offset points",
                        xytext=(2, 3), color="0.4", fontsize=7)
    ax.set_xlabel(_LABELS.get(x_name, x_name))
    ax.set_ylabel(r"critical thrust $\bar T_{cr}$")
    ax.set_yscale("log" if np.nanmax(critical, initial=1.0) > 4 * np.nanmin(
        critical, initial=1.0) else "linear")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"{result.attrs.get('name', 'beam-thrust')}: critical thrust", fontsize=10)
    figure.tight_layout()
    return save_figure(figure, path, dpi=120)

"""Stability chart of the ``beam-thrust`` ``pulsating`` analysis (Beal Figs. 7-9).

Reads a stored :class:`stabmap.result.Result`; recomputes nothing.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from stabmap.plots import save_figure
from stabmap.result import Result

_AXIS_LABELS = {
    "thrust": r"thrust $\bar T_0 = T_0 l^2/EI$",
    "thrust_ratio": r"thrust ratio $\gamma = T_1/T_0$",
    "forcing_frequency": r"forcing frequency $\bar\Omega = \Omega/\omega_1$",
}


def locus_mathtext(label: str) -> str:
    """``2*omega(1)`` -> ``$2\\omega_{(1)}$``, ``2*omega_L`` -> ``$2\\omega_L$``."""
    text = label.replace("*", "")
    text = re.sub(r"omega\((\w+)\)", r"\\omega_{(\1)}", text)
    text = text.replace("omega_L", r"\omega_L")
    return f"${text}$"


def _as_text(value: object) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def plot_pulsating(result: Result, path: str | Path | None) -> Figure:
    """Draw the chart: slow axis (thrust) against Ω̄, regions from located edges.

    Unstable intervals (``unstable_lo``/``unstable_hi``) are filled black per
    row, so that regions narrower than the grid step still show as solid
    curves; the growth rate of unstable grid points is shaded underneath;
    every Mettler locus is dashed and labelled, resonance loci dotted, and
    the Part-I critical thrust marked.
    """
    data = result.data
    x = np.asarray(data["forcing_frequency"], dtype=float)
    # the grid variables' own dims give the axis order
    grid_dims = tuple(result.dims.get("growth_rate", result.axes))
    slow_name = next((name for name in grid_dims if name != "forcing_frequency"),
                     "forcing_frequency")
    # a bare Figure (no pyplot): no backend or global state is touched
    figure = Figure(figsize=(8.0, 6.0), layout="constrained")
    axes = figure.add_subplot()
    if slow_name == "forcing_frequency" or slow_name not in data:
        axes.plot(x, np.asarray(data["growth_rate"], dtype=float).ravel())
        axes.set_xlabel(_AXIS_LABELS["forcing_frequency"])
        axes.set_ylabel("growth rate per unit tau")
        return save_figure(figure, path, dpi=130)
    y = np.asarray(data[slow_name], dtype=float)
    growth = np.asarray(data["growth_rate"], dtype=float)
    stable = np.asarray(data["stable"])
    if grid_dims[0] == "forcing_frequency":
        growth, stable = growth.T, stable.T
    shaded = np.where((stable == 0) & (growth > 0), growth, np.nan)
    if np.isfinite(shaded).any():
        mesh = axes.pcolormesh(x, y, shaded, shading="nearest", cmap="Oranges",
                               norm=LogNorm(vmin=max(np.nanmin(shaded), 1e-6),
                                            vmax=np.nanmax(shaded)), alpha=0.8)
        figure.colorbar(mesh, ax=axes, label=r"growth rate $\max\ln|\rho|/T$ per unit $\tau$")

    if "unstable_lo" in data:
        lower = np.asarray(data["unstable_lo"], dtype=float)
        upper = np.asarray(data["unstable_hi"], dtype=float)
        spacing = np.gradient(y) if y.size > 1 else np.ones(1)
        for row in range(lower.shape[0]):
            finite = np.isfinite(lower[row]) & np.isfinite(upper[row])
            bars = [(lo, hi - lo) for lo, hi in zip(lower[row][finite], upper[row][finite],
                                                    strict=True)]
            if bars:
                axes.broken_barh(bars, (y[row] - 0.5 * spacing[row], spacing[row]),
                                 facecolors="black", edgecolors="black", linewidth=0.6)

    labels = _as_text(result.attrs.get("locus_labels", "")).split(";")
    kinds = [int(k) for k in _as_text(result.attrs.get("locus_kinds", "")).split(";") if k]
    if "locus_frequency" in data and labels != [""]:
        loci = np.asarray(data["locus_frequency"], dtype=float)
        for index, label in enumerate(labels):
            curve = loci[:, index]
            visible = np.isfinite(curve) & (curve >= x[0]) & (curve <= x[-1])
            if not visible.any():
                continue
            resonance = index < len(kinds) and kinds[index] == 0
            axes.plot(curve, y, linestyle=":" if resonance else "--", color="tab:blue",
                      linewidth=0.8)
            # labels along the bottom edge, where the loci are farthest apart
            # and clear of the title
            first = np.nonzero(visible)[0][0]
            axes.annotate(locus_mathtext(label), (curve[first], y[first]), xytext=(2, 4),
                          textcoords="offset points", fontsize=7, color="tab:blue",
                          rotation=90, va="bottom")

    critical = result.attrs.get("critical_thrust")
    if slow_name == "thrust" and critical is not None and np.isfinite(float(critical)):
        axes.axhline(float(critical), color="tab:red", linewidth=1.0)
        axes.annotate(rf"critical thrust (Part I) $\bar T_0 = {float(critical):.2f}$",
                      (x[-1], float(critical)), xytext=(-3, 3), textcoords="offset points",
                      ha="right", va="bottom", fontsize=8, color="tab:red",
                      bbox={"facecolor": "white", "edgecolor": "none", "pad": 1.0})
    axes.set_xlim(x[0], x[-1])
    # the rows' bars extend half a row spacing either side
    half_row = 0.5 * (y[1] - y[0]) if y.size > 1 else 0.0
    low, high = y[0] - half_row, y[-1] + half_row
    if slow_name == "thrust" and critical is not None and np.isfinite(float(critical)):
        high = max(high, float(critical) * 1.05)  # room for the label
    axes.set_ylim(low, high)
    axes.set_xlabel(_AXIS_LABELS["forcing_frequency"])
    axes.set_ylabel(_AXIS_LABELS.get(slow_name, slow_name))
    parameters = result.parameters
    title = "Stability under pulsating thrust"
    details = [f"{name}={parameters[name]}" for name in
               ("modes", "thrust_ratio", "control_gain", "sensor_station",
                "longitudinal_frequency") if name in parameters]
    if parameters.get("basis", "free-free") != "free-free":
        details.append(f"basis={parameters['basis']}")
    axes.set_title(title + ("\n" + ", ".join(details) if details else ""), fontsize=9)
    return save_figure(figure, path, dpi=130)

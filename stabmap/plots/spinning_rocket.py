"""P-U stability chart of the spinning elastic rocket (Tomita Figs. 4-10).

Reads a stored ``spinning-rocket``/``boundary`` result; computes no physics
(the overlays were computed by the analysis's finalize and stored).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from stabmap.plots import save_figure
from stabmap.result import Result

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# overlay variable -> (label, line style); x/y picked from its dimension
_OVERLAYS: dict[str, tuple[str, Any]] = {
    "overlay_divergence_eq29": ("Eq. (29) divergence, P = 0", ":"),
    "overlay_rigid_eq40": ("Eq. (40) rigid flutter (printed)", "--"),
    "overlay_rigid_corrected": ("rigid flutter, Eq. (37) re-derived", "-."),
    "overlay_low_speed_eq52": ("Eq. (52) low speed", (0, (1, 3))),
    "overlay_small_spin_eq69": ("Eq. (69) small spin, A", (0, (5, 2, 1, 2))),
    "overlay_small_spin_eq70": ("Eq. (70) small spin, B", (0, (3, 1, 1, 1))),
    "overlay_empirical_eq84": ("Eq. (84) empirical", "--"),
    "overlay_empirical_eq85": ("Eq. (85) empirical", (0, (2, 2))),
    "overlay_whirl_eq54": ("Eq. (54) whirl", "-."),
}
_TYPE_COLOURS = ("#ffffff", "#f4a582", "#92c5de", "#c2a5cf")
_TYPE_NAMES = ("stable", "divergence", "flutter", "whirl")


def _panel(axis: Any, result: Result, speed_scale: float, spin_scale: float, title: str) -> None:
    from matplotlib.colors import BoundaryNorm, ListedColormap

    speed = np.asarray(result.data["speed"]) / speed_scale
    spin = np.asarray(result.data["spin"]) / spin_scale
    kind = np.asarray(result.data["instability_mechanism"], dtype=float)
    dims = tuple(result.dims["instability_mechanism"])
    if dims.index("spin") > dims.index("speed"):
        kind = kind.T  # to (spin, speed)
    kind = np.where(kind < 0, np.nan, kind)
    colours = ListedColormap(_TYPE_COLOURS)
    axis.pcolormesh(speed, spin, kind, cmap=colours,
                    norm=BoundaryNorm(np.arange(-0.5, 4.5), 4), shading="nearest")
    if "unstable_lo" in result.data and result.dims["unstable_lo"][0] == "spin":
        for name, marker in (("unstable_lo", "k."), ("unstable_hi", "k.")):
            edges = np.asarray(result.data[name])
            rows = np.broadcast_to(spin[:, None], edges.shape)
            inside = np.isfinite(edges) & (edges > speed.min() * speed_scale) & (
                edges < speed.max() * speed_scale)
            axis.plot(edges[inside] / speed_scale, rows[inside], marker, markersize=2,
                      label="exact edge" if name == "unstable_lo" else None)
    for name, (label, style) in _OVERLAYS.items():
        if name not in result.data:
            continue
        values = np.asarray(result.data[name], dtype=float)
        if not np.isfinite(values).any():
            continue
        if result.dims[name] == ("overlay_spin",):
            x = values / speed_scale
            y = np.asarray(result.data["overlay_spin"]) / spin_scale
        else:
            x = np.asarray(result.data["overlay_speed"]) / speed_scale
            y = values / spin_scale
        axis.plot(x, y, linestyle=style, linewidth=1.2, label=label)
    axis.set_xlim(speed.min(), speed.max())
    axis.set_ylim(spin.min(), spin.max())
    axis.set_title(title, fontsize=9)


def plot_boundary(result: Result, path: str | Path | None) -> Figure:
    """Draw the P-U chart: raw (P/omega_B, U/(omega_B l)) and normalised axes.

    Parameters
    ----------
    result
        A ``spinning-rocket``/``boundary`` result with ``spin`` and ``speed``
        sweep axes.
    path
        PNG file to write.
    """
    # a bare Figure (Agg canvas) touches no pyplot state or global style
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    if set(result.dims["instability_mechanism"]) != {"spin", "speed"}:
        return _plot_generic(result, path)
    speed_scale = float(result.attrs.get("speed_scale_UcrP0", np.nan))
    spin_scale = float(result.attrs.get("spin_scale_PcrU0", 1.0))
    panels = 2 if np.isfinite(speed_scale) and speed_scale > 0 else 1
    figure = Figure(figsize=(6.0 * panels, 5.0))
    axes = figure.subplots(1, panels, squeeze=False)
    _panel(axes[0, 0], result, 1.0, 1.0, "raw")
    axes[0, 0].set_xlabel("speed U/(ω_B l)")
    axes[0, 0].set_ylabel("spin P/ω_B")
    if panels == 2:
        _panel(axes[0, 1], result, speed_scale, spin_scale,
               f"normalised: U0 = {speed_scale:.4g} (exact P = 0), P0 = ω_B (Eq. 47)")
        axes[0, 1].set_xlabel("U / U_cr,P=0")
        axes[0, 1].set_ylabel("P / P_cr,U=0")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles += [Patch(facecolor=c, edgecolor="0.5") for c in _TYPE_COLOURS[1:]]
    labels += list(_TYPE_NAMES[1:])
    figure.legend(handles, labels, loc="lower center", ncol=4, fontsize=7, frameon=False)
    name = result.attrs.get("case_name", "")
    equations = result.attrs.get("equations", "tomita-printed")
    figure.suptitle(f"spinning rocket (Tomita) {name}, equations: {equations}".strip(),
                    fontsize=10)
    figure.tight_layout(rect=(0, 0.14, 1, 0.95))
    return save_figure(figure, path, dpi=120)


def _plot_generic(result: Result, path: str | Path | None) -> Figure:
    """Sweeps other than exactly (spin, speed): growth rate or type map.

    One axis: growth rate against it.  More: the type map over the last two
    axes, at the first value of the others (named in the title).
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure

    dims = tuple(result.dims["growth_rate"])
    figure = Figure(figsize=(6.5, 4.5))
    axis = figure.subplots()
    first = {name: 0 for name in dims[:-2]} if len(dims) > 1 else {}
    index = tuple(0 for _ in first)
    if len(dims) == 1:
        x = np.asarray(result.data[dims[0]])
        axis.plot(x, np.asarray(result.data["growth_rate"]), "k-", linewidth=1)
        axis.axhline(0.0, color="0.6", linewidth=0.8)
        axis.set_xlabel(dims[0])
        axis.set_ylabel("growth rate per unit ω_B t")
    else:
        y_name, x_name = dims[-2], dims[-1]
        kind = np.asarray(result.data["instability_mechanism"], dtype=float)[index]
        kind = np.where(kind < 0, np.nan, kind)
        axis.pcolormesh(np.asarray(result.data[x_name]), np.asarray(result.data[y_name]),
                        kind, cmap=ListedColormap(_TYPE_COLOURS),
                        norm=BoundaryNorm(np.arange(-0.5, 4.5), 4), shading="nearest")
        axis.set_xlabel(x_name)
        axis.set_ylabel(y_name)
    where = ", ".join(f"{name} = {np.asarray(result.data[name])[0]:.4g}" for name in first)
    axis.set_title(f"spinning rocket {where}".strip(), fontsize=9)
    figure.tight_layout()
    return save_figure(figure, path, dpi=120)

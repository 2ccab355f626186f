"""Every model x analysis draws a figure for one-, two- and three-axis sweeps.

Small grids and fast solver settings; each result goes through the HDF5
file (as `stabmap plot` reads it).  The checks are on the drawn artists and
their text, never on pixels: a figure is drawn, the expected artists exist,
axis labels are words (no code names, no literal underscores), text is at
least 7 pt at the printed size, log sweeps get log axes.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.collections import Collection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from stabmap.case import load_case_text  # noqa: E402
from stabmap.errors import CaseError  # noqa: E402
from stabmap.plots import draw, get_plotter  # noqa: E402
from stabmap.plots.beam_thrust_pulsating import locus_mathtext  # noqa: E402
from stabmap.plots.common import (  # noqa: E402
    STYLES,
    _spread,
    axis_label,
    figure_options,
    is_geometric,
    si_value_text,
    units_text,
)
from stabmap.result import Result  # noqa: E402
from stabmap.store import read_result, write_result  # noqa: E402
from stabmap.sweep.engine import Engine  # noqa: E402

_FAST_WING_ROCK = "solver: {simulate: false, continuation: {enabled: false}}\n"
_FAST_RESPONSE = "solver: {duration: 4.0, samples: 81}\n"
_FAST_FLOQUET = "solver: {method: floquet, search_iterations: 8}\n"

# id -> case text.  Every (model, analysis), 1-3 axes, several parameters,
# including the sweeps that crashed or drew wrongly (issue 15).
CASES: dict[str, str] = {
    "constant-thrust": "model: beam-thrust\nanalysis: constant\nparameters: {modes: 3}\n"
    "sweep:\n  thrust: {start: 0.0, stop: 130.0, num: 27}\n",
    "constant-control_gain": "model: beam-thrust\nanalysis: constant\n"
    "parameters: {modes: 3, thrust: 10.0}\nsweep:\n"
    "  control_gain: {start: 0.0, stop: 2.0, num: 5}\n",
    "constant-modes-thrust": "model: beam-thrust\nanalysis: constant\n"
    "sweep:\n  modes: {values: [2, 3]}\n  thrust: {start: 0.0, stop: 130.0, num: 27}\n",
    "constant-station-gain": "model: beam-thrust\nanalysis: constant\nparameters: {modes: 2}\n"
    "sweep:\n  sensor_station: {values: [0.2, 0.5, 0.8]}\n  control_gain: {values: [0.0, 1.0]}\n",
    "constant-station-gain-thrust": "model: beam-thrust\nanalysis: constant\n"
    "parameters: {modes: 2}\nsweep:\n  sensor_station: {values: [0.0, 0.5, 0.8]}\n"
    "  control_gain: {values: [0.5, 1.0]}\n  thrust: {start: 0.0, stop: 30.0, num: 31}\n",
    "critical-modes": "model: beam-thrust\nanalysis: critical\n"
    "sweep:\n  modes: {values: [1, 2, 3]}\n",
    "critical-gain-modes": "model: beam-thrust\nanalysis: critical\n"
    "sweep:\n  control_gain: {values: [0.0, 1.0]}\n  modes: {values: [2, 3, 4]}\n",
    "critical-station-gain-modes": "model: beam-thrust\nanalysis: critical\n"
    "sweep:\n  sensor_station: {values: [0.2, 0.5]}\n  control_gain: {values: [0.0, 1.0]}\n"
    "  modes: {values: [2, 3]}\n",
    "pulsating-forcing_frequency": "model: beam-thrust\nanalysis: pulsating\n"
    "parameters: {modes: 2, thrust: 10.0}\nsweep:\n"
    "  forcing_frequency: {start: 0.5, stop: 6.0, num: 12}\n" + _FAST_FLOQUET,
    "pulsating-longitudinal_frequency": "model: beam-thrust\nanalysis: pulsating\n"
    "parameters: {modes: 2, thrust: 10.0}\nsweep:\n"
    "  longitudinal_frequency: {values: [4.0, 8.0, 16.0]}\n" + _FAST_FLOQUET,
    "pulsating-thrust-forcing": "model: beam-thrust\nanalysis: pulsating\n"
    "parameters: {modes: 2, control_gain: 1.0, thrust_ratio: 0.3}\nsweep:\n"
    "  thrust: {start: 4.0, stop: 22.0, num: 4}\n"
    "  forcing_frequency: {start: 1.0, stop: 6.0, num: 16}\n" + _FAST_FLOQUET,
    "pulsating-station-forcing": "model: beam-thrust\nanalysis: pulsating\n"
    "parameters: {modes: 2, thrust: 10.0, thrust_ratio: 0.3}\nsweep:\n"
    "  sensor_station: {values: [0.2, 0.5, 0.8]}\n"
    "  forcing_frequency: {start: 1.0, stop: 6.0, num: 12}\n" + _FAST_FLOQUET,
    "pulsating-ratio-thrust": "model: beam-thrust\nanalysis: pulsating\n"
    "parameters: {modes: 2, forcing_frequency: 2.0}\nsweep:\n"
    "  thrust_ratio: {values: [0.1, 0.3]}\n  thrust: {values: [4.0, 12.0, 20.0]}\n"
    + _FAST_FLOQUET,
    "pulsating-ratio-thrust-forcing": "model: beam-thrust\nanalysis: pulsating\n"
    "parameters: {modes: 2, control_gain: 1.0}\nsweep:\n  thrust_ratio: {values: [0.3, 0.5]}\n"
    "  thrust: {start: 4.0, stop: 22.0, num: 4}\n"
    "  forcing_frequency: {start: 1.0, stop: 6.0, num: 16}\n" + _FAST_FLOQUET,
    "amplitude-alpha0": "model: wing-rock\nanalysis: amplitude\n"
    "parameters: {aero: appendix-b-uniform}\nsweep:\n"
    "  alpha0_deg: {values: [24.0, 28.0, 32.0]}\n" + _FAST_WING_ROCK,
    "amplitude-airspeed": "model: wing-rock\nanalysis: amplitude\n"
    "parameters: {aero: appendix-b-uniform, alpha0_deg: 30.0}\nsweep:\n"
    "  airspeed: {values: [80.0, 100.0, 120.0]}\n" + _FAST_WING_ROCK,
    "amplitude-airspeed-alpha0": "model: wing-rock\nanalysis: amplitude\n"
    "parameters: {aero: appendix-b-uniform}\nsweep:\n  airspeed: {values: [80.0, 120.0]}\n"
    "  alpha0_deg: {values: [24.0, 30.0, 36.0]}\n" + _FAST_WING_ROCK,
    "amplitude-density-airspeed-alpha0": "model: wing-rock\nanalysis: amplitude\n"
    "parameters: {aero: appendix-b-uniform}\nsweep:\n  density: {values: [1.0, 1.225]}\n"
    "  airspeed: {values: [80.0, 120.0]}\n  alpha0_deg: {values: [26.0, 30.0]}\n"
    + _FAST_WING_ROCK,
    "response-alpha0": "model: wing-rock\nanalysis: response\n"
    "parameters: {aero: appendix-b-uniform}\nsweep:\n  alpha0_deg: {values: [27.2, 30.0]}\n"
    + _FAST_RESPONSE,
    "response-density": "model: wing-rock\nanalysis: response\n"
    "parameters: {aero: appendix-b-uniform, alpha0_deg: 30.0}\nsweep:\n"
    "  density: {values: [1.0, 1.225]}\n" + _FAST_RESPONSE,
    "response-airspeed-alpha0": "model: wing-rock\nanalysis: response\n"
    "parameters: {aero: appendix-b-uniform}\nsweep:\n  airspeed: {values: [80.0, 120.0]}\n"
    "  alpha0_deg: {values: [28.0, 32.0]}\n" + _FAST_RESPONSE,
    "response-three": "model: wing-rock\nanalysis: response\n"
    "parameters: {aero: appendix-b-uniform}\nsweep:\n  density: {values: [1.0, 1.225]}\n"
    "  airspeed: {values: [80.0, 120.0]}\n  alpha0_deg: {values: [30.0]}\n" + _FAST_RESPONSE,
    "boundary-mu-log": "model: spinning-rocket\nanalysis: boundary\nparameters: {speed: 2.0}\n"
    "sweep:\n  mu: {start: 1.0e-4, stop: 1.0e-2, num: 9, spacing: log}\n",
    "boundary-spin-speed": "model: spinning-rocket\nanalysis: boundary\n"
    "sweep:\n  spin: {start: 0.0, stop: 1.5, num: 6}\n  speed: {start: 0.0, stop: 4.0, num: 9}\n",
    "boundary-mu-speed": "model: spinning-rocket\nanalysis: boundary\n"
    "sweep:\n  mu: {start: 1.0e-4, stop: 1.0e-2, num: 4, spacing: log}\n"
    "  speed: {start: 0.0, stop: 4.0, num: 9}\n",
    "boundary-mu-spin-speed": "model: spinning-rocket\nanalysis: boundary\n"
    "sweep:\n  mu: {start: 1.0e-4, stop: 1.0e-2, num: 3, spacing: log}\n"
    "  spin: {start: 0.0, stop: 1.5, num: 6}\n  speed: {start: 0.0, stop: 4.0, num: 7}\n",
    "boundary-huge-values": "model: spinning-rocket\nanalysis: boundary\n"
    "sweep:\n  CL_sum: {values: [-1.0e308, 0.0, 1.0e308]}\n  speed: {values: [0.0, 1.0, 2.0]}\n",
    "boundary-huge-values-1d": "model: spinning-rocket\nanalysis: boundary\n"
    "sweep:\n  magnus_force: {values: [-1.0e308, 0.0, 1.0e308]}\n",
}

# words a label or title must never carry: case/file names, code identifiers
_CODE = re.compile(r"\b[A-Za-z]+_[A-Za-z0-9_]+\b")


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Result]:
    """Each case run once (serially), written to HDF5 and read back."""
    return {}


def _result(results: dict[str, Result], name: str, text: str, root: Path) -> Result:
    if name not in results:
        case = load_case_text(text, f"{name}.yaml", working=root)
        swept = Engine(case, jobs=1).run(root / f"{name}.scratch.h5")
        path = root / f"{name}.h5"
        write_result(swept, path)
        results[name] = read_result(path)
    return results[name]


def _without_mathtext(text: str) -> str:
    return re.sub(r"\$[^$]*\$", "", text)


def _texts(figure: Figure) -> list[Text]:
    return [t for t in figure.findobj(Text) if t.get_visible() and t.get_text().strip()]


def _assert_words(text: str, where: str) -> None:
    plain = _without_mathtext(text)
    assert "_" not in plain, f"{where}: literal underscore in {text!r}"
    assert not _CODE.search(plain), f"{where}: code name in {text!r}"


@pytest.mark.parametrize("name", list(CASES))
def test_every_sweep_draws_a_labelled_figure(name: str, results: dict[str, Result],
                                             tmp_path_factory: pytest.TempPathFactory) -> None:
    root = tmp_path_factory.getbasetemp() / "plots"
    root.mkdir(exist_ok=True)
    result = _result(results, name, CASES[name], root)
    figure = draw(result)
    axes = [ax for ax in figure.axes if ax.get_visible()]
    assert axes, "no axes drawn"
    drawn = [ax for ax in axes if ax.get_lines() or any(
        isinstance(c, Collection) for c in ax.collections)]
    assert drawn, "no lines or maps drawn"
    for ax in drawn:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label:
                _assert_words(label, f"{name} axis label")
    assert any(ax.get_xlabel() for ax in drawn), "no x label"
    assert any(ax.get_ylabel() for ax in drawn), "no y label"
    for text in _texts(figure):
        _assert_words(text.get_text(), f"{name} text")
        # readable in print: 7 pt at the printed (paper) size
        assert text.get_fontsize() >= 7.0, f"{name}: {text.get_text()!r} is " \
            f"{text.get_fontsize()} pt"
    suptitle = figure.get_suptitle() if hasattr(figure, "get_suptitle") else ""
    assert suptitle and name not in suptitle
    if "log" in name:
        assert any(ax.get_xscale() == "log" or ax.get_yscale() == "log" for ax in drawn)
    # every value of a third axis is drawn (a panel or a named curve each),
    # not the first slice only
    if len(result.axes) == 3:
        slowest = len(np.asarray(result.data[result.axes[0]]))
        legends = list(figure.legends) + [ax.get_legend() for ax in axes if ax.get_legend()]
        entries = sum(len(legend.get_texts()) for legend in legends)
        assert len(drawn) >= slowest or entries >= slowest * len(
            np.asarray(result.data[result.axes[1]]))


def test_plot_writes_a_300_dpi_png(results: dict[str, Result],
                                   tmp_path_factory: pytest.TempPathFactory,
                                   tmp_path: Path) -> None:
    root = tmp_path_factory.getbasetemp() / "plots"
    root.mkdir(exist_ok=True)
    result = _result(results, "boundary-spin-speed", CASES["boundary-spin-speed"], root)
    path = tmp_path / "chart.png"
    get_plotter(result.model, result.analysis)(result, path)
    from PIL import Image

    with Image.open(path) as image:
        width = image.size[0]
        dpi = image.info.get("dpi", (0, 0))[0]
    assert round(dpi) == 300
    # page width of the paper style, two panels (bbox is not tightened)
    assert width == round(STYLES["paper"].page_width * 300)


def test_pulsating_chart_colour_bar_describes_visible_shading(
        results: dict[str, Result], tmp_path_factory: pytest.TempPathFactory) -> None:
    """Issue 15: the growth-rate shading sat under opaque black fills."""
    root = tmp_path_factory.getbasetemp() / "plots"
    root.mkdir(exist_ok=True)
    result = _result(results, "pulsating-thrust-forcing", CASES["pulsating-thrust-forcing"],
                     root)
    figure = draw(result)
    chart = figure.axes[0]
    colour_bars = [ax for ax in figure.axes if ax.get_label() == "<colorbar>"]
    assert len(colour_bars) == 1
    # the shading is the located intervals themselves, coloured on the colour
    # bar's scale and drawn on top: nothing covers it
    shaded = [c for c in chart.collections if c.get_array() is not None]
    assert shaded and np.isfinite(np.ma.filled(shaded[0].get_array(), np.nan)).any()
    shading_z = max(c.get_zorder() for c in shaded)
    for collection in chart.collections:
        if collection in shaded:
            continue
        faces = collection.get_facecolor()
        assert not (len(faces) and np.any(faces[:, 3] > 0)
                    and collection.get_zorder() >= shading_z), \
            "a filled region hides the shading the colour bar describes"
    # numbered loci spelled out in a key; no two numbers overlap
    numbers = [t for t in chart.texts if t.get_text().isdigit()]
    assert numbers
    figure.canvas.draw()
    boxes = sorted((t.get_window_extent() for t in numbers), key=lambda b: b.x0)
    for left, right in zip(boxes, boxes[1:], strict=False):
        assert left.x1 <= right.x0 + 0.5, "locus labels overlap"


def test_a_figure_slice_draws_one_value(results: dict[str, Result],
                                        tmp_path_factory: pytest.TempPathFactory) -> None:
    root = tmp_path_factory.getbasetemp() / "plots"
    root.mkdir(exist_ok=True)
    text = CASES["boundary-mu-spin-speed"] + "output: {figure_slice: {mu: 1.0e-3}}\n"
    result = _result(results, "boundary-mu-slice", text, root)
    figure = draw(result)
    # the (spin, speed) chart at μ = 0.001 alone, not one panel per μ
    assert len([ax for ax in figure.axes if ax.get_visible()]) == 1
    assert r"$\mu$ = 0.001" in figure.get_suptitle()


def test_slide_style_makes_larger_text(results: dict[str, Result],
                                       tmp_path_factory: pytest.TempPathFactory) -> None:
    root = tmp_path_factory.getbasetemp() / "plots"
    root.mkdir(exist_ok=True)
    text = CASES["constant-thrust"] + "output: {style: slide}\n"
    result = _result(results, "constant-slide", text, root)
    assert figure_options(result).style.name == "slide"
    figure = draw(result)
    assert min(t.get_fontsize() for t in _texts(figure)) >= STYLES["slide"].small
    assert figure.get_figwidth() > STYLES["paper"].column_width


@pytest.mark.parametrize(("output", "message"), [
    ("{style: poster}", "output.style"),
    ("{figure_slice: {nope: 1.0}}", "not a sweep axis"),
    ("{figure_slice: {mu: 0.5}}", "expected one of the axis values"),
    ("{figure_slice: {mu: 1.0e-3, spin: 0.0, speed: 0.0}}", "fixes every sweep axis"),
])
def test_bad_output_style_or_slice_is_a_case_error(output: str, message: str,
                                                   tmp_path: Path) -> None:
    text = CASES["boundary-mu-spin-speed"] + f"output: {output}\n"
    with pytest.raises(CaseError, match=re.escape(message)):
        load_case_text(text, "case.yaml", working=tmp_path)


def test_labels_are_words_with_units() -> None:
    result = Result(variable_attrs={"airspeed": {"units": "m s-1", "long_name": "airspeed V"},
                                    "some_thing": {"units": "kg m-3",
                                                   "long_name": "some_thing value"}})
    assert axis_label(result, "airspeed") == "airspeed $V$ [m s$^{-1}$]"
    assert "_" not in _without_mathtext(axis_label(result, "some_thing"))
    assert units_text("1") == ""


def test_locus_labels_are_simplified() -> None:
    assert locus_mathtext("(2*omega(B))/2") == r"$\omega_{(B)}$"
    assert locus_mathtext("2*omega(1)") == r"$2\omega_{(1)}$"
    assert locus_mathtext("(omega(1)+omega(B))/2") == r"$(\omega_{(1)}+\omega_{(B)})/2$"


def test_geometric_spacing_is_detected() -> None:
    assert is_geometric(np.geomspace(1e-4, 1e-2, 5))
    assert not is_geometric(np.linspace(1.0, 5.0, 5))
    assert not is_geometric(np.array([0.0, 1.0, 2.0]))


def test_crowded_labels_are_spread_apart() -> None:
    centres = np.array([150.0, 200.0, 201.0, 202.0, 214.0])
    halves = np.full(5, 12.0)
    placed = _spread(centres, halves, 0.0, 230.0)
    assert np.all(np.diff(placed) >= 24.0 - 1e-9)  # 2 x half width: touching, no overlap
    assert placed[-1] + 12.0 <= 230.0 + 1e-9
    far = np.array([10.0, 100.0, 200.0])
    assert np.array_equal(_spread(far, np.full(3, 5.0), 0.0, 230.0), far)


def test_plotting_changes_no_global_style(results: dict[str, Result],
                                          tmp_path_factory: pytest.TempPathFactory) -> None:
    root = tmp_path_factory.getbasetemp() / "plots"
    root.mkdir(exist_ok=True)
    before: dict[str, Any] = dict(matplotlib.rcParams)
    draw(_result(results, "constant-thrust", CASES["constant-thrust"], root))
    assert dict(matplotlib.rcParams) == before


def test_dimensional_axes_carry_si_prefixes_not_a_power_of_ten(
        tmp_path_factory: pytest.TempPathFactory) -> None:
    """A structure chart in N is labelled [MN] with ticks 0.2 ... 1.2 (no ``1e6``
    above the axis) and the Part-I critical thrust reads ``... MN``; the Hz axis
    (0.5-45 Hz) keeps its unit."""
    root = tmp_path_factory.mktemp("si")
    text = (Path(__file__).parents[1] / "files" / "cases"
            / "beam_thrust_pulsating_structure.yaml").read_text()
    result = _result({}, "structure-chart", text.replace("num: 12", "num: 6"), root)
    figure = draw(result)
    figure.canvas.draw()
    chart = next(ax for ax in figure.axes if "thrust" in ax.get_ylabel())
    assert chart.get_ylabel().endswith("[MN]"), chart.get_ylabel()
    assert chart.xaxis.get_label_text().endswith("[Hz]")
    assert chart.yaxis.get_offset_text().get_text() == ""
    ticks = [t.get_text() for t in chart.get_yticklabels() if t.get_text()]
    values = [float(re.sub(r"[^0-9.\-]", "", t.replace("\u2212", "-"))) for t in ticks]
    assert ticks and not any("e" in t for t in ticks) and max(values) < 2.0, ticks
    annotations = [t.get_text() for t in _texts(figure) if "critical thrust" in t.get_text()]
    assert annotations and all(re.search(r"= \d\.\d+ MN$", a) for a in annotations), annotations


@pytest.mark.parametrize(("value", "units", "expected"), [
    (1.187e6, "N", "1.187 MN"), (45.0, "Hz", "45 Hz"), (2.5e-4, "N", "250 µN"),
    (12.0, "m s-1", "12 m s-1"), (0.0, "N", "0 N")])
def test_si_value_text(value: float, units: str, expected: str) -> None:
    assert si_value_text(value, units) == expected


def test_locus_labels_in_hertz_use_f() -> None:
    assert locus_mathtext("2*omega(1)", "f") == r"$2f_{(1)}$"
    assert locus_mathtext("(omega(2)-omega(B))/2", "f") == r"$(f_{(2)}-f_{(B)})/2$"

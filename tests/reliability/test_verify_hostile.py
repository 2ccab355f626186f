"""Defects the independent verification of issues 10 and 15 found from outside.

Each test is a scenario a hostile user ran with the real CLI after the fixes
of those issues landed: what it did then, what it must do.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner, Result

from stabmap.cli import app

CASE = """\
model: toy
analysis: map
parameters: {b: 2.0}
sweep:
  a: {start: 1, stop: 4, num: 4}
output: {file: results/toy.h5}
"""


def invoke(*args: str) -> Result:
    return CliRunner().invoke(app, list(args))


def _one_line(result: Result, code: int, *fragments: str) -> None:
    assert result.exit_code == code, (result.exit_code, result.output)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case.yaml").write_text(CASE)
    return tmp_path


@pytest.mark.parametrize("name", ["other.yaml", "notes.txt", "figure.png"])
def test_overwrite_never_replaces_a_file_that_is_not_a_result(work: Path, name: str) -> None:
    """`run case.yaml -o other.yaml --overwrite` replaced another case file
    (and `-o notes.txt` the notes) with HDF5 bytes, exit 0: --overwrite
    replaces a result, never a file stabmap did not write."""
    foreign = work / name
    foreign.write_bytes(b"name: another case\n" if name != "figure.png" else b"\x89PNG\r\n\x1a\n")
    before = foreign.read_bytes()
    for options in (["--overwrite"], ["--resume"], []):
        result = invoke("run", "case.yaml", "-o", name, "--no-plot", *options)
        _one_line(result, 2, name)
        assert foreign.read_bytes() == before


def test_overwrite_replaces_an_earlier_result(work: Path) -> None:
    assert invoke("run", "case.yaml", "--no-plot").exit_code == 0
    assert invoke("run", "case.yaml", "--no-plot", "--overwrite").exit_code == 0


def _pulsating(thrust: str, forcing: str) -> str:
    return ("model: beam-thrust\nanalysis: pulsating\n"
            "parameters: {modes: 2, control_gain: 1.0, sensor_station: 0.5, thrust_ratio: 0.1, "
            "longitudinal_frequency: 100.0}\n"
            f"sweep:\n  thrust: {thrust}\n  forcing_frequency: {forcing}\n"
            "output: {file: results/p.h5, figure: results/p.png}\n")


@pytest.mark.parametrize(("thrust", "forcing"), [
    # descending log axes: the half-row margin went below zero on the log scale
    ("{start: 30.0, stop: 0.5, num: 4, spacing: log}",
     "{start: 7.0, stop: 0.05, num: 8, spacing: log}"),
])
def test_pulsating_chart_on_log_axes_is_drawn(work: Path, thrust: str, forcing: str) -> None:
    """Found by the verification of issue 15: exit 4, 'cannot convert float
    NaN to integer' (the log tick locator got a negative limit)."""
    import matplotlib.image

    (work / "p.yaml").write_text(_pulsating(thrust, forcing))
    result = invoke("run", "p.yaml", "-j", "1")
    assert result.exit_code in (0, 3), result.output  # 3: a point over the step budget
    assert "Warning" not in result.stderr, result.stderr
    assert matplotlib.image.imread(work / "results" / "p.png").size


def test_pulsating_chart_descending_thrust_keeps_its_range_and_critical_line(
        work: Path) -> None:
    """On descending axes the chart's limits were computed as if they
    ascended: the critical-thrust line and every locus were dropped."""
    from stabmap import plots
    from stabmap.store import read_result

    spans, loci = {}, {}
    for name, thrust, forcing in (
            ("up", "{start: 20.0, stop: 30.0, num: 3}", "{start: 0.05, stop: 7.0, num: 6}"),
            ("down", "{start: 30.0, stop: 20.0, num: 3}", "{start: 7.0, stop: 0.05, num: 6}")):
        (work / f"{name}.yaml").write_text(
            _pulsating(thrust, forcing).replace("results/p", name))
        assert invoke("run", f"{name}.yaml", "-j", "1", "--no-plot").exit_code in (0, 3)
        figure = plots.draw(read_result(work / f"{name}.h5"))
        ax = figure.axes[0]
        spans[name] = ax.get_ylim()
        # the Mettler loci (dashed or dotted): none were drawn on a descending frequency axis
        loci[name] = sum(line.get_linestyle() in ("--", ":") for line in ax.get_lines())
        critical = float(read_result(work / f"{name}.h5").attrs["critical_thrust"])
        assert any(np.allclose(line.get_ydata(), critical) for line in ax.get_lines()
                   if len(line.get_ydata()) == 2), name
    assert spans["down"] == spans["up"][::-1]
    assert loci["down"] == loci["up"] > 0


def test_critical_thrust_located_across_a_huge_grid_step(work: Path) -> None:
    """A thrust axis holding 1e308 beside the critical thrust: the 200-step
    bisection stopped at 3.1e247 and called that the critical thrust (the
    grid's own ascending run puts it at 26.577)."""
    import h5py

    case = ("model: beam-thrust\nanalysis: constant\n"
            "parameters: {control_gain: 1.0, sensor_station: 0.5, modes: 2}\n"
            "sweep: {thrust: {values: [%s]}}\noutput: {file: %s.h5}\n")
    located = {}
    for name, values in (("ordinary", "0.0, 20.0, 40.0"), ("huge", "0.0, 20.0, 1.0e308")):
        (work / f"{name}.yaml").write_text(case % (values, name))
        assert invoke("run", f"{name}.yaml", "-j", "1", "--no-plot").exit_code == 0
        with h5py.File(work / f"{name}.h5") as handle:
            located[name] = float(np.asarray(handle["critical_thrust"]).ravel()[0])
    # both brackets hold the same edge, located to rtol 1e-10 (finalize's own)
    assert 20.0 < located["ordinary"] < 40.0
    assert located["huge"] == pytest.approx(located["ordinary"], rel=1e-9)


def test_bisection_never_returns_an_edge_it_did_not_locate() -> None:
    from stabmap.numerics.brackets import Brackets, bisect_flag

    brackets = Brackets(np.array([0]), np.array([1.0]), np.array([1.0e308]), np.array([True]))
    refined = bisect_flag(lambda row, x: x > 2.0, brackets, xtol=1e-9, max_iterations=50)
    assert np.isnan(refined.lower).all() and np.isnan(refined.upper).all()
    refined = bisect_flag(lambda row, x: x > 2.0, brackets, xtol=1e-9)
    assert abs(0.5 * (refined.lower[0] + refined.upper[0]) - 2.0) <= 1e-9


def test_one_point_rocket_map_draws_without_warnings(work: Path) -> None:
    """A 1-point grid: the P-U panel set identical limits and printed four
    lines of Matplotlib UserWarning on a run that exits 0."""
    import warnings

    from stabmap import plots
    from stabmap.store import read_result

    (work / "one.yaml").write_text(
        "model: spinning-rocket\nanalysis: boundary\n"
        "sweep: {spin: {values: [0.5]}, speed: {values: [0.1]}}\noutput: {file: one.h5}\n")
    assert invoke("run", "one.yaml", "-j", "1", "--no-plot").exit_code == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        plots.draw(read_result(work / "one.h5"))

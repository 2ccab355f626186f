"""The command-line contract, in-process with typer's CliRunner.

`run`, `validate`, `plot`, `inspect`, `compare`, `--version`; exit codes
0 ok, 1 internal error, 2 bad input, 3 finished with failed points.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner, Result

from stabmap import __version__
from stabmap.cli import app
from stabmap.sweep.checkpoint import partial_directory

CLEAN = """\
model: toy
analysis: map
parameters: {b: 2.0}
sweep:
  a: {start: 1, stop: 10, num: 10}
  count: {values: [1, 2, 3]}
output: {file: results/clean.h5, figure: results/clean.png}
"""
FAILING = CLEAN.replace("stop: 10, num: 10", "stop: 20, num: 20").replace("clean", "failing")


def invoke(*args: str) -> Result:
    return CliRunner().invoke(app, list(args))


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "clean.yaml").write_text(CLEAN)
    (tmp_path / "failing.yaml").write_text(FAILING)
    return tmp_path


def _interrupted(work: Path, text: str = CLEAN, chunk_size: int = 3) -> Path:
    """Leave a checkpoint as a killed run would: chunks on disk, no output."""
    from stabmap.case import load_case_text
    from stabmap.sweep.engine import Engine

    case = load_case_text(text, "clean.yaml", working=work)
    Engine(case, jobs=1, chunk_size=chunk_size).run(case.output_file)
    partial = partial_directory(case.output_file)
    for chunk in sorted(partial.glob("chunk_*.npz"))[4:]:
        chunk.unlink()  # killed after four chunks
    return partial


def test_version() -> None:
    result = invoke("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"stabmap {__version__}"


def test_no_arguments_prints_help() -> None:
    result = invoke()
    assert "run" in result.output and "validate" in result.output


def test_validate_ok(work: Path) -> None:
    result = invoke("validate", "clean.yaml")
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[0] == ("clean.yaml: ok: toy/map, a[10] x count[3] = "
                                             "30 points -> results/clean.h5")
    assert sorted(p.name for p in work.iterdir()) == ["clean.yaml", "failing.yaml"]


def test_validate_bad_case_exit_2(work: Path) -> None:
    (work / "bad.yaml").write_text(CLEAN.replace("b: 2.0", "b: -2.0"))
    result = invoke("validate", "bad.yaml")
    assert result.exit_code == 2
    assert result.stderr.strip() == ("error: bad.yaml:3: parameters.b: expected a number "
                                     ">= 0; got -2.0")


def test_missing_case_file_exit_2(work: Path) -> None:
    for command in ("validate", "run"):
        result = invoke(command, "nowhere.yaml")
        assert result.exit_code == 2
        assert result.stderr.strip() == "error: nowhere.yaml: no such case file"


def test_run_writes_result_and_figure_and_summary(work: Path) -> None:
    result = invoke("run", "clean.yaml", "--jobs", "1")
    assert result.exit_code == 0, result.output
    summary = result.stdout.strip()
    assert re.fullmatch(r"clean: 30 points, 0 failed, \d+\.\d s, results/clean\.h5, "
                        r"results/clean\.png", summary), summary
    assert (work / "results" / "clean.png").stat().st_size > 0
    with h5py.File(work / "results" / "clean.h5", "r") as handle:
        assert handle.attrs["model"] == "toy"
        assert handle.attrs["stabmap_version"] == __version__
        assert handle.attrs["case_yaml"] == CLEAN
        np.testing.assert_array_equal(handle["status"][()], 0)
    assert not partial_directory(work / "results" / "clean.h5").exists()
    assert sorted(p.name for p in (work / "results").iterdir()) == ["clean.h5", "clean.png"]


def test_run_output_option_and_quiet(work: Path) -> None:
    result = invoke("run", "clean.yaml", "-o", "elsewhere/x.h5", "--quiet")
    assert result.exit_code == 0, result.output
    assert result.stdout == "" and result.stderr == ""
    assert (work / "elsewhere" / "x.h5").is_file()
    assert (work / "elsewhere" / "x.png").is_file()  # the figure follows -o
    assert not (work / "results").exists()


def test_run_with_failed_points_exits_3(work: Path) -> None:
    result = invoke("run", "failing.yaml", "--no-plot")
    assert result.exit_code == 3, result.output
    assert re.match(r"failing: 60 points, 9 failed \(", result.stdout)
    assert not (work / "results" / "failing.png").exists()  # --no-plot


def test_existing_output_is_not_overwritten(work: Path) -> None:
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    output = work / "results" / "clean.h5"
    before = output.read_bytes()
    result = invoke("run", "clean.yaml", "--no-plot")
    assert result.exit_code == 2
    assert result.stderr.strip() == ("error: results/clean.h5: exists; expected --overwrite "
                                     "to replace it")
    assert output.read_bytes() == before


def test_existing_output_and_interrupted_run(work: Path) -> None:
    """Killed after publishing, before the checkpoint was removed: both exist."""
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    partial = _interrupted(work)
    result = invoke("run", "clean.yaml", "--no-plot", "--chunk-size", "3")
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        "error: results/clean.h5: exists; expected --overwrite to replace it (or --resume "
        "to finish the interrupted run in results/clean.h5.partial)")
    result = invoke("run", "clean.yaml", "--no-plot", "--chunk-size", "3", "--resume")
    assert result.exit_code == 0, result.output
    assert "4 finished chunks reused" in result.stdout and not partial.exists()


def test_existing_output_replaced_with_overwrite(work: Path) -> None:
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    (work / "clean.yaml").write_text(CLEAN.replace("b: 2.0", "b: 3.0"))
    assert invoke("run", "clean.yaml", "--no-plot", "--overwrite").exit_code == 0
    with h5py.File(work / "results" / "clean.h5", "r") as handle:
        assert handle["growth_rate"][0, 0] == 1.0 * 3.0 - 1.0


def test_output_option_pointing_at_directory(work: Path) -> None:
    (work / "adir").mkdir()
    result = invoke("run", "clean.yaml", "-o", "adir")
    assert result.exit_code == 2
    assert "is a directory; expected a file path" in result.stderr
    assert list((work / "adir").iterdir()) == []


def test_resume_finishes_interrupted_run(work: Path) -> None:
    partial = _interrupted(work)
    result = invoke("run", "clean.yaml", "--resume", "--chunk-size", "3", "--no-plot")
    assert result.exit_code == 0, result.output
    assert "4 finished chunks reused" in result.stdout
    assert not partial.exists()
    reference = invoke("run", "clean.yaml", "-o", "reference.h5", "--no-plot")
    assert reference.exit_code == 0
    compared = invoke("compare", "reference.h5", "results/clean.h5", "--rtol", "0",
                      "--atol", "0")
    assert compared.exit_code == 0, compared.output


@pytest.mark.parametrize("change, differs", [
    (("b: 2.0", "b: 2.5"), "parameters.b (2.0 then, 2.5 now)"),
    (("output:", "solver: {harmonics: 4}\noutput:"), "solver.harmonics (3 then, 4 now)"),
    (("count: {values: [1, 2, 3]}", "count: {values: [1, 2, 4]}"),
     "sweep.count ([1, 2, 3] then, [1, 2, 4] now)"),
], ids=["parameter", "solver", "sweep"])
def test_resume_refuses_changed_case(work: Path, change: tuple[str, str],
                                     differs: str) -> None:
    partial = _interrupted(work)
    chunks = sorted(partial.iterdir())
    (work / "clean.yaml").write_text(CLEAN.replace(*change))
    result = invoke("run", "clean.yaml", "--resume", "--chunk-size", "3")
    assert result.exit_code == 2
    message = result.stderr.strip()
    assert message == ("error: --resume: the interrupted run in results/clean.h5.partial "
                       f"differs in {differs}; expected the same case, stabmap version and "
                       "solver settings (or --overwrite to discard its chunks)")
    assert sorted(partial.iterdir()) == chunks  # the finished chunks are kept
    assert not (work / "results" / "clean.h5").exists()


def test_resume_refuses_other_stabmap_version(work: Path) -> None:
    partial = _interrupted(work)
    manifest = json.loads((partial / "manifest.json").read_text())
    manifest["stabmap_version"] = "0.0.1"
    (partial / "manifest.json").write_text(json.dumps(manifest))
    result = invoke("run", "clean.yaml", "--resume", "--chunk-size", "3")
    assert result.exit_code == 2
    assert f'differs in the stabmap version ("0.0.1" then, "{__version__}" now)' \
        in result.stderr
    assert len(list(partial.glob("chunk_*.npz"))) == 4


def test_resume_refuses_other_chunk_size(work: Path) -> None:
    partial = _interrupted(work)
    result = invoke("run", "clean.yaml", "--resume", "--chunk-size", "5")
    assert result.exit_code == 2
    assert "differs in the chunk size (3 then, 5 now)" in result.stderr
    assert len(list(partial.glob("chunk_*.npz"))) == 4


def test_resume_refuses_unreadable_manifest(work: Path) -> None:
    partial = _interrupted(work)
    (partial / "manifest.json").write_text('{"case_sha256": "ab')
    result = invoke("run", "clean.yaml", "--resume", "--chunk-size", "3")
    assert result.exit_code == 2
    assert "manifest.json is unreadable, so its chunks cannot be matched" in result.stderr
    assert len(list(partial.glob("chunk_*.npz"))) == 4


def test_plain_run_keeps_interrupted_chunks(work: Path) -> None:
    partial = _interrupted(work)
    result = invoke("run", "clean.yaml", "--chunk-size", "3")
    assert result.exit_code == 2
    assert "holds the finished chunks of an interrupted run; expected --resume" \
        in result.stderr
    assert len(list(partial.glob("chunk_*.npz"))) == 4
    # --overwrite deliberately discards them and starts again
    result = invoke("run", "clean.yaml", "--chunk-size", "3", "--overwrite", "--no-plot")
    assert result.exit_code == 0, result.output
    assert "reused" not in result.stdout and not partial.exists()


def test_resume_without_checkpoint_keeps_existing_output(work: Path) -> None:
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    output = work / "results" / "clean.h5"
    before = output.read_bytes()
    (work / "clean.yaml").write_text(CLEAN.replace("b: 2.0", "b: 3.0"))
    result = invoke("run", "clean.yaml", "--resume", "--no-plot")
    assert result.exit_code == 2
    assert "exists; nothing to resume" in result.stderr
    assert output.read_bytes() == before


def test_resume_with_nothing_to_resume_runs_from_scratch(work: Path) -> None:
    result = invoke("run", "clean.yaml", "--resume", "--no-plot")
    assert result.exit_code == 0, result.output
    assert "reused" not in result.stdout


def test_plot_redraws_from_the_file_alone(work: Path, tmp_path_factory) -> None:
    assert invoke("run", "failing.yaml", "--no-plot").exit_code == 3
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    moved = elsewhere / "result.h5"
    moved.write_bytes((work / "results" / "failing.h5").read_bytes())
    (work / "failing.yaml").unlink()  # the case is gone: plot must not need it
    result = invoke("plot", str(moved))
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(elsewhere / "result.png")
    assert (elsewhere / "result.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    result = invoke("plot", str(moved), "-o", str(elsewhere / "other.png"))
    assert result.exit_code == 0 and (elsewhere / "other.png").is_file()


def test_plot_and_inspect_refuse_non_results(work: Path) -> None:
    (work / "junk.h5").write_text("not hdf5")
    with h5py.File(work / "plain.h5", "w") as handle:
        handle["x"] = [1, 2, 3]
    for command in ("plot", "inspect"):
        for name, fragment in (("junk.h5", "cannot open as HDF5"),
                               ("plain.h5", "root attribute 'model' missing"),
                               ("absent.h5", "cannot open as HDF5")):
            result = invoke(command, name)
            assert result.exit_code == 2, (command, name, result.output)
            assert fragment in result.stderr and "Traceback" not in result.stderr


def test_inspect_reports_provenance_and_failures(work: Path) -> None:
    assert invoke("run", "failing.yaml", "--no-plot").exit_code == 3
    result = invoke("inspect", "results/failing.h5")
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert text.startswith(f"results/failing.h5: toy/map, stabmap {__version__}, created ")
    assert "axis a: 20 values 1 .. 20 [1]" in text
    assert "growth_rate(a, count) float64 [1] a times b minus one" in text
    assert "failed points: 9 of 60" in text
    assert "status 1 (solver raised an exception at this point): 3" in text
    assert "at a=13, count=1: status 1" in text
    assert "at a=19, count=3: status 3" in text


def test_inspect_lists_at_most_twenty_failed_points(work: Path) -> None:
    (work / "many.yaml").write_text(FAILING.replace("num: 20", "num: 20")
                                    .replace("[1, 2, 3]", "[1, 2, 3, 4, 5, 6, 7, 8]")
                                    .replace("failing", "many"))
    assert invoke("run", "many.yaml", "--no-plot").exit_code == 3
    text = invoke("inspect", "results/many.h5").stdout
    assert "failed points: 24 of 160" in text
    assert len(re.findall(r"^    at ", text, re.M)) == 20
    assert "    ... 4 more" in text


def test_compare_equal_and_different(work: Path) -> None:
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    assert invoke("run", "clean.yaml", "-o", "same.h5", "--no-plot").exit_code == 0
    (work / "other.yaml").write_text(CLEAN.replace("b: 2.0", "b: 2.000001"))
    assert invoke("run", "other.yaml", "-o", "other.h5", "--no-plot").exit_code == 0

    same = invoke("compare", "results/clean.h5", "same.h5", "--rtol", "0", "--atol", "0")
    assert same.exit_code == 0, same.output
    assert same.stdout.strip().endswith(": equal")

    different = invoke("compare", "results/clean.h5", "other.h5")
    assert different.exit_code == 1
    lines = different.stdout.strip().splitlines()
    # the case difference first: the likely reason the data differ
    assert lines[0] == "cases differ: parameter b = 2.0 (A) vs 2.000001 (B) (second factor)"
    assert lines[1].endswith("2 differ")  # growth_rate and the toy's edge variable
    assert lines[2].startswith("  growth_rate: 30 of 30 values differ; worst |A-B| = ")
    assert "at a=10, count=1" in lines[2]

    loose = invoke("compare", "results/clean.h5", "other.h5", "--rtol", "1e-5")
    assert loose.exit_code == 0, loose.output  # the data decide the exit code
    assert loose.stdout.startswith("cases differ: parameter b = 2.0 (A) vs 2.000001 (B)")


def test_compare_names_model_analysis_and_solver_differences(work: Path) -> None:
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    (work / "solver.yaml").write_text(CLEAN + "solver: {harmonics: 5}\n")
    assert invoke("run", "solver.yaml", "-o", "solver.h5", "--no-plot").exit_code == 0
    result = invoke("compare", "results/clean.h5", "solver.h5")
    assert "cases differ: solver.harmonics = 3 (A) vs 5 (B)" in result.stdout.splitlines()
    with h5py.File("solver.h5", "r+") as handle:  # as if another model had written it
        handle.attrs["model"] = "beam-thrust"
    other = invoke("compare", "results/clean.h5", "solver.h5")
    assert other.stdout.splitlines()[0] == "cases differ: model toy (A) vs beam-thrust (B)"


def test_inspect_and_validate_show_parameters_solver_and_axes(work: Path) -> None:
    shown = invoke("validate", "clean.yaml")
    assert shown.exit_code == 0, shown.output
    assert "    b = 2" in shown.stdout.splitlines()
    assert any(line.startswith("  axis a: 10 values 1 .. 10") for line in
               shown.stdout.splitlines())
    assert "    harmonics = 3" in shown.stdout.splitlines()
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    inspected = invoke("inspect", "results/clean.h5").stdout.splitlines()
    assert "    b = 2" in inspected and "    harmonics = 3" in inspected
    assert any(line.startswith("  axis count: 3 values 1 .. 3") for line in inspected)


def test_bool_flags_take_no_value_and_show_none() -> None:
    shown = CliRunner().invoke(app, ["run", "--help"], terminal_width=120).stdout
    assert "--overwrite" in shown and "<bool>" not in shown.replace(
        "--help                <bool>", "")
    assert "--chunk-size" in shown  # documented, not hidden


def test_progress_without_terminal_names_stages_and_tenths(work: Path) -> None:
    result = CliRunner().invoke(app, ["run", "clean.yaml", "--jobs", "1",
                                      "--chunk-size", "1"])
    assert result.exit_code == 0, result.output
    lines = result.stderr.splitlines()
    grid = [line for line in lines if line.startswith("progress: clean: grid ")]
    assert grid[0].startswith("progress: clean: grid 0/30 points (0 %)")
    assert grid[-1].startswith("progress: clean: grid 30/30 points")
    assert grid[-1].endswith("(100 %)")
    assert 10 <= len(grid) <= 12  # about every 10 %, not every point
    assert "points/s, ETA " in grid[-2]
    stages = [line for line in lines if not line.startswith("progress: clean: grid ")]
    assert stages[-2:] == ["progress: clean: writing results/clean.h5",
                           "progress: clean: drawing results/clean.png"]


def test_compare_shape_mismatch_and_missing_file(work: Path) -> None:
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    assert invoke("run", "failing.yaml", "--no-plot").exit_code == 3
    result = invoke("compare", "results/clean.h5", "results/failing.h5")
    assert result.exit_code == 1
    assert "shape ('a', 'count')(10, 3) vs ('a', 'count')(20, 3)" in result.stdout
    missing = invoke("compare", "results/clean.h5", "absent.h5")
    assert missing.exit_code == 2 and "absent.h5: cannot open as HDF5" in missing.stderr


def test_internal_error_exit_1_with_report(work: Path, monkeypatch: pytest.MonkeyPatch
                                           ) -> None:
    from stabmap.sweep import engine

    def broken(self, output, resume=False):
        raise RuntimeError("simulated engine bug")

    monkeypatch.setattr(engine.Engine, "run", broken)
    result = invoke("run", "clean.yaml")
    assert result.exit_code == 1
    assert result.stderr.startswith("internal error (please report):")
    assert "RuntimeError: simulated engine bug" in result.stderr
    assert not (work / "results" / "clean.h5").exists()


@pytest.mark.parametrize("target, message", [
    ("clean.png", "error: --output clean.png: the figure would replace the result; expected "
                  "an HDF5 path such as results/name.h5"),
    ("clean.yaml", "error: --output clean.yaml: is the case file itself; expected an HDF5 "
                   "path such as results/name.h5"),
])
def test_output_option_that_would_clobber(work: Path, target: str, message: str) -> None:
    before = sorted(p.name for p in work.iterdir())
    case_text = (work / "clean.yaml").read_text()
    result = invoke("run", "clean.yaml", "-o", target)
    assert result.exit_code == 2
    assert result.stderr.strip() == message
    assert sorted(p.name for p in work.iterdir()) == before
    assert (work / "clean.yaml").read_text() == case_text


def test_plot_never_replaces_the_result(work: Path) -> None:
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    result_file = work / "results" / "clean.h5"
    before = result_file.read_bytes()
    result = invoke("plot", "results/clean.h5", "-o", "results/clean.h5")
    assert result.exit_code == 2
    assert "the figure would replace the result" in result.stderr
    assert result_file.read_bytes() == before


def test_second_run_on_the_same_output_refused(work: Path) -> None:
    """Another run holds the output (another terminal, a re-submitted job)."""
    import fcntl

    partial = _interrupted(work)
    chunks = sorted(partial.iterdir())
    with open(work / "results" / ".clean.h5.lock", "a+") as held:
        fcntl.flock(held.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        for options in (["--overwrite"], ["--resume"]):
            result = invoke("run", "clean.yaml", "--chunk-size", "3", *options)
            assert result.exit_code == 2, result.output
            assert result.stderr.strip() == ("error: results/clean.h5: another stabmap run "
                                             "is writing it; expected one run per output at "
                                             "a time")
            assert sorted(partial.iterdir()) == chunks  # the other run's chunks untouched
    result = invoke("run", "clean.yaml", "--chunk-size", "3", "--resume", "--no-plot")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (work / "results").iterdir()) == ["clean.h5"]


def test_compare_sees_nan_inf_and_status_changes(work: Path) -> None:
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    original = work / "results" / "clean.h5"
    changed = work / "changed.h5"
    changed.write_bytes(original.read_bytes())
    with h5py.File(changed, "r+") as handle:
        growth = handle["growth_rate"][()]
        growth[0, 0], growth[1, 1] = np.nan, np.inf
        handle["growth_rate"][...] = growth
        status = handle["status"][()]
        status[0, 0] = 2
        handle["status"][...] = status
    result = invoke("compare", str(original), str(changed), "--rtol", "0", "--atol", "0")
    assert result.exit_code == 1
    text = result.stdout
    assert "growth_rate: 2 of 30 values differ" in text
    assert "NaN pattern differs at 1 values" in text
    assert "status: 1 of 30 values differ" in text
    same = invoke("compare", str(changed), str(changed), "--rtol", "0", "--atol", "0")
    assert same.exit_code == 0, same.output  # NaN equals NaN, inf equals inf


def test_compare_points_at_a_nan_difference(work: Path) -> None:
    """When only NaN patterns differ, the report shows where, not |A-B| = 0."""
    assert invoke("run", "clean.yaml", "--no-plot").exit_code == 0
    original = work / "results" / "clean.h5"
    changed = work / "changed.h5"
    changed.write_bytes(original.read_bytes())
    with h5py.File(changed, "r+") as handle:
        growth = handle["growth_rate"][()]
        growth[4, 2] = np.nan
        handle["growth_rate"][...] = growth
    text = invoke("compare", str(original), str(changed)).stdout
    assert ("growth_rate: 1 of 30 values differ; non-finite values differ (A=9, B=nan) at "
            "a=5, count=3; NaN pattern differs at 1 values") in text


def test_progress_lines_into_a_closed_stderr_do_not_stop_the_run(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from stabmap.cli import _Progress

    class Closed:
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self) -> None:
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr("sys.stderr", Closed())
    progress = _Progress("lines", "case")
    progress.update(0, 10)  # the first line meets the closed pipe
    progress.update(5, 10)
    progress.stage("writing out.h5")
    assert progress.mode == "off"


@pytest.mark.parametrize(("arguments", "named"), [
    (("run", "clean.yaml", "--jobs", "0"), "--jobs"),
    (("run", "clean.yaml", "--jobs", "two"), "--jobs"),
    (("run", "clean.yaml", "--bogus"), "--bogus"),
    (("run",), "CASE_FILE"),
    (("plot",), "RESULT"),
    (("frobnicate",), "frobnicate"),
])
def test_malformed_options_are_one_line_exit_2(work: Path, arguments: tuple[str, ...],
                                               named: str) -> None:
    """A bad option value, an unknown option or a missing argument is one line
    naming it and what was expected (not click's usage box), exit 2, no output."""
    result = invoke(*arguments)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and named.lower() in lines[0].lower(), lines[0]
    assert "--help" in lines[0]
    assert not (work / "results").exists()

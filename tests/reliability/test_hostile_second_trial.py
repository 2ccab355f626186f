"""Hostile I/O, second trial: what a review of files and processes found.

Each test is one finding, written before its fix: the Python API's figure
path replaced any file (a result among them); ``stabmap.run`` took an output
path the command line refuses; a file at the lock's path was deleted; a full
disk's message named no path; a rewritten chunk with another dtype was
published; a folder named like a stale temporary failed the run after the
sweep; empty folders were left behind by a refusal; the API could not resume
a checkpoint made with ``--chunk-size``.
"""

from __future__ import annotations

import errno
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import stabmap
from stabmap.cli import app
from stabmap.errors import CaseError
from stabmap.sweep.checkpoint import partial_directory
from tests import toy_model
from tests.reliability.test_hostile_io import CASE, DEAD_PID, PNG, _one_line, invoke


def _listing(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() and not p.is_symlink()
                                       else b"<link or dir>")
            for p in sorted(root.rglob("*"))}


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case.yaml").write_text(CASE)
    return tmp_path


def _result(work: Path) -> Path:
    assert invoke("run", "case.yaml", "--no-plot").exit_code == 0
    return work / "results" / "toy.h5"


# --------------------------------------------------------------------------
# The API's figure path: never a file stabmap did not draw
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name, content", [
    ("notes.png", b"my notes, named .png"), ("fake.pdf", b"%PDF-1.4 a report of mine"),
    ("result.png", None),  # a result written under a figure's name
])
def test_api_plot_never_replaces_a_foreign_file(work: Path, name: str,
                                                content: bytes | None) -> None:
    result_file = _result(work)
    (work / name).write_bytes(result_file.read_bytes() if content is None else content)
    before = _listing(work)
    for overwrite in (False, True):
        with pytest.raises(CaseError,
                           match=f"path {name}: exists and is not a figure stabmap made"):
            stabmap.plot(str(result_file), name, overwrite=overwrite)
    assert _listing(work) == before


def test_api_plot_never_replaces_its_own_result(work: Path) -> None:
    result = stabmap.run(CASE_DICT, output="r.h5")
    before = (work / "r.h5").read_bytes()
    with pytest.raises(CaseError, match="path r.h5: expected a figure path ending in"):
        stabmap.plot("r.h5", "r.h5")
    with pytest.raises(CaseError, match="path r.h5: expected a figure path ending in"):
        stabmap.plot(result, "r.h5", overwrite=True)
    assert (work / "r.h5").read_bytes() == before


@pytest.mark.parametrize("name", ["figure.jpg", "figure.tif", "case.yaml", "figure"])
def test_api_plot_refuses_a_suffix_it_does_not_write(work: Path, name: str) -> None:
    result_file = _result(work)
    before = _listing(work)
    with pytest.raises(CaseError, match=f"path {name}: expected a figure path ending in "
                                        r"\.png, \.pdf, \.svg"):
        stabmap.plot(str(result_file), name)
    assert _listing(work) == before


def test_api_plot_replaces_its_own_figure_only_with_overwrite(work: Path) -> None:
    result_file = _result(work)
    stabmap.plot(str(result_file), "figure.png")
    assert (work / "figure.png").read_bytes()[:8] == PNG
    with pytest.raises(CaseError, match="path figure.png: exists; expected overwrite=True"):
        stabmap.plot(str(result_file), "figure.png")
    stabmap.plot(str(result_file), "figure.png", overwrite=True)
    assert (work / "figure.png").read_bytes()[:8] == PNG


# --------------------------------------------------------------------------
# stabmap.run: the output paths the command line refuses, refused alike
# --------------------------------------------------------------------------

CASE_DICT = {"model": "toy", "analysis": "map", "parameters": {"b": 2.0},
             "sweep": {"a": {"start": 1.0, "stop": 10.0, "num": 10},
                       "count": {"values": [1, 2]}}}


@pytest.mark.parametrize("name", ["r.png", "r.pdf", "r.svg"])
def test_api_run_refuses_a_figure_name_for_the_result(work: Path, name: str) -> None:
    with pytest.raises(CaseError, match=f"output={name!r}: .*expected an HDF5 path"):
        stabmap.run(CASE_DICT, output=name)
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml"]


@pytest.mark.parametrize("parent", ["file", "dangling"])
def test_api_run_output_below_a_file_is_one_case_error(work: Path, parent: str) -> None:
    if parent == "file":
        (work / "afile").write_text("notes")
    else:
        (work / "afile").symlink_to(work / "nowhere")
    before = _listing(work)
    problem = ("exists and is not a directory" if parent == "file"
               else "is a symbolic link to nothing")
    with pytest.raises(CaseError, match=f"output='afile/y.h5': .*afile {problem}; expected a "
                                        "folder there"):
        stabmap.run(CASE_DICT, output="afile/y.h5")
    assert _listing(work) == before


def test_api_run_resumes_a_checkpoint_made_with_a_chunk_size(work: Path) -> None:
    from stabmap.case import load_case
    from stabmap.sweep.engine import Engine

    clean = stabmap.run("case.yaml", output="clean.h5", chunk_size=3)
    case = load_case(Path("case.yaml"))
    Engine(case, jobs=1, chunk_size=3).run(case.output_file)  # a killed run's chunks
    partial = partial_directory(case.output_file)
    for chunk in sorted(partial.glob("chunk_*.npz"))[4:]:
        chunk.unlink()
    resumed = stabmap.run("case.yaml", output=str(case.output_file), resume=True,
                          chunk_size=3)
    for name in ("growth_rate", "status"):
        np.testing.assert_array_equal(resumed[name].values, clean[name].values)
    assert not partial.exists()


# --------------------------------------------------------------------------
# The lock: only a lock stabmap made is ever deleted
# --------------------------------------------------------------------------


def test_a_file_at_the_lock_path_is_never_deleted(work: Path) -> None:
    (work / "results").mkdir()
    lock = work / "results" / ".toy.h5.lock"
    lock.write_text("my notes")
    before = _listing(work)
    _one_line(invoke("run", "case.yaml", "--no-plot"), 2, "results/.toy.h5.lock",
              "exists and is not a lock stabmap made")
    assert _listing(work) == before


def test_a_symlink_at_the_lock_path_is_never_followed(work: Path) -> None:
    (work / "results").mkdir()
    (work / "notes.txt").write_text("my notes")
    (work / "results" / ".toy.h5.lock").symlink_to(work / "notes.txt")
    before = _listing(work)
    _one_line(invoke("run", "case.yaml", "--no-plot"), 2, "results/.toy.h5.lock",
              "exists and is not a lock stabmap made")
    assert _listing(work) == before
    assert (work / "notes.txt").read_text() == "my notes"


@pytest.mark.parametrize("content", ["", None])
def test_a_killed_runs_lock_is_taken_over(work: Path, content: str | None) -> None:
    """An empty lock (an earlier release's, or one killed before it was
    marked) and a marked one left by a killed run are stabmap's: reused."""
    assert invoke("run", "case.yaml", "--no-plot").exit_code == 0
    lock = work / "results" / ".toy.h5.lock"
    assert not lock.exists()
    from stabmap.api import LOCK_MARK

    lock.write_text(LOCK_MARK if content is None else content)
    assert invoke("run", "case.yaml", "--no-plot", "--overwrite").exit_code == 0
    assert not lock.exists()


# --------------------------------------------------------------------------
# A full disk: the one line names the file
# --------------------------------------------------------------------------


def _no_space(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, "No space left on device")  # as a buffered write's


def _full_disk_at(monkeypatch: pytest.MonkeyPatch, name: str, method: str) -> None:
    """The checkpoint's writes of files named ``name`` fail as a full disk's do."""
    import stabmap.sweep.checkpoint as checkpoint

    real_open = open

    def full_open(path, mode="r", *args, **kwargs):  # noqa: ANN001, ANN202 - open's
        handle = real_open(path, mode, *args, **kwargs)
        if name in str(path) and "w" in mode:
            setattr(handle, method, _no_space)
        return handle

    monkeypatch.setattr(checkpoint, "open", full_open, raising=False)


def test_disk_full_at_a_chunk_names_it(work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _full_disk_at(monkeypatch, ".chunk_000002.", "writelines")
    _one_line(invoke("run", "case.yaml", "--jobs", "1", "--chunk-size", "3"), 2,
              "results/toy.h5.partial/chunk_000002.npz: No space left on device",
              "the finished chunks are kept in results/toy.h5.partial")


def test_disk_full_at_the_manifest_names_it_and_leaves_no_folder(
        work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _full_disk_at(monkeypatch, "manifest.json", "write")
    _one_line(invoke("run", "case.yaml", "--jobs", "1"), 2,
              "results/toy.h5.partial/manifest.json: No space left on device")
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml"]  # results/ was its


def test_disk_full_at_the_figure_names_it(work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    result_file = _result(work)

    def full_plot(result, path):  # noqa: ANN001, ANN202 - savefig's write fails
        Path(path).write_bytes(b"half")
        _no_space()

    monkeypatch.setattr(toy_model, "plot", full_plot)
    _one_line(invoke("plot", str(result_file.relative_to(work)), "-o", "x.png"), 2,
              "x.png: No space left on device")
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml", "results"]


# --------------------------------------------------------------------------
# A resumed chunk is used only as stabmap wrote it
# --------------------------------------------------------------------------


def test_a_chunk_rewritten_with_other_dtypes_is_recomputed(work: Path) -> None:
    from stabmap.case import load_case
    from stabmap.store import read_result
    from stabmap.sweep.engine import Engine

    clean = _result(work)
    reference = read_result(clean)
    case = load_case(Path("case.yaml"))
    Engine(case, jobs=1, chunk_size=3).run(case.output_file)
    chunk = partial_directory(case.output_file) / "chunk_000001.npz"
    with np.load(chunk) as archive:
        values = {name: archive[name] for name in archive.files}
    values["status"] = values["status"].astype(np.float64) + 0.5
    with open(chunk, "wb") as handle:
        np.savez(handle, **values)
    result = invoke("run", "case.yaml", "--no-plot", "--jobs", "1", "--chunk-size", "3",
                    "--resume")
    assert result.exit_code == 0, result.output
    assert "6 finished chunks reused" in result.stdout  # of 7: the rewritten one redone
    resumed = read_result(clean)
    assert resumed.data["status"].dtype == np.int8
    for name in ("status", "growth_rate"):
        np.testing.assert_array_equal(resumed.data[name], reference.data[name])


# --------------------------------------------------------------------------
# Leftovers: a folder named like a temporary, folders made before a refusal
# --------------------------------------------------------------------------


def test_a_folder_named_like_a_stale_temporary_is_left_alone(work: Path) -> None:
    (work / "results").mkdir()
    folder = work / "results" / f".toy.h5.{DEAD_PID}.tmp"
    folder.mkdir()
    (folder / "mine.txt").write_text("my notes")
    assert invoke("run", "case.yaml", "--no-plot").exit_code == 0
    assert (folder / "mine.txt").read_text() == "my notes"


def test_folders_made_for_a_refused_run_are_removed(work: Path) -> None:
    (work / "foreign.png").write_text("not a figure")
    (work / "case.yaml").write_text(CASE.replace(
        "output: {file: results/toy.h5}",
        "output: {file: made/deep/a.h5, figure: foreign.png}"))
    before = _listing(work)
    _one_line(invoke("run", "case.yaml"), 2, "foreign.png", "not a figure stabmap made")
    assert _listing(work) == before


def test_folders_the_user_had_are_kept_after_a_refusal(work: Path) -> None:
    (work / "made").mkdir()
    (work / "foreign.png").write_text("not a figure")
    (work / "case.yaml").write_text(CASE.replace(
        "output: {file: results/toy.h5}",
        "output: {file: made/deep/a.h5, figure: foreign.png}"))
    _one_line(invoke("run", "case.yaml"), 2, "foreign.png", "not a figure stabmap made")
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml", "foreign.png", "made"]
    assert list((work / "made").iterdir()) == []


# --------------------------------------------------------------------------
# Help text
# --------------------------------------------------------------------------


def test_run_help_names_the_dask_extra(work: Path) -> None:
    result = CliRunner().invoke(app, ["run", "--help"], terminal_width=200)
    assert result.exit_code == 0
    assert "stabmap[dask]" in result.output, result.output


@pytest.mark.parametrize("name", ["r.pdf", "r.svg"])
def test_run_refuses_a_figure_name_for_the_result(work: Path, name: str) -> None:
    _one_line(invoke("run", "case.yaml", "--no-plot", "-o", name), 2,
              f"--output {name}: a figure's name; expected an HDF5 path")
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml"]


# --------------------------------------------------------------------------
# Found by the review of the fixes
# --------------------------------------------------------------------------


@pytest.mark.parametrize("chunk_size", [0, -3, True, 2.7, "7", float("inf")])
def test_api_run_refuses_a_chunk_size_that_is_no_count(work: Path, chunk_size: object) -> None:
    """``int(requested)`` made 0 and -3 one point per chunk (millions of files
    on a large grid), "7" seven, and inf an OverflowError."""
    with pytest.raises(CaseError, match=r"chunk_size=.*: expected an integer >= 1"):
        stabmap.run(CASE_DICT, output="r.h5", chunk_size=chunk_size)  # type: ignore[arg-type]
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml"]


def test_a_str_enum_in_a_case_dict_is_its_value() -> None:
    from enum import Enum

    from stabmap.api import _plain

    class Colour(str, Enum):  # noqa: UP042 - the mixin whose str() is its name
        RED = "red"

    assert _plain({"x": Colour.RED, Colour.RED: 1}, "") == {"x": "red", "red": 1}


def test_a_number_read_as_text_says_why() -> None:
    """A case dict from ``yaml.safe_load`` (YAML 1.1) holds 3.0e5 as text,
    which the strict structure refuses: the message says why."""
    from stabmap.api import load

    case = {"model": "beam-thrust", "analysis": "critical",
            "parameters": {"structure": {"length": 10.0, "stations": [0.0, 10.0],
                                         "bending_stiffness": ["3.0e5", 3.0e5],
                                         "mass_per_length": [50.0, 50.0]}},
            "sweep": {"control_gain": {"values": [0.5]}}}
    with pytest.raises(CaseError, match=r"parameters\.structure\.bending_stiffness\[0\]: "
                                        r"expected .*; got '3\.0e5' \(text that reads as a "
                                        r"number: .*yaml\.safe_load"):
        load(case)


def test_an_empty_name_is_refused_not_replaced(work: Path) -> None:
    (work / "case.yaml").write_text('name: ""\n' + CASE)
    _one_line(invoke("validate", "case.yaml"), 2, "name", "expected letters, digits",
              "got ''")
    _one_line(invoke("run", "case.yaml"), 2, "name", "got ''")
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml"]


_STRUCTURE = ("{length: 10.0, stations: [0.0, 10.0], bending_stiffness: [5.0e6, 5.0e6], "
              "mass_per_length: [50.0, 50.0]%s}")


@pytest.mark.parametrize("model, parameters, where, keys", [
    ("beam-thrust", "structure: " + _STRUCTURE % ", colour: red", "parameters.structure.colour",
     "axial_stiffness, bending_stiffness, length, mass_per_length, point_masses, stations"),
    ("beam-thrust", "structure: " + _STRUCTURE % ", point_masses: [{station: 1.0, mass: 2.0, "
     "size: 3}]", "parameters.structure.point_masses[0].size", "mass, rotary_inertia, station"),
    ("spinning-rocket", "stations: [{x: 0.1, CL: 2.0, mode: 1.0, mode_slope: 0.5}]",
     "parameters.stations[0].x", "CL, Cm, arm, mode, mode_slope, name"),
])
def test_an_unknown_key_in_a_structured_value_lists_the_keys(
        work: Path, model: str, parameters: str, where: str, keys: str) -> None:
    analysis, axis = (("critical", "control_gain: {values: [0.5]}") if model == "beam-thrust"
                      else ("boundary", "spin: {values: [0.0]}"))
    (work / "case.yaml").write_text(f"model: {model}\nanalysis: {analysis}\nparameters:\n"
                                    f"  {parameters}\nsweep:\n  {axis}\n")
    _one_line(invoke("validate", "case.yaml"), 2,
              f"{where}: unknown key; expected one of: {keys}")

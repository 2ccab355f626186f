"""Defects the independent verification of issues 10 and 15 found from outside.

Each test is a scenario a hostile user ran with the real CLI after the fixes
of those issues landed: what it did then, what it must do.
"""

from __future__ import annotations

from pathlib import Path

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

"""The README's "From Python" example runs as written (in an empty directory)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"
MARKER = "<!-- tests/unit/test_readme.py runs this block as it is -->"


def _example() -> str:
    text = README.read_text()
    after = text[text.index(MARKER):]
    match = re.search(r"```python\n(.*?)```", after, re.S)
    assert match, "the marked README block is gone"
    return match.group(1)


def test_from_python_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "readme_example"}
    exec(compile(_example(), str(README), "exec"), namespace)  # noqa: S102 - our own README
    study = namespace["study"]
    assert dict(study.sizes) == {"magnus_moment": 3, "spin": 16, "speed": 21}  # type: ignore[attr-defined]
    # the three variants are different vehicles: their maps differ
    growth = study["growth_rate"].values  # type: ignore[index]
    assert not (growth[0] == growth[2]).all()
    printed = capsys.readouterr().out
    assert "magnus_moment" in printed
    # only the figure it saves: the runs themselves wrote nothing
    assert sorted(p.name for p in tmp_path.iterdir()) == ["magnus-0.05.png"]

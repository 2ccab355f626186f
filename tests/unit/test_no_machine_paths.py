"""Code and docs cite the papers by title, never by a development machine's path."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# An absolute path into a home, a scratch or a workspace directory: true of one
# machine only, so it must not appear in what users read or run.
MACHINE_PATH = re.compile(r"(^|[^.\w])/(work|home|root|tmp|farm|Users)/")


def _files() -> list[Path]:
    found = [ROOT / "README.md"]
    for folder, pattern in (("stabmap", "*.py"), ("docs", "*.md")):
        found += sorted((ROOT / folder).rglob(pattern))
    return [path for path in found if path.is_file()]


def test_no_absolute_machine_paths_in_code_or_docs() -> None:
    hits = [f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
            for path in _files()
            for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
            if MACHINE_PATH.search(line)]
    assert not hits, "cite the paper by title, not a machine path:\n" + "\n".join(hits)

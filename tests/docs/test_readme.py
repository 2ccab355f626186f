"""README.md as written: its shell and Python blocks run, in order, and work.

The blocks are extracted from README.md and run in a temporary copy of
``configs/`` (the working directory a fresh clone gives), with the long runs
swapped for small cases by the table below; everything else runs as printed.
The case-file example is the shipped ``configs/beal_fig7.yaml`` verbatim, and
the README states the units of every model.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
BIN = Path(sys.executable).parent  # the venv that runs the tests holds `stabmap`

# What the test runs instead of a README command, and why.
COMMANDS: dict[str, str | None] = {
    # every paper figure takes minutes; the commands after it need these two
    "make figures": "stabmap run configs/beal_fig7.yaml --overwrite --quiet && "
                    "stabmap run configs/beal_fig8.yaml --overwrite --quiet",
    "make test": None,  # the whole suite: this test is part of it
    # needs a running dask.distributed scheduler at that address (docs/cluster.md)
    "stabmap run configs/beal_fig7.yaml --overwrite --scheduler tcp://head:8786": None,
}
# Cases the README runs, shrunk to a few points (the same keys, fewer samples).
SMALL_SWEEPS: dict[str, dict[str, dict[str, float]]] = {
    "beal_fig7.yaml": {"thrust": {"start": 0.5, "stop": 26.5, "num": 3},
                       "forcing_frequency": {"start": 0.05, "stop": 7.0, "num": 24}},
    "beal_fig8.yaml": {"thrust": {"start": 0.5, "stop": 26.5, "num": 3},
                       "forcing_frequency": {"start": 0.05, "stop": 7.0, "num": 24}},
}
BLOCK = re.compile(r"^```(?P<language>\w+)\n(?P<body>.*?)^```$", re.MULTILINE | re.DOTALL)


def _blocks(language: str) -> list[str]:
    return [m["body"] for m in BLOCK.finditer(README.read_text())
            if m["language"] == language]


def _shell_lines() -> list[str]:
    lines = []
    for block in _blocks("sh"):
        for line in block.splitlines():
            command = line.split("  #")[0].split(" # ")[0].strip()
            if command:
                lines.append(command)
    return lines


@pytest.fixture(scope="module")
def clone(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh clone's working directory: configs/ with the small sweeps."""
    work = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "configs", work / "configs")
    for name, sweep in SMALL_SWEEPS.items():
        path = work / "configs" / name
        case = yaml.safe_load(path.read_text())
        assert set(case["sweep"]) == set(sweep), name  # the table follows the case
        case["sweep"] = sweep
        path.write_text(yaml.safe_dump(case, sort_keys=False))
    return work


def _run(command: str, work: Path) -> subprocess.CompletedProcess[str]:
    command = command.replace(".venv/bin/", f"{BIN}/")
    if command.startswith("source ") and command.endswith("/activate"):
        command = "true"  # the PATH below is what activating gives
    environment = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    return subprocess.run(["bash", "-c", command], cwd=work, env=environment,
                          capture_output=True, text=True, timeout=900, check=False)


def test_readme_shell_and_python_blocks_run_in_order(clone: Path) -> None:
    ran = []
    for line in _shell_lines():
        command = COMMANDS.get(line, line)
        if command is None:
            continue
        completed = _run(command, clone)
        assert completed.returncode == 0, (f"README: `{line}` exited "
                                           f"{completed.returncode}:\n{completed.stderr}")
        ran.append(line)
    assert any(line.startswith("stabmap compare") for line in ran)
    assert (clone / "fig7.pdf").is_file()
    for block in _blocks("python"):
        completed = subprocess.run([sys.executable, "-c", block], cwd=clone,
                                   capture_output=True, text=True, timeout=600,
                                   check=False)
        assert completed.returncode == 0, f"README python block:\n{block}\n{completed.stderr}"
    assert (clone / "fig7_growth_rate.png").is_file()  # the xarray snippet draws


def test_every_readme_command_names_a_shipped_file() -> None:
    for line in _shell_lines():
        for name in re.findall(r"configs/[\w.-]+\.yaml", line):
            assert (ROOT / name).is_file(), f"README: `{line}`: {name} is not shipped"


def test_case_file_example_is_the_shipped_fig7_case() -> None:
    examples = _blocks("yaml")
    assert examples, "README has no case-file example"
    assert examples[0] == (ROOT / "configs" / "beal_fig7.yaml").read_text()


def test_readme_states_the_units_of_every_model() -> None:
    from stabmap.models import MODELS

    text = README.read_text()
    units = text[text.index("## Units"):]
    units = units[:units.index("\n## ", 1)]
    for model in MODELS:
        assert f"**{model}**" in units, model

"""The console process keeps the memory its chunks free (glibc's malloc).

A chart's threads allocate and free the same few megabytes per chunk.  With
glibc's dynamic thresholds each free gave the top of the heap back to the
system and the next chunk touched it afresh: 190,000 page faults, 0.7 s of
system time, in a 1,000,000-point chart (docs/performance.md, "Freed memory
kept").  :func:`stabmap.memory.keep_freed_memory` fixes both thresholds in
the console process (:func:`stabmap.cli_run.main`); the Python API leaves a
host program's malloc alone.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from stabmap import cli_run, memory

# 32-bit glibc refuses a 32 MiB heap block: the policy is then not set
GLIBC = memory._glibc() and struct.calcsize("P") == 8
glibc_only = pytest.mark.skipif(not GLIBC, reason="a 64-bit glibc malloc policy")


def _environment(**settings: str) -> dict[str, str]:
    """This environment without the user's malloc settings, plus ``settings``."""
    kept = {name: value for name, value in os.environ.items()
            if not name.startswith("MALLOC_") and name != "GLIBC_TUNABLES"}
    return {**kept, **settings}


# per round: twelve 320 kB arrays touched, then all freed (a chunk's pattern);
# prints the page faults of rounds 2-30, after the first round's own
CHURN = """
import resource, sys
from stabmap import memory
kept = memory.keep_freed_memory() if sys.argv[1] == "kept" else None
import numpy as np
def round_():
    arrays = [np.ones(40_000) for _ in range(12)]
    del arrays
round_()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(29):
    round_()
print(kept, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


# a chart with edges, loci and probe rounds on both threads
CHART = """\
model: beam-thrust
analysis: pulsating
parameters: {modes: 2, control_gain: 1.0, sensor_station: 0.5, thrust_ratio: 0.1,
             longitudinal_frequency: 100.0}
sweep:
  thrust: {start: 0.5, stop: 26.5, num: 12}
  forcing_frequency: {start: 0.05, stop: 7.0, num: 80}
solver: {method: floquet, edge_tolerance: 1.0e-8}
output: {file: chart.h5}
"""


def _churn(mode: str, **settings: str) -> tuple[str, int]:
    done = subprocess.run([sys.executable, "-c", CHURN, mode], capture_output=True,
                          text=True, check=True, env=_environment(**settings))
    kept, faults = done.stdout.split()
    return kept, int(faults)


@glibc_only
def test_freed_chunk_memory_is_reused_not_touched_afresh() -> None:
    _, default_faults = _churn("default")
    kept, kept_faults = _churn("kept")
    assert kept == "True"
    # 29 rounds x 12 arrays x 79 pages when the top of the heap is given back
    assert default_faults > 10_000, f"the default policy churned less: {default_faults}"
    assert kept_faults < default_faults / 20, (kept_faults, default_faults)


@glibc_only
@pytest.mark.parametrize("setting", [
    # glibc's own default values: only the choice is the user's
    {"GLIBC_TUNABLES": "glibc.malloc.tcache_count=7"},
    {"MALLOC_TRIM_THRESHOLD_": "131072"},
    {"MALLOC_MMAP_THRESHOLD_": "131072"},
    {"MALLOC_TOP_PAD_": "131072"},
    {"MALLOC_MMAP_MAX_": "65536"},
], ids=lambda setting: next(iter(setting)))
def test_a_malloc_setting_in_the_environment_wins(setting: dict[str, str]) -> None:
    kept, faults = _churn("kept", **setting)
    assert kept == "False"
    assert faults > 10_000


def test_elsewhere_nothing_is_changed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(memory, "_glibc", lambda: False)
    assert memory.keep_freed_memory() is False


def _without_malloc_settings(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in (*memory.MALLOC_VARIABLES, "GLIBC_TUNABLES"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(memory, "_glibc", lambda: True)


def test_without_the_c_library_s_symbols_the_run_goes_on(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    import ctypes

    def refuse(name: object) -> None:
        raise OSError("dlopen: no symbol table")

    _without_malloc_settings(monkeypatch)
    monkeypatch.setattr(ctypes, "CDLL", refuse)
    assert memory.keep_freed_memory() is False


def test_a_python_without_ctypes_runs_as_it_is(monkeypatch: pytest.MonkeyPatch) -> None:
    _without_malloc_settings(monkeypatch)
    monkeypatch.setitem(sys.modules, "ctypes", None)  # import ctypes: ImportError
    assert memory.keep_freed_memory() is False


def test_the_console_sets_it_before_choosing_a_route(monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    calls: list[bool] = []
    monkeypatch.setattr(cli_run, "keep_freed_memory", lambda: calls.append(True) or True)
    monkeypatch.setattr(sys, "argv", ["stabmap", "--version"])
    with pytest.raises(SystemExit):
        cli_run.main()
    assert calls == [True]
    assert capsys.readouterr().out.strip()


def test_a_shell_completion_request_leaves_malloc_alone(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    calls: list[bool] = []
    monkeypatch.setattr(cli_run, "keep_freed_memory", lambda: calls.append(True) or True)
    monkeypatch.setenv("_STABMAP_COMPLETE", "complete_bash")
    monkeypatch.setenv("COMP_WORDS", "stabmap ")
    monkeypatch.setenv("COMP_CWORD", "1")
    monkeypatch.setattr(sys, "argv", ["stabmap"])
    with pytest.raises(SystemExit):
        cli_run.main()
    assert calls == []


@glibc_only
def test_reused_memory_gives_the_bits_of_fresh_memory(tmp_path: Path) -> None:
    # reused blocks hold old values where fresh pages held zeros; with the
    # thresholds kept, every block is also handed out filled with 0x5a
    # (MALLOC_PERTURB_=165, a debugging setting the policy leaves on): an
    # array read before it is written gives other bits than the default's
    (tmp_path / "chart.yaml").write_text(CHART)
    for label, settings in (("kept", {"MALLOC_PERTURB_": "165"}),
                            ("default", {"GLIBC_TUNABLES": "glibc.malloc.tcache_count=7"})):
        subprocess.run([sys.executable, "-m", "stabmap", "run", "chart.yaml", "-o",
                        f"{label}.h5", "--jobs", "2", "--no-plot", "--quiet"],
                       cwd=tmp_path, check=True, env=_environment(**settings))
    with h5py.File(tmp_path / "kept.h5") as kept, h5py.File(tmp_path / "default.h5") as default:
        assert sorted(kept) == sorted(default)
        assert "unstable_lo" in kept
        for name in kept:  # NaN where NaN: assert_array_equal
            np.testing.assert_array_equal(kept[name][()], default[name][()], name)

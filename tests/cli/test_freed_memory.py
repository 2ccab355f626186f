"""The console process keeps the memory its chunks free (glibc's malloc).

A chart's threads allocate and free the same few megabytes per chunk.  With
glibc's dynamic thresholds each free gave the top of the heap back to the
system and the next chunk touched it afresh: 190,000 page faults, 0.7 s of
system time, in a 1,000,000-point chart (docs/performance.md, "Freed memory
kept").  :func:`stabmap.cli_run.keep_freed_memory` fixes both thresholds in
the console process; the Python API leaves a host program's malloc alone.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from stabmap import cli_run

GLIBC = hasattr(os, "confstr") and "glibc" in (
    os.confstr("CS_GNU_LIBC_VERSION") if "CS_GNU_LIBC_VERSION" in os.confstr_names else "")

# per round: twelve 320 kB arrays touched, then all freed (a chunk's pattern);
# prints the page faults of rounds 2-30, after the first round's own
CHURN = """
import resource, sys
from stabmap import cli_run
kept = cli_run.keep_freed_memory() if sys.argv[1] == "kept" else None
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


def _churn(mode: str, environment: dict[str, str] | None = None) -> tuple[str, int]:
    done = subprocess.run([sys.executable, "-c", CHURN, mode], capture_output=True,
                          text=True, check=True,
                          env={**os.environ, **(environment or {})})
    kept, faults = done.stdout.split()
    return kept, int(faults)


@pytest.mark.skipif(not GLIBC, reason="a glibc malloc policy")
def test_freed_chunk_memory_is_reused_not_touched_afresh() -> None:
    environment = {"GLIBC_TUNABLES": ""}
    _, default_faults = _churn("default", environment)
    kept, kept_faults = _churn("kept", environment)
    assert kept == "True"
    # 29 rounds x 12 arrays x 79 pages when the top of the heap is given back
    assert default_faults > 10_000, f"the default policy churned less: {default_faults}"
    assert kept_faults < default_faults / 20, (kept_faults, default_faults)


@pytest.mark.skipif(not GLIBC, reason="a glibc malloc policy")
def test_a_malloc_setting_in_the_environment_wins() -> None:
    # tcache_count=7 is glibc's own default: only the choice is the user's
    kept, faults = _churn("kept", {"GLIBC_TUNABLES": "glibc.malloc.tcache_count=7"})
    assert kept == "False"
    assert faults > 10_000


def test_elsewhere_nothing_is_changed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cli_run, "_glibc", lambda: False)
    assert cli_run.keep_freed_memory() is False


@pytest.mark.skipif(not GLIBC, reason="a glibc malloc policy")
def test_without_the_c_library_s_symbols_the_run_goes_on(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    import ctypes

    def refuse(name: object) -> None:
        raise OSError("dlopen: no symbol table")

    monkeypatch.setenv("GLIBC_TUNABLES", "")
    monkeypatch.setattr(ctypes, "CDLL", refuse)
    assert cli_run.keep_freed_memory() is False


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


@pytest.mark.skipif(not GLIBC, reason="a glibc malloc policy")
def test_reused_memory_gives_the_bits_of_fresh_memory(tmp_path: Path) -> None:
    # reused blocks hold old values where fresh pages held zeros: an array
    # read before it is written would show here
    (tmp_path / "chart.yaml").write_text(CHART)
    outputs = {}
    for label, tunables in (("kept", ""), ("default", "glibc.malloc.tcache_count=7")):
        output = tmp_path / f"{label}.h5"
        subprocess.run([sys.executable, "-m", "stabmap", "run", "chart.yaml", "-o",
                        str(output), "--jobs", "2", "--no-plot", "--quiet"],
                       cwd=tmp_path, check=True, env={**os.environ, "GLIBC_TUNABLES": tunables})
        with h5py.File(output) as handle:
            outputs[label] = {name: handle[name][()] for name in handle
                              if isinstance(handle[name], h5py.Dataset)}
    assert outputs["kept"].keys() == outputs["default"].keys()
    assert "unstable_lo" in outputs["kept"]
    for name, values in outputs["kept"].items():
        other = outputs["default"][name]
        if values.dtype.kind == "f":
            assert np.array_equal(values, other, equal_nan=True), name
        else:
            assert np.array_equal(values, other), name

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

"""Live processes as Linux's /proc lists them, for the tests that follow a
run's workers (their parent, their process group)."""

from __future__ import annotations

import os

import pytest

from stabmap.api import usable_cores

PARENT, GROUP = 1, 2  # fields of /proc/PID/stat after the command's ")"

# `stabmap run --jobs 2` caps the workers at the usable cores, with a warning
# line: on one core (a 1-CPU runner, taskset -c 0) it runs in process, so a test
# of what happens to the run's worker processes has nothing to test there.
needs_worker_processes = pytest.mark.skipif(
    usable_cores() < 2, reason="one usable core: --jobs 2 is capped to 1 and runs in "
                               "process, without the worker processes this test follows")


def live_processes(field: int, value: int) -> set[int]:
    """Pids of the live processes whose stat ``field`` is ``value`` (zombies
    awaiting their reaper, which a container's init may be slow to be, and
    dead ones do not count)."""
    found = set()
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[field]) == value and fields[0] not in ("Z", "X"):
            found.add(int(entry))
    return found


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie does not)."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False

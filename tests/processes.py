"""Live processes as Linux's /proc lists them, for the tests that follow a
run's workers (their parent, their process group)."""

from __future__ import annotations

import os

PARENT, GROUP = 1, 2  # fields of /proc/PID/stat after the command's ")"


def live_processes(field: int, value: int) -> set[int]:
    """Pids of the live (not zombie) processes whose stat ``field`` is ``value``."""
    found = set()
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[field]) == value and fields[0] != "Z":
            found.add(int(entry))
    return found

"""The machine's own two-core ceiling, for reading a 2-job speed-up.

The same CPU-bound work runs alone and as two concurrent processes that share
nothing; ``2 t_alone / t_pair`` (``t_pair`` the slower of the two) is the
throughput two cores give over one.  2.0 is perfect; a virtual machine whose
cores share a host core, or whose host is busy, gives less, and no program's
2-job speed-up on it can exceed this figure by more than noise.  Two kinds of
work: a pure-Python loop (interpreter, GIL-held code) and small matrix
products (compiled code, BLAS on one thread, like the C kernel's loops).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys

WORK = r"""
import sys, time
import numpy as np
matrix = np.random.default_rng(0).standard_normal((48, 48))
start = time.perf_counter()
if sys.argv[1] == "python":
    total = 0
    for index in range(3_000_000):
        total += index
else:
    for _ in range(4000):
        product = matrix @ matrix
        matrix = product / np.abs(product).max()
print(time.perf_counter() - start)
"""


def _seconds(kind: str, processes: int) -> list[float]:
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    running = [subprocess.Popen([sys.executable, "-c", WORK, kind], stdout=subprocess.PIPE,
                                text=True, env=environment) for _ in range(processes)]
    return [float(process.communicate()[0]) for process in running]


def two_core_ceiling(repeat: int) -> dict[str, tuple[float, float, float]]:
    """Per kind of work, (min, median, max) over ``repeat`` alternations of
    ``2 t_alone / t_pair``."""
    ceilings = {}
    for kind in ("python", "compiled"):
        ratios = sorted(2 * _seconds(kind, 1)[0] / max(_seconds(kind, 2))
                        for _ in range(repeat))
        ceilings[kind] = (ratios[0], statistics.median(ratios), ratios[-1])
    return ceilings


def report(repeat: int) -> None:
    """Print the ceiling (see the module docstring)."""
    print(f"two-core ceiling of this machine (same work alone and as two concurrent "
          f"processes, 2 t_alone / t_pair over {repeat} alternations; 2.00 is perfect):")
    for kind, (low, middle, high) in two_core_ceiling(repeat).items():
        print(f"  {kind} work: min {low:.2f}, median {middle:.2f}, max {high:.2f}")

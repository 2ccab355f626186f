"""The console process's malloc: memory a chart's chunks free is kept for the next.

Set by the console entry point (:func:`stabmap.cli_run.main`) before numpy is
imported; the Python API leaves a host program's malloc as it is.
"""

from __future__ import annotations

import os

# mallopt's parameters (glibc's malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
# a block up to this comes from the heap, where a free keeps it (glibc's
# largest on 64-bit; a 32-bit glibc refuses it, and nothing is changed)
LARGEST_HEAP_BLOCK = 32 << 20
# free memory at the top of a heap (each thread's arena has one) kept for the
# next chunk, not given back
KEPT_FREE_BYTES = 64 << 20
# glibc's own variables for what keep_freed_memory sets: a user's choice
MALLOC_VARIABLES = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TOP_PAD_",
                    "MALLOC_MMAP_MAX_")


def _glibc() -> bool:
    """Whether this process's C library is glibc (``mallopt`` as below)."""
    try:
        return (os.confstr("CS_GNU_LIBC_VERSION") or "").startswith("glibc")
    except (AttributeError, ValueError, OSError):  # not a GNU system
        return False


def keep_freed_memory() -> bool:
    """Fix glibc's malloc thresholds for this process; True where glibc took them.

    A chart's threads allocate and free the same few megabytes for every
    chunk.  glibc's thresholds follow the largest block freed (a 0.3 MB
    array: a heap top over 0.6 MB given back), so every chunk touched its
    memory afresh: 190,000 page faults and 0.7 s of system time in a
    1,000,000-point chart, 10 % of its run (docs/performance.md, "Freed
    memory kept").  Fixed at :data:`LARGEST_HEAP_BLOCK` and
    :data:`KEPT_FREE_BYTES`, the memory is reused; what the heaps keep free
    made the peak resident memory 1-10 % higher (jobs 1 and 2).  For the
    console process only: the Python API leaves a host program's malloc as
    it is.  A ``glibc.malloc`` setting in ``GLIBC_TUNABLES`` or one of
    :data:`MALLOC_VARIABLES` is the user's choice and wins.  Where the C
    library is not glibc, or Python has no ctypes, nothing is changed; a
    malloc preloaded in glibc's place (jemalloc, tcmalloc) ignores them.
    """
    if (not _glibc() or "glibc.malloc." in os.environ.get("GLIBC_TUNABLES", "")
            or any(name in os.environ for name in MALLOC_VARIABLES)):
        return False
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (ImportError, OSError, AttributeError):  # no ctypes or no symbols: as it is
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # mallopt returns 1 on success; the mmap threshold first (the trim
    # threshold alone would also stop the mmap threshold's growth at 128 kB)
    return bool(mallopt(_M_MMAP_THRESHOLD, LARGEST_HEAP_BLOCK)
                and mallopt(_M_TRIM_THRESHOLD, KEPT_FREE_BYTES))

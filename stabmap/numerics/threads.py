"""Threads: one BLAS/LAPACK thread on tiny matrices; threads for compiled kernels.

``threadpoolctl.threadpool_limits`` scans the loaded libraries on every call
(about 4 ms, paid by each of the hundreds of small batches an edge search
evaluates); the controller here scans once per process and only switches.

Compiled kernels that release the GIL (:mod:`stabmap.numerics.floquet_kernel`)
split a large batch over :func:`kernel_threads` threads.  The sweep engine
raises it to its job count while its workers are idle (the edge refinement of
``finalize`` runs in the main process); in a worker it stays 1.  Kernels keep
each point's arithmetic its own, so the count changes the speed, never a bit
of a result.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from typing import Any

from threadpoolctl import ThreadpoolController

_controller: ThreadpoolController | None = None


def single_thread() -> AbstractContextManager[Any]:
    """Context manager: BLAS/LAPACK limited to one thread inside it."""
    global _controller
    if _controller is None:
        _controller = ThreadpoolController()
    return _controller.limit(limits=1)


_kernel_threads = 1


def kernel_threads() -> int:
    """Threads a compiled, GIL-free kernel may use for one batch (default 1)."""
    return _kernel_threads


@contextmanager
def allow_kernel_threads(count: int) -> Iterator[None]:
    """Context manager: compiled kernels may use ``count`` threads inside it."""
    global _kernel_threads
    previous = _kernel_threads
    _kernel_threads = max(1, int(count))
    try:
        yield
    finally:
        _kernel_threads = previous

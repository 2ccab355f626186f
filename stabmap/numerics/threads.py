"""Threads: one BLAS/LAPACK thread on tiny matrices; threads for compiled kernels.

``threadpoolctl.threadpool_limits`` scans the loaded libraries on every call
(about 4 ms, paid by each of the hundreds of small batches an edge search
evaluates); the controller here scans again only after new imports of
extension modules (a BLAS or OpenMP library is loaded only by one) and
otherwise just switches.

Compiled kernels that release the GIL (:mod:`stabmap.numerics.floquet_kernel`)
split a large batch over :func:`kernel_threads` threads.  The sweep engine
raises it to its job count in its own thread while its workers are idle (the
edge refinement of ``finalize`` runs in the main process); in a worker, process
or thread, it stays 1.  Kernels keep
each point's arithmetic its own, so the count changes the speed, never a bit
of a result.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import wraps
from importlib.machinery import EXTENSION_SUFFIXES
from typing import Any, TypeVar

from threadpoolctl import ThreadpoolController

_controller: ThreadpoolController | None = None
_limited: set[str] = set()  # files of the libraries held to one thread now
_scanned_modules = -1  # len(sys.modules) when last checked
_known_modules: set[str] = set()  # their names
_EXTENSIONS = tuple(EXTENSION_SUFFIXES)
# the standard library's extension modules (lib-dynload) link no BLAS
_STANDARD_LIBRARY = os.path.dirname(os.__file__) + os.sep
_limiters: list[Any] = []
_depth = 0
_lock = threading.Lock()


def _new_extension_modules() -> bool:
    """Whether an extension module was imported since the last call.

    Only compiled code outside the standard library brings a BLAS or OpenMP
    library (numpy, scipy, numba's llvmlite); the pure-Python modules a run
    imports lazily (the model's evaluation, numpy.ma) made every next entry
    scan again, 4-11 ms each under the lock, three times in a 12,000-point
    chart.
    """
    global _scanned_modules
    new = set(sys.modules) - _known_modules
    _known_modules.update(new)
    _scanned_modules = len(sys.modules)
    files = (str(getattr(sys.modules.get(name), "__file__", None) or "") for name in new)
    return any(file.endswith(_EXTENSIONS) and not file.startswith(_STANDARD_LIBRARY)
               for file in files)


def _limit_new_libraries() -> None:
    """Hold to one thread every loaded BLAS/OpenMP library not held yet."""
    global _controller
    changed = len(sys.modules) != _scanned_modules and _new_extension_modules()
    if _controller is None or changed:
        _controller = ThreadpoolController()
    new = [library.filepath for library in _controller.lib_controllers
           if library.filepath not in _limited]
    if new:
        selected = (_controller if len(new) == len(_controller.lib_controllers)
                    else _controller.select(filepath=new))
        _limiters.append(selected.limit(limits=1))
        _limited.update(new)


@contextmanager
def single_thread() -> Iterator[None]:
    """Context manager: BLAS/LAPACK limited to one thread inside it.

    Re-entrant and shared by threads: the limit is set by the outermost entry
    and restored by the last exit, so threads evaluating chunks side by side
    never restore it under each other.  A library loaded meanwhile (an
    import: numba brings scipy's own OpenBLAS) is held to one thread at the
    next entry, nested or not, without touching those already held.
    """
    global _depth
    with _lock:
        if _depth == 0 or len(sys.modules) != _scanned_modules:
            _limit_new_libraries()
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                while _limiters:  # the last held first
                    _limiters.pop().restore_original_limits()
                _limited.clear()


_Result = TypeVar("_Result")


def one_blas_thread(function: Callable[..., _Result]) -> Callable[..., _Result]:
    """``function`` run inside :func:`single_thread` (a decorator).

    For work done once outside the engine's limit whose bits must not depend
    on the machine's cores or on the route (console or Python API): a
    structure's finite-element model and its projections.
    """
    @wraps(function)
    def held(*args: Any) -> _Result:
        with single_thread():
            return function(*args)
    return held


def hold_new_libraries() -> None:
    """Inside :func:`single_thread`: hold the libraries an import just loaded.

    Called after a lazy import of a compiled library (``scipy.linalg``): the
    entry scan did not see it, and its first calls inside the limit ran on
    every core, with other bits than the later ones (a structure's first
    free-free modes).  Outside a limit it does nothing.
    """
    with _lock:
        if _depth > 0 and len(sys.modules) != _scanned_modules:
            _limit_new_libraries()


# per thread: the thread that raised it (the run's main thread in finalize)
# splits its batches; worker threads, each already given a share of the
# points, keep 1 and never start threads of their own on top
_kernel_threads = threading.local()


def kernel_threads() -> int:
    """Threads a compiled, GIL-free kernel may use for one batch in this thread (default 1)."""
    return int(getattr(_kernel_threads, "count", 1))


@contextmanager
def allow_kernel_threads(count: int) -> Iterator[None]:
    """Context manager: compiled kernels called from this thread may use
    ``count`` threads inside it (other threads keep their own setting)."""
    previous = kernel_threads()
    _kernel_threads.count = max(1, int(count))
    try:
        yield
    finally:
        _kernel_threads.count = previous

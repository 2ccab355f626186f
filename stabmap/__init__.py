"""stabmap: batch generator of dynamic-stability maps for flight vehicles.

From Python: :func:`stabmap.run`, :func:`stabmap.open_result` and
:func:`stabmap.plot` (see :mod:`stabmap.api`); they are imported on first use,
so that ``import stabmap`` (and ``stabmap --version``) stays fast.
"""

from typing import Any

from stabmap.errors import CaseError, ResultError, SolverError, StabmapError

# The one place the version is written (pyproject.toml reads it from here):
# importlib.metadata would cost every run about 50 ms of imports and a scan
# of sys.path for the distribution.
__version__ = "0.1.0"

__all__ = ["CaseError", "ResultError", "SolverError", "StabmapError", "__version__",
           "open_result", "plot", "run"]

_API = ("run", "open_result", "plot")


def __getattr__(name: str) -> Any:
    if name in _API:
        from stabmap import api

        return getattr(api, name)
    raise AttributeError(f"module 'stabmap' has no attribute {name!r}")

"""scipy's DOP853 tableau (``scipy.integrate._ivp.dop853_coefficients``) without
importing ``scipy.integrate``.

The batched and plain-float DOP853 integrators (:mod:`.batched_ode`,
:mod:`.scalar_ode`) take their coefficients from scipy's own file, so that
they match ``solve_ivp(method="DOP853")`` bit for bit.  Importing it through
its package runs ``scipy/integrate/__init__.py``, which loads quadrature,
``scipy.special``, ``odeint`` and the rest: 0.85-0.9 s of CPU per process
(measured on the project's machine), paid by the run's main process before it
starts the worker pool and by every worker before its first chunk, for two
dozen arrays.  The file itself only imports numpy, so it is executed here on
its own, under a private module name; the arrays are the same numbers (the
same source text evaluated).  Where the file is not found, does not run on
its own or lacks the integrators' names (another scipy layout), the ordinary
import is used, and its error, if any, is scipy's.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

__all__ = ["dop853_coefficients"]

_RELATIVE = Path("integrate") / "_ivp" / "dop853_coefficients.py"
# what the integrators read (batched_ode.py, scalar_ode.py)
_NAMES = ("N_STAGES", "N_STAGES_EXTENDED", "A", "B", "C", "D", "E3", "E5")


def _load() -> ModuleType:
    scipy = importlib.util.find_spec("scipy")  # finds the package, executes nothing
    if scipy is not None and scipy.origin is not None:
        path = Path(scipy.origin).parent / _RELATIVE
        spec = importlib.util.spec_from_file_location(
            "stabmap.numerics._scipy_dop853_coefficients", path)
        if path.is_file() and spec is not None and spec.loader is not None:
            module = importlib.util.module_from_spec(spec)
            try:
                spec.loader.exec_module(module)
            except Exception:  # noqa: BLE001 - not a file that runs alone: scipy's import
                pass
            else:
                if all(hasattr(module, name) for name in _NAMES):
                    return module
    from scipy.integrate._ivp import dop853_coefficients

    return dop853_coefficients


dop853_coefficients = _load()

"""The run's one BLAS limit (stabmap.numerics.threads.single_thread)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

# In a fresh process: scipy's own OpenBLAS, loaded inside the limit by an
# import, is held to one thread at the next entry; pure-Python imports do not
# make the next entry scan the libraries again (4-11 ms each).
PROBE = """
import json, sys
import numpy
import threadpoolctl
from stabmap.numerics import threads
scans = []
original = threadpoolctl.ThreadpoolController.__init__
def counted(self, *args, **kwargs):
    scans.append(1)
    original(self, *args, **kwargs)
threadpoolctl.ThreadpoolController.__init__ = counted
with threads.single_thread():
    import colorsys, difflib, shlex, textwrap  # pure Python, as a model's modules
    with threads.single_thread():
        pure = len(scans)
    import scipy.linalg  # brings its own OpenBLAS (an extension module loads it)
    with threads.single_thread():
        counts = [p["num_threads"] for p in threadpoolctl.threadpool_info()
                  if p["user_api"] == "blas"]
        files = len({p["filepath"] for p in threadpoolctl.threadpool_info()
                     if p["user_api"] == "blas"})
print(json.dumps({"pure": pure, "counts": counts, "files": files}))
"""


def test_library_loaded_meanwhile_is_held_and_pure_imports_do_not_rescan() -> None:
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                          check=True)
    report = json.loads(done.stdout.splitlines()[-1])
    assert report["pure"] == 1, "a pure-Python import made the limit scan again"
    if report["files"] < 2:
        pytest.skip("scipy shares numpy's BLAS here: nothing new is loaded")
    assert set(report["counts"]) == {1}, report

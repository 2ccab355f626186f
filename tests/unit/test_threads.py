"""The run's one BLAS limit (stabmap.numerics.threads.single_thread)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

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


# A structure's free-free modes, the first time (scipy.linalg imported inside
# the limit by that call) and again, printed as the hash of their bits.
MODES = """
import hashlib, sys
import numpy
from stabmap.models import structure
from stabmap.case import load_yaml  # YAML 1.2: 3.0e5 is a number (1.1: a string)
case = load_yaml(open(sys.argv[1]).read())[0]
model = structure.build(structure.Structure.model_validate(case["parameters"]["structure"]))
for _ in range(2):
    omega_sq, shapes = model.free_free_modes(4)
    print(hashlib.sha256(omega_sq.tobytes() + shapes.tobytes()).hexdigest())
"""


def test_structure_modes_have_the_bits_of_one_blas_thread_from_the_first_call() -> None:
    """The first modes of a structure ran on every core (scipy's OpenBLAS was
    loaded inside the limit, after its scan) and differed in round-off from
    the later calls and from a console run (OpenBLAS started with one thread)."""
    case = Path(__file__).resolve().parents[2] / "configs" / "sounding_rocket_pulsating.yaml"
    hashes = {}
    for threads in ("1", "2"):
        environment = {name: value for name, value in os.environ.items()
                       if not name.endswith("_NUM_THREADS")}
        environment["OPENBLAS_NUM_THREADS"] = threads
        done = subprocess.run([sys.executable, "-c", MODES, str(case)], capture_output=True,
                              text=True, check=True, env=environment)
        hashes[threads] = done.stdout.split()
    assert hashes["2"][0] == hashes["2"][1], "the first call's modes differ from the second's"
    assert hashes["2"] == hashes["1"]

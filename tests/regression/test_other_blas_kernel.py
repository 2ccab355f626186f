"""The stored maps hold on another BLAS kernel, not only on the one here.

A green ``test_regression.py`` on the machine that wrote the references proves
little about another machine.  This reruns it in a subprocess under other
OpenBLAS kernels (``OPENBLAS_CORETYPE``: another SIMD width, no FMA) and
checks that the kernel really changed before trusting the pass.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]

PROBE = (
    "import numpy, scipy.linalg\n"
    "from threadpoolctl import threadpool_info\n"
    "import json\n"
    "print(json.dumps(sorted({i.get('architecture', '?') for i in threadpool_info()"
    " if i.get('internal_api') == 'openblas'})))\n"
)


def _openblas_kernels(environment: dict[str, str]) -> list[str]:
    done = subprocess.run([sys.executable, "-c", PROBE], env=environment, cwd=ROOT,
                          capture_output=True, text=True, timeout=120, check=True)
    return list(json.loads(done.stdout.strip().splitlines()[-1]))


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def _kernels_to_try() -> list[str]:
    """Prescott (SSE3, no AVX, no FMA) everywhere on x86-64, plus Sandybridge
    (AVX without FMA) where the CPU has AVX, else Nehalem (SSE4.2)."""
    return ["Prescott", "Sandybridge" if "avx" in _cpu_flags() else "Nehalem"]


def _environment(coretype: str | None) -> dict[str, str]:
    environment = {key: value for key, value in os.environ.items()
                   if key not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    if coretype is not None:
        environment["OPENBLAS_CORETYPE"] = coretype
    return environment


def _forced_environment(coretype: str) -> dict[str, str]:
    """The environment that runs ``coretype``, checked to change the kernel; a skip
    where OpenBLAS is absent or ``coretype`` is this machine's own kernel."""
    native = _openblas_kernels(_environment(None))
    if not native:
        pytest.skip("numpy/scipy are not linked to OpenBLAS here")
    if coretype.lower() in {kernel.lower() for kernel in native}:
        # an Ivy Bridge (AVX, no AVX2) runs Sandybridge, a CPU without AVX may run
        # Nehalem: forcing it changes nothing, and the other coretype still runs
        pytest.skip(f"{coretype} is this machine's own OpenBLAS kernel")
    environment = _environment(coretype)
    forced = _openblas_kernels(environment)
    assert forced and set(forced).isdisjoint(native), (
        f"OPENBLAS_CORETYPE={coretype} did not change the kernel: {native} -> {forced}")
    return environment


@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"),
                    reason="OPENBLAS_CORETYPE names x86-64 kernels")
@pytest.mark.parametrize("coretype", _kernels_to_try())
def test_stored_maps_hold_on_another_blas_kernel(coretype: str) -> None:
    environment = _forced_environment(coretype)
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
         "tests/regression/test_regression.py"],
        env=environment, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, (
        f"under {coretype} the stored maps differ:\n{done.stdout[-4000:]}")


# the sounding rocket of configs/sounding_rocket_pulsating.yaml, 3 modes + end shear
STRUCTURE_ARRAYS = (
    "import json, sys\n"
    "from stabmap.models import structure as st\n"
    "s = st.Structure(length=8.0, stations=[0.0, 1.5, 6.5, 8.0],\n"
    "    bending_stiffness=[3.0e5, 2.5e6, 2.5e6, 1.5e6],\n"
    "    mass_per_length=[12.0, 35.0, 35.0, 25.0],\n"
    "    point_masses=[{'station': 0.8, 'mass': 45.0, 'rotary_inertia': 1.5},\n"
    "                  {'station': 2.0, 'mass': 15.0},\n"
    "                  {'station': 8.0, 'mass': 120.0, 'rotary_inertia': 6.0}])\n"
    "p = st.thrust_projection(s, modes=3)\n"
    "names = ('elastic', 'axial', 'basis')\n"
    "print(json.dumps({name: getattr(p, name).tolist() for name in names}))\n"
)


def _structure_arrays(environment: dict[str, str]) -> dict[str, np.ndarray]:
    done = subprocess.run([sys.executable, "-c", STRUCTURE_ARRAYS], env=environment, cwd=ROOT,
                          capture_output=True, text=True, timeout=300, check=True)
    return {name: np.asarray(value)
            for name, value in json.loads(done.stdout.strip().splitlines()[-1]).items()}


@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"),
                    reason="OPENBLAS_CORETYPE names x86-64 kernels")
@pytest.mark.parametrize("coretype", _kernels_to_try())
def test_structure_galerkin_arrays_hold_on_another_blas_kernel(coretype: str) -> None:
    there = _structure_arrays(_forced_environment(coretype))
    here = _structure_arrays(_environment(None))
    # 1e-9 of each array's largest entry, the stored maps' width: the modes come
    # from an SVD of K's square root and the end-shear function from triangular
    # solves with it (measured 4.6e-11 to 1.7e-10 between Haswell, Sandybridge and
    # Prescott); solves and products with K itself moved them by 6e-8 to 3e-6
    for name, value in here.items():
        scale = np.abs(value).max()
        np.testing.assert_allclose(there[name], value, rtol=0, atol=1e-9 * scale,
                                   err_msg=f"{name} under {coretype}")

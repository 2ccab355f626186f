"""Compiled extensions of stabmap; everything else is in pyproject.toml.

Each extension is optional: without a C compiler ``pip install`` still
succeeds and the code falls back to its numpy route (``make install`` says
so).  The libraries are plain C loaded with ctypes, so they need no Python
headers.  Add a new C source as one more entry of ``EXTENSIONS``.
"""

import platform
import sys

from setuptools import Extension, setup

# portable flags: no -march=native (an install must run on any machine of its
# architecture), no -ffast-math and no fused multiply-adds (results agree with
# the numpy routes to round-off, and alike on every machine)
COMPILE_ARGS = ["-O3", "-std=c11", "-ffp-contract=off"]
LIBM = [] if sys.platform == "win32" else ["m"]
X86_64 = platform.machine().lower() in ("x86_64", "amd64")


def c_extension(name: str, source: str, extra: tuple[str, ...] = (),
                depends: tuple[str, ...] = ()) -> Extension:
    """An optional C library ``name`` (dotted) from ``source``, linked with libm."""
    return Extension(name, [source], extra_compile_args=[*COMPILE_ARGS, *extra],
                     libraries=LIBM, depends=list(depends), optional=True)


EXTENSIONS = [
    # half-period maps of the Floquet analysis (stabmap/numerics/floquet_kernel.py)
    c_extension("stabmap.numerics._floquet_kernel", "stabmap/numerics/_floquet_kernel.c"),
]
if X86_64:
    # the same kernel with 4-double vectors, loaded only where the CPU has AVX2:
    # 1.6-1.7x faster than the SSE2 baseline build, bitwise the same results
    EXTENSIONS.append(c_extension("stabmap.numerics._floquet_kernel_avx2",
                                  "stabmap/numerics/_floquet_kernel_avx2.c", ("-mavx2",),
                                  ("stabmap/numerics/_floquet_kernel.c",)))

setup(ext_modules=EXTENSIONS)

"""A baseline release for the benchmarks: another commit's ``stabmap`` package,
ready to run beside this tree on the same interpreter (``PYTHONPATH``)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def baseline_tree(directory: Path, ref: str, name: str = "baseline") -> Path | None:
    """The ``stabmap`` package of commit ``ref``, unpacked into ``directory / name``.

    Byte-compiled as ``make install`` compiles this tree (with
    ``PYTHONDONTWRITEBYTECODE`` set either would otherwise compile every module
    on every run, 0.1 s), and given this tree's built C kernels where its
    kernel source is the same: a ``git archive`` holds no built library, and
    the baseline would run the numpy route, comparing routes, not algorithms.
    None (and a line saying so) if ``git archive`` fails.
    """
    archive = directory / f"{name}.tar"
    done = subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive),
                           ref, "stabmap"], capture_output=True)
    if done.returncode != 0:
        print(f"  (no baseline: git archive {ref} failed)")
        return None
    with tarfile.open(archive) as tar:
        tar.extractall(directory / name, filter="data")
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(directory / name)],
                   check=True, capture_output=True)
    numerics, ours = directory / name / "stabmap" / "numerics", ROOT / "stabmap" / "numerics"
    sources = sorted(p.name for p in numerics.glob("_floquet_kernel*.c"))
    if sources and all((ours / source).is_file()
                       and (ours / source).read_bytes() == (numerics / source).read_bytes()
                       for source in sources):
        for library in ours.glob("_floquet_kernel*.so"):
            shutil.copy2(library, numerics / library.name)
    elif sources:
        _build_kernels(directory, ref, name)
    return directory / name


def _build_kernels(directory: Path, ref: str, name: str) -> None:
    """Build the baseline's own C kernels (its sources differ from this tree's) with its
    own setup.py, as ``make install`` would; a line says so if that fails."""
    archive = directory / f"{name}_setup.tar"
    done = subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive), ref,
                           "setup.py"], capture_output=True)
    if done.returncode != 0:
        print(f"  (baseline {ref}: no setup.py, its numpy route runs)")
        return
    with tarfile.open(archive) as tar:
        tar.extractall(directory / name, filter="data")
    built = subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace"],
                           cwd=directory / name, capture_output=True, text=True)
    if built.returncode != 0:
        print(f"  (baseline {ref}: its kernels did not build, its numpy route runs)")

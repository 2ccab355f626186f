"""Where and how a figure file is written (not what it shows).

A figure is written in the format its suffix names (``.png``, ``.pdf``,
``.svg``; nothing else) to a temporary file beside it, then renamed over the
target, so the target is either the old file or the whole new figure.  An
existing file is replaced only when it is a figure stabmap made (the image
format its suffix names, written by Matplotlib), and then only when the caller
allows it (``--overwrite``): a result, a case file or any other file is never
touched.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

from stabmap.case import FIGURE_SUFFIXES
from stabmap.errors import CaseError
from stabmap.paths import refuse_non_directory_parents
from stabmap.sweep.checkpoint import fsync_directory, naming, remove_stale_temporaries

__all__ = ["FIGURE_SUFFIXES", "check_figure_target", "is_stabmap_figure", "write_figure"]
# First bytes of each format, as Matplotlib writes it.
_MAGIC = {".png": (b"\x89PNG\r\n\x1a\n",), ".pdf": (b"%PDF-",),
          ".svg": (b"<?xml", b"<svg")}
# Matplotlib names itself in the PNG tEXt chunk and the SVG comment (first
# kilobytes) and in the PDF info dictionary (last kilobytes).
_HEAD_BYTES, _TAIL_BYTES = 4096, 16384


def check_figure_suffix(path: Path, option: str) -> None:
    """Refuse a figure path whose suffix names no format stabmap writes."""
    if path.suffix.lower() not in FIGURE_SUFFIXES:
        raise CaseError(f"{option} {path}: expected a figure path ending in "
                        f"{', '.join(FIGURE_SUFFIXES)}; got {path.suffix or 'no suffix'!r}")


def is_stabmap_figure(path: Path) -> bool:
    """Whether ``path`` is an image of the format its suffix names, made by
    Matplotlib (the only thing that writes stabmap's figures)."""
    magic = _MAGIC.get(path.suffix.lower())
    if magic is None:
        return False
    try:
        with open(path, "rb") as handle:
            head = handle.read(_HEAD_BYTES)
            size = os.fstat(handle.fileno()).st_size
            handle.seek(max(0, size - _TAIL_BYTES))
            tail = handle.read(_TAIL_BYTES)
    except OSError:
        return False
    return head.startswith(magic) and b"matplotlib" in (head + tail).lower()


def check_figure_target(path: Path, option: str, overwrite: bool,
                        overwrite_option: str = "--overwrite") -> None:
    """Refuse, before any work, a figure path that would destroy a file.

    Raises :class:`CaseError` when the suffix names no figure format, the
    path is a directory or anything but a regular file, an existing file is
    not a stabmap figure (a result, a case file, notes), or an existing
    figure would be replaced without ``overwrite``.
    """
    try:
        mode: int | None = os.stat(path).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as error:
        raise CaseError(f"{option} {path}: cannot be checked ({error.strerror}); "
                        "expected a figure path") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise CaseError(f"{option} {path}: is a directory; expected a figure file path "
                        "such as " + str(path / "figure.png"))
    check_figure_suffix(path, option)
    if mode is None:
        return
    if not stat.S_ISREG(mode) or not is_stabmap_figure(path):
        raise CaseError(f"{option} {path}: exists and is not a figure stabmap made; "
                        "expected a new path (it is never replaced)")
    if not overwrite:
        raise CaseError(f"{option} {path}: exists; expected {overwrite_option} to replace it")


def check_figure_path(path: Path, option: str, overwrite: bool,
                      overwrite_option: str = "--overwrite") -> None:
    """:func:`check_figure_target`, and no folder on the way that is a file:
    what ``stabmap plot -o`` and ``stabmap.plot(result, path)`` check first."""
    refuse_non_directory_parents(path, f"{option} {path}")
    check_figure_target(path, option, overwrite, overwrite_option)


def temporary_figure(path: Path) -> Path:
    """Where ``path`` is drawn first: same folder, same suffix (so the format
    is the target's), a name holding the writer's process id."""
    return path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")


def write_figure(draw: Callable[[Any, Path], None], result: Any, path: Path) -> None:
    """Draw ``result`` with ``draw(result, temporary)`` and rename it to ``path``.

    Temporaries of killed writers of ``path`` are removed first; this
    writer's temporary is removed whatever happens.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path.parent, f".{path.stem}.", f".tmp{path.suffix}")
    temporary = temporary_figure(path)
    try:
        with naming(path):  # a full disk's message names the figure
            draw(result, temporary)
        os.replace(temporary, path)
        fsync_directory(path.parent)
    finally:
        temporary.unlink(missing_ok=True)

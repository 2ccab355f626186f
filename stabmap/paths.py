"""Checks of the folders on the way to a path stabmap will write (no heavy imports)."""

from __future__ import annotations

from pathlib import Path

from stabmap.errors import CaseError


def refuse_non_directory_parents(path: Path, where: str) -> None:
    """Refuse a folder on the way to ``path`` that exists as something else.

    ``where`` starts the one-line message (``--output results/a.h5``,
    ``output='results/a.h5'``).  A file there, or a symbolic link to nothing,
    would otherwise fail the folder's creation with an ``OSError`` the caller
    never named.
    """
    for parent in reversed(path.parents):
        if parent.is_symlink() and not parent.exists():
            raise CaseError(f"{where}: {parent} is a symbolic link to nothing; expected a "
                            "folder there")
        if parent.exists() and not parent.is_dir():
            raise CaseError(f"{where}: {parent} exists and is not a directory; expected a "
                            "folder there")

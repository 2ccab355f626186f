"""Finished chunks persisted beside the output, so a killed sweep resumes.

Layout: ``<output>.partial/manifest.json`` (what run the chunks belong to)
and one ``chunk_<index>.npz`` per finished chunk, each written to a temporary
name and renamed, so a chunk file is either whole or absent.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from stabmap.errors import CaseError
from stabmap.sweep.archive import npz_pieces


def partial_directory(output: Path) -> Path:
    """The checkpoint folder of an output file."""
    return output.with_name(output.name + ".partial")


def fsync_directory(directory: Path) -> None:
    """Make a rename in ``directory`` durable."""
    try:
        descriptor = os.open(directory, os.O_RDONLY)
    except OSError:  # some filesystems do not allow opening a directory
        return
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


@contextlib.contextmanager
def naming(path: Path) -> Iterator[None]:
    """Give an ``OSError`` raised inside without a file name (a buffered
    write's ``ENOSPC``) the name of ``path``: the command line's one line
    then says which file could not be written."""
    try:
        yield
    except OSError as error:
        if error.filename is None:
            error.filename = str(path)
        raise


def remove_stale_temporaries(directory: Path, prefix: str, suffix: str) -> None:
    """Delete ``<prefix><pid><suffix>`` files in ``directory`` whose writer
    process is gone (killed while writing); live writers' files are kept, and
    so is anything but a regular file (a folder of that name is not ours)."""
    try:
        names = os.listdir(directory)
    except OSError:
        return
    for name in names:
        if not (name.startswith(prefix) and name.endswith(suffix)):
            continue
        pid_text = name[len(prefix):len(name) - len(suffix)]
        if not pid_text.isdigit() or int(pid_text) == os.getpid():
            continue
        try:
            os.kill(int(pid_text), 0)
        except ProcessLookupError:  # its writer is gone
            with contextlib.suppress(FileNotFoundError):
                if stat.S_ISREG(os.lstat(directory / name).st_mode):
                    os.unlink(directory / name)
        except (PermissionError, OverflowError):  # alive, someone else's / not a pid
            continue


def write_atomic_bytes(path: Path, data: bytes) -> None:
    """Write bytes to ``path`` via a temporary file, fsync and rename."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with naming(path), open(temporary, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
    fsync_directory(path.parent)


MANIFEST = "manifest.json"
# the only names stabmap writes in a checkpoint folder
_CHUNK = re.compile(r"chunk_(\d{6})\.npz")
_TEMPORARY = re.compile(r"\.(?:chunk_\d{6}|manifest\.json)\.\d+\.tmp")


def _foreign_entries(directory: Path) -> list[str]:
    """Entries of a checkpoint folder that stabmap did not write: names it
    never uses, or a name it uses that is not a regular file."""
    foreign = []
    for name in sorted(os.listdir(directory)):
        ours = name == MANIFEST or _CHUNK.fullmatch(name) or _TEMPORARY.fullmatch(name)
        try:
            regular = stat.S_ISREG(os.lstat(directory / name).st_mode)
        except FileNotFoundError:
            continue
        if not ours or not regular:
            foreign.append(name + ("" if regular else " (not a regular file)"))
    return foreign


def _refuse_foreign(directory: Path) -> None:
    """Refuse to touch a checkpoint folder holding what stabmap did not write."""
    try:
        mode = os.lstat(directory).st_mode
    except FileNotFoundError:
        return
    if not stat.S_ISDIR(mode):
        raise CaseError(f"{directory}: exists and is not a checkpoint folder; expected "
                        "it absent or a folder of stabmap's (it is never deleted)")
    foreign = _foreign_entries(directory)
    if foreign:
        shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more"
                                          if len(foreign) > 3 else "")
        raise CaseError(f"{directory}: holds files stabmap did not write ({shown}); "
                        "expected only its checkpoint (move them away: stabmap never "
                        "deletes them)")
    names = os.listdir(directory)
    if MANIFEST not in names and any(_CHUNK.fullmatch(name) for name in names):
        raise CaseError(f"{directory}: holds chunks but no {MANIFEST}, so they cannot be "
                        "shown to be this run's; expected a checkpoint with its manifest "
                        "(move the folder away: stabmap never deletes it)")


def _delete_ours(directory: Path) -> None:
    """Delete what stabmap wrote in a checkpoint folder, then the folder if
    that left it empty; anything else stays."""
    try:
        names = os.listdir(directory)
    except (FileNotFoundError, NotADirectoryError):
        return
    for name in names:
        if name == MANIFEST or _CHUNK.fullmatch(name) or _TEMPORARY.fullmatch(name):
            with contextlib.suppress(FileNotFoundError):
                if stat.S_ISREG(os.lstat(directory / name).st_mode):
                    os.unlink(directory / name)
    try:
        os.rmdir(directory)
    except OSError:  # something else is in it: kept
        pass


_LABELS = {"case_sha256": "the case", "stabmap_version": "the stabmap version",
           "chunk_points": "the chunk size", "points": "the number of grid points",
           "model": "the model", "analysis": "the analysis"}
_SHOWN = 3  # differences named in the message; the rest are counted


def _short(value: Any) -> str:
    text = json.dumps(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _paths(then: Any, now: Any, prefix: str) -> list[str]:
    """Dotted paths where two JSON values differ, with both values."""
    if isinstance(then, dict) and isinstance(now, dict):
        found: list[str] = []
        for key in list(then) + [k for k in now if k not in then]:
            found += _paths(then.get(key), now.get(key), f"{prefix}.{key}" if prefix
                            else str(key))
        return found
    if then == now:
        return []
    return [f"{prefix} ({_short(then)} then, {_short(now)} now)"]


def _differences(stored: dict[str, Any], current: dict[str, Any]) -> list[str]:
    """Human-readable differences between a stored and the current manifest."""
    keys = [key for key in list(stored) + [k for k in current if k not in stored]
            if stored.get(key) != current.get(key)]
    found: list[str] = []
    if "case" in keys and isinstance(stored.get("case"), dict):
        found += _paths(stored["case"], current.get("case"), "")
    for key in keys:
        if key == "case" or (key == "case_sha256" and found):
            continue
        label = _LABELS.get(key, key)
        found.append(f"{label} ({_short(stored.get(key))} then, "
                     f"{_short(current.get(key))} now)")
    if len(found) > _SHOWN:
        found = found[:_SHOWN] + [f"{len(found) - _SHOWN} more"]
    return found


class Checkpoint:
    """The finished chunks of one run."""

    def __init__(self, output: Path, manifest: dict[str, Any]):
        self.directory = partial_directory(output)
        self.manifest = manifest

    def start(self, resume: bool) -> dict[int, dict[str, np.ndarray]]:
        """Prepare the folder; return chunks already finished (on resume).

        A resume refuses, with a :class:`CaseError`, when the stored manifest
        differs from this run's (case, version, solver settings, chunking).
        """
        manifest_path = self.directory / MANIFEST
        _refuse_foreign(self.directory)
        if resume and manifest_path.is_file():
            try:
                stored = json.loads(manifest_path.read_text())
                if not isinstance(stored, dict):
                    raise ValueError("not a mapping")
            except (ValueError, UnicodeDecodeError):
                raise CaseError(f"--resume: {manifest_path} is unreadable, so its chunks "
                                "cannot be matched to this case; expected --overwrite to "
                                "start again") from None
            current = json.loads(json.dumps(self.manifest))  # as it would be stored
            differences = _differences(stored, current)
            if differences:
                raise CaseError(f"--resume: the interrupted run in {self.directory} "
                                f"differs in {'; '.join(differences)}; expected the same "
                                "case, stabmap version and solver settings (or "
                                "--overwrite to discard its chunks)")
            return self._load_chunks()
        _delete_ours(self.directory)
        self.directory.mkdir(parents=True)
        try:
            write_atomic_bytes(manifest_path, json.dumps(self.manifest, sort_keys=True,
                                                         indent=1).encode())
        except BaseException:  # a folder without a manifest holds nothing to resume
            with contextlib.suppress(OSError):
                self.directory.rmdir()
            raise
        return {}

    def _load_chunks(self) -> dict[int, dict[str, np.ndarray]]:
        chunks: dict[int, dict[str, np.ndarray]] = {}
        for name in os.listdir(self.directory):  # the lock makes this run the only
            if _TEMPORARY.fullmatch(name):  # writer: other temporaries are stale
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self.directory / name)
        for file in sorted(self.directory.glob("chunk_*.npz")):
            match = _CHUNK.fullmatch(file.name)
            if match is None:  # refused by start(); never loaded
                continue
            try:
                index = int(match.group(1))
                with np.load(file, allow_pickle=False) as archive:
                    chunks[index] = {name: archive[name] for name in archive.files}
            except Exception:  # noqa: BLE001 - truncated (BadZipFile), empty
                # (EOFError), bit-flipped (CRC) or foreign: recomputed, never fatal
                file.unlink(missing_ok=True)
        return chunks

    def save(self, index: int, values: dict[str, np.ndarray]) -> None:
        """Persist one finished chunk atomically."""
        final = self.directory / f"chunk_{index:06d}.npz"
        temporary = self.directory / f".chunk_{index:06d}.{os.getpid()}.tmp"
        # No fsync: rename is atomic against a killed process, which is the
        # promise; after a machine crash a damaged chunk fails to load and is
        # recomputed.  fsync per chunk cost ~20 % of a fast map's wall time.
        pieces = npz_pieces(values)  # one buffered write: see stabmap.sweep.archive
        try:
            with naming(final), open(temporary, "wb") as handle:
                if pieces is None:
                    np.savez(handle, **values)  # type: ignore[arg-type]
                else:
                    handle.writelines(pieces)
            os.replace(temporary, final)
        finally:  # a full disk leaves no partial temporary behind
            temporary.unlink(missing_ok=True)

    def remove(self) -> None:
        """Delete what this run wrote once the result is published."""
        _delete_ours(self.directory)

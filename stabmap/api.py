"""The Python API: run a case, open a result, draw its figure.

For notebooks and scripts; the command line is a thin layer over the same
functions (``cli -> api -> sweep/store/plots``)::

    import stabmap
    result = stabmap.run("configs/tomita_fig4.yaml")          # an xarray.Dataset
    result = stabmap.run({"model": "spinning-rocket", ...})   # a case as a dict
    stabmap.plot(result)                                     # a matplotlib Figure

Errors are the same as the command line's one-line messages, raised as
exceptions: :class:`stabmap.CaseError` for bad input (a case dict's messages
name the key path, e.g. ``sweep.speed.num``), :class:`stabmap.ResultError`
for a file that is not a stabmap result.
"""

from __future__ import annotations

import contextlib
import copy
import math
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from stabmap.errors import CaseError, ResultError
from stabmap.paths import refuse_non_directory_parents

if TYPE_CHECKING:
    import xarray
    from matplotlib.figure import Figure

    from stabmap.case import Case
    from stabmap.result import Result
    from stabmap.sweep.engine import SweepResult

# What a case dict is called in messages, where a file has "path:line".
DICT_SOURCE = "<case dict>"


# --------------------------------------------------------------------------
# Cases
# --------------------------------------------------------------------------


def _plain(value: Any, location: str, depth: int = 0,
           containing: tuple[int, ...] = ()) -> Any:
    """A case dict's values as YAML-able Python (numpy arrays and scalars too).

    ``containing``: the ids of the dicts and lists that hold ``value`` (a
    value among them is a cycle); ``depth`` their number, at most the YAML
    reader's :data:`~stabmap.case.source.MAX_YAML_DEPTH`.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return _plain(value.item(), location, depth, containing)  # a 0-d array: its scalar
    if isinstance(value, (Mapping, list, tuple, np.ndarray)):
        from stabmap.case.source import MAX_YAML_DEPTH

        where = location or "case"
        if id(value) in containing:
            raise CaseError(f"{DICT_SOURCE}: {where}: holds itself (a cycle); expected a "
                            "tree of values")
        if depth >= MAX_YAML_DEPTH:
            raise CaseError(f"{DICT_SOURCE}: {where}: nested more than {MAX_YAML_DEPTH} "
                            "levels deep; expected a small case")
        inside = containing + (id(value),)
        if isinstance(value, Mapping):
            plain = {}
            for key, item in value.items():
                if not isinstance(key, str):
                    raise CaseError(f"{DICT_SOURCE}: {where}: key {key!r}: expected string "
                                    "keys")
                key = str.__str__(key)  # a str-mixin Enum's str() is its name
                plain[key] = _plain(item, f"{location}.{key}" if location else key,
                                    depth + 1, inside)
            return plain
        return [_plain(item, f"{location}[{index}]", depth + 1, inside)
                for index, item in enumerate(value)]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, Path):
        return str(value)
    # subclasses (np.str_, an IntEnum) as their base type: the YAML dumper
    # represents exact types only
    if isinstance(value, str):
        return str.__str__(value)  # str() of a str-mixin Enum is its member's name
    for kind in (bool, int, float):
        if isinstance(value, kind):
            return kind(value)
    if value is None:
        return value
    raise CaseError(f"{DICT_SOURCE}: {location}: {type(value).__name__} is not a case "
                    "value; expected numbers, strings, lists and dicts")


class _CaseDumper(yaml.SafeDumper):
    """Quotes every string that the case loader (YAML 1.2 numbers) would read
    as something else, so that the stored ``case_yaml`` reads back the same."""


def _case_dumper() -> type[yaml.SafeDumper]:
    if not getattr(_CaseDumper, "_case_resolvers", False):
        from stabmap.case import _CaseLoader

        for first, resolvers in _CaseLoader.yaml_implicit_resolvers.items():
            for tag, pattern in resolvers:
                _CaseDumper.add_implicit_resolver(tag, pattern, [first])
        _CaseDumper._case_resolvers = True  # type: ignore[attr-defined]
    return _CaseDumper


def case_text(case: Mapping[str, Any]) -> str:
    """The YAML text of a case dict, as stored in a result's ``case_yaml``."""
    return yaml.dump(_plain(case, ""), Dumper=_case_dumper(), sort_keys=False,
                     allow_unicode=True)


def load(case: str | os.PathLike[str] | Mapping[str, Any], strict: bool = False) -> Case:
    """Validate a case file path or a case dict exactly as the command line does.

    A dict goes through the same YAML reader as a file (its text is what the
    result stores in ``case_yaml``); its messages name the key path instead of
    a line.  A dict without ``name`` is named ``case``.
    """
    from stabmap.case import load_case, load_yaml, validate_case

    if isinstance(case, Mapping):
        data = dict(case)
        data.setdefault("name", "case")
        text = case_text(data)
        parsed, source = load_yaml(text, DICT_SOURCE)
        source.lines.clear()  # lines of generated text mean nothing to the caller
        return _warned(validate_case(parsed, source, text), strict)
    if isinstance(case, (str, os.PathLike)):
        return _warned(load_case(Path(case)), strict)
    raise CaseError(f"case: {type(case).__name__}; expected a case file path or a dict "
                    "with the case-file schema")


# --------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------


def _warned(case: Case, strict: bool) -> Case:
    """A case leaving a documented validity range: a ``UserWarning`` per
    range, or (``strict``) a :class:`CaseError` naming the first."""
    import warnings

    if strict and case.warnings:
        raise CaseError(f"{case.warnings[0]}; expected values inside it (strict=True)")
    for message in case.warnings:
        warnings.warn(message, UserWarning, stacklevel=3)
    return case


LOCK_MARK = "stabmap: a run holds this lock while it writes the file beside it\n"
"""What a lock file stabmap made holds: a file of another content at the lock's
path is not stabmap's, and is never taken over or deleted."""


def _check_lock_path(lock_path: Path) -> None:
    """Refuse a lock path holding anything but a lock stabmap made (or an
    empty file, as an earlier release or a run killed at once left it)."""
    try:
        mode = os.lstat(lock_path).st_mode
    except FileNotFoundError:
        return
    ours = stat.S_ISREG(mode)
    if ours:
        with open(lock_path, "rb") as handle:
            content = handle.read(len(LOCK_MARK) + 1)
        ours = LOCK_MARK.encode().startswith(content)  # empty, or being written
    if not ours:
        raise CaseError(f"{lock_path}: exists and is not a lock stabmap made; expected no "
                        "file of that name beside the output (it is never replaced)")


def _missing_folders(path: Path) -> list[Path]:
    """The folders on the way to ``path`` that do not exist yet, outermost first."""
    return [parent for parent in reversed(path.parents) if not parent.exists()]


@contextlib.contextmanager
def exclusive(target: Path) -> Iterator[None]:
    """Hold an advisory lock on ``target`` for a whole run.

    A second run on the same output (another terminal, a re-submitted job)
    would otherwise discard or mix the first one's checkpoint.  The kernel
    releases the lock when its holder dies, even by SIGKILL.  Folders made for
    the output are removed again when the run fails and they are still empty
    (a refused run leaves nothing behind).
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no locking
        yield
        return
    made = _missing_folders(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        with _locked(target, fcntl):
            yield
    except BaseException:
        for folder in reversed(made):
            with contextlib.suppress(OSError):  # not empty: kept (a checkpoint)
                folder.rmdir()
        raise


@contextlib.contextmanager
def _locked(target: Path, fcntl: Any) -> Iterator[None]:
    """The lock of :func:`exclusive`, in ``.<name>.lock`` beside ``target``."""
    lock_path = target.with_name(f".{target.name}.lock")
    while True:
        _check_lock_path(lock_path)
        try:
            handle = open(lock_path, "a+")  # noqa: SIM115 - held for the whole run
        except FileNotFoundError:  # a refused run beside this one removed the new folder
            target.parent.mkdir(parents=True, exist_ok=True)
            handle = open(lock_path, "a+")  # noqa: SIM115 - as above
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            raise CaseError(f"{target}: another stabmap run is writing it; expected one "
                            "run per output at a time") from None
        # The holder before us unlinks the path while it still holds the lock;
        # a lock taken on that unlinked inode locks nothing: open again.
        try:
            current = os.stat(lock_path)
        except FileNotFoundError:
            handle.close()
            continue
        opened = os.fstat(handle.fileno())
        if (current.st_dev, current.st_ino) == (opened.st_dev, opened.st_ino):
            break
        handle.close()
    try:
        if opened.st_size == 0:
            handle.write(LOCK_MARK)
            handle.flush()
        yield
    finally:
        lock_path.unlink(missing_ok=True)  # while holding it: see the re-check above
        handle.close()


def usable_cores() -> int:
    """The cores this process may use (the default ``jobs``)."""
    from stabmap.sweep.engine import default_jobs

    return default_jobs()


_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _refuse_foreign_output(target: Path) -> None:
    """Refuse to replace anything but an HDF5 file (a case file, notes, a
    figure): `-o other.yaml --overwrite` replaced another case with HDF5 bytes."""
    head = b""
    try:
        regular = target.is_file()  # before open: a FIFO would block it
        if regular:
            with open(target, "rb") as handle:
                head = handle.read(len(_HDF5_SIGNATURE))
    except OSError as error:
        raise CaseError(f"{target}: cannot be checked ({error.strerror}); expected an "
                        "HDF5 result") from None
    if not regular or head != _HDF5_SIGNATURE:
        raise CaseError(f"{target}: exists and is not an HDF5 result; expected a new path "
                        "or an earlier result (it is never replaced)")


def execute(case: Case, target: Path, *, figure: Path | None = None,
            figure_option: str = "figure", overwrite_option: str = "--overwrite",
            jobs: int | None = None,
            backend: str | None = None, scheduler: Any = None, resume: bool = False,
            overwrite: bool = False, chunk_size: int | None = None,
            progress: Callable[[int, int], None] | None = None,
            progress_stage: Callable[[str, int, int | None], None] | None = None,
            on_stage: Callable[[str, Path], None] | None = None,
            publish: Callable[[SweepResult], None] | None = None) -> SweepResult:
    """Sweep a validated case into ``target`` (HDF5).

    The shared core of :func:`run` and ``stabmap run``: one run per output at
    a time, an existing output or an interrupted run's checkpoint is never
    replaced silently, the file is published atomically and the checkpoint
    removed only after.

    Parameters
    ----------
    figure
        The figure the caller will draw: its path is checked before any work
        (never a result, a case file or another program's file; an existing
        figure only with ``overwrite`` or an interrupted run's ``resume``).
    figure_option
        How messages name ``figure`` (``--output``, ``case.yaml: output.figure``).
    overwrite_option
        How messages name ``overwrite`` (``--overwrite``, ``overwrite=True``).
    progress, progress_stage
        ``progress(points_done, points_total)`` over the grid, then
        ``progress_stage(name, done, total)`` as each later stage starts
        (finalize's own name, ``writing <file>``; ``done`` its steps so far,
        ``total`` None where unknown): what a progress display shows.
    on_stage
        ``on_stage(kind, checkpoint_folder)`` as the run moves on: ``"sweeping"``
        (finished chunks are kept from here on), ``"published"`` (the result
        file is complete).
    publish
        Called with the result inside the run's lock once the file is
        written and the checkpoint removed (the command line draws the
        figure there).
    """
    from stabmap.store import write_result
    from stabmap.sweep.backends import make_executor
    from stabmap.sweep.checkpoint import partial_directory
    from stabmap.sweep.engine import Engine, default_jobs

    if scheduler is not None and jobs is not None:
        raise CaseError("--jobs: the cluster's workers decide the parallelism with "
                        "--scheduler; expected --jobs only without --scheduler")
    with exclusive(target):
        interrupted = (partial_directory(target) / "manifest.json").is_file()
        if target.exists() and not overwrite and not (resume and interrupted):
            hint = ("nothing to resume (no " + str(partial_directory(target)) + "); "
                    if resume else "")
            raise CaseError(f"{target}: exists; {hint}expected --overwrite to replace it"
                            + (" (or --resume to finish the interrupted run in "
                               f"{partial_directory(target)})" if interrupted else ""))
        if target.exists():  # what overwrite or resume would replace
            _refuse_foreign_output(target)
        if interrupted and not (resume or overwrite):
            raise CaseError(f"{partial_directory(target)}: holds the finished chunks of an "
                            "interrupted run; expected --resume to finish it (or "
                            "--overwrite to discard it)")
        if figure is not None:  # never a result, a case file or notes; a figure: overwrite
            from stabmap.plots.files import check_figure_target

            check_figure_target(figure, figure_option, overwrite or (resume and interrupted),
                                overwrite_option)
        stage = on_stage or (lambda kind, folder: None)
        stage("sweeping", partial_directory(target))
        # validated before any worker starts: bad input fails fast
        engine = Engine(case, jobs=jobs, chunk_size=chunk_size, progress=progress,
                        stage=progress_stage)
        if scheduler is None and (backend or "loky") == "loky":
            result = engine.run(target, resume=resume)  # joblib/loky
        else:
            executor = make_executor(backend, jobs or default_jobs(), scheduler)
            try:
                engine.executor = executor
                result = engine.run(target, resume=resume)
            finally:
                executor.close()
        if progress_stage is not None:
            progress_stage(f"writing {target}", 0, None)
        write_result(result, target)
        stage("published", partial_directory(target))
        engine.discard_checkpoint()
        if publish is not None:
            publish(result)
    return result


def quiet_distributed_logs() -> None:
    """Mute distributed's own log handlers (set up when it is imported), for
    the command line: it logs a lost scheduler with tracebacks on stderr, and
    the run reports every failure in one line itself."""
    import logging

    try:
        import distributed  # noqa: F401 - importing it installs the handlers
    except ImportError:  # reported by the backend, in one line
        return
    for handler in logging.getLogger("distributed").handlers:
        handler.setLevel(logging.CRITICAL)


def draw(result_file: Path | Result, figure: Path) -> None:
    """Draw the figure of a stored result (its file, or read) to ``figure``, atomically."""
    import matplotlib

    matplotlib.use("Agg")
    from stabmap.plots import get_plotter
    from stabmap.plots.files import write_figure
    from stabmap.store import read_result

    result = read_result(result_file) if isinstance(result_file, Path) else result_file
    write_figure(get_plotter(result.model, result.analysis), result, figure)


def run(case: str | os.PathLike[str] | Mapping[str, Any], *,
        output: str | os.PathLike[str] | None = None, jobs: int | None = None,
        scheduler: Any = None, resume: bool = False, overwrite: bool = False,
        plot: bool = False, backend: str | None = None,
        strict: bool = False, chunk_size: int | None = None) -> xarray.Dataset:
    """Run a case and return its result as an :class:`xarray.Dataset`.

    Parameters
    ----------
    case
        A case file path, or a dict with the case-file schema (numpy arrays and
        scalars allowed as values), validated exactly as a file is.
    output
        HDF5 file to write (and keep).  None: nothing is written except
        temporary checkpoints, removed when the run returns or raises (a
        process killed by a signal leaves them in the system's temporary
        folder).  The case's own ``output`` section is never used here (it is
        the command line's).
    jobs
        Local worker processes (default: the usable cores).
    scheduler
        ``"tcp://HOST:PORT"`` of a dask.distributed scheduler, or a
        ``distributed.Client``: the chunks run on that cluster.
    resume
        Finish the interrupted run of ``output`` (needs ``output``).
    overwrite
        Replace an existing ``output``.
    plot
        Also draw the figure beside ``output`` (``.png``; needs ``output``).
    backend
        ``"loky"`` (default) or ``"dask"`` (a local dask cluster of ``jobs``
        workers, unless ``scheduler`` is given).
    strict
        A value outside the range a model's data are documented for is a
        :class:`CaseError` (default: a ``UserWarning``).
    chunk_size
        Grid points per chunk, as ``--chunk-size`` (default: up to 2048, at
        least 16 chunks).  Results do not depend on it; a ``resume`` must use
        the interrupted run's.

    Returns
    -------
    xarray.Dataset
        Dims, coordinates, ``units``/``long_name`` and root attributes as in
        the file (loaded into memory; no file stays open).

    Raises
    ------
    stabmap.CaseError
        Bad input: the message names the file and line, or the dict's key path.
    """
    validated = load(case, strict=strict)
    if chunk_size is not None and (isinstance(chunk_size, (bool, np.bool_)) or not isinstance(
            chunk_size, (int, np.integer)) or chunk_size < 1):
        raise CaseError(f"chunk_size={chunk_size!r}: expected an integer >= 1 (or None: up "
                        "to 2048 points, at least 16 chunks), as --chunk-size")
    chunk_size = None if chunk_size is None else int(chunk_size)
    if output is None:
        if resume:
            raise CaseError("resume=True: an in-memory run has no checkpoint to resume; "
                            "expected output= (the interrupted run's file)")
        if plot:
            raise CaseError("plot=True: an in-memory run writes no file; expected output= "
                            "(or stabmap.plot(result) for a Figure)")
        directory = Path(tempfile.mkdtemp(prefix="stabmap-"))
        try:
            target = directory / f"{validated.name}.h5"
            execute(validated, target, jobs=jobs, backend=backend, scheduler=scheduler,
                    chunk_size=chunk_size)
            return open_result(target)
        finally:
            shutil.rmtree(directory, ignore_errors=True)
    from stabmap.case import FIGURE_SUFFIXES, check_derived_names

    target = Path(output)
    named = f"output={str(target)!r}"
    check_derived_names(target, "output=")
    if target.is_dir():
        raise CaseError(f"{named}: is a directory; expected a file path")
    if target.suffix.lower() in FIGURE_SUFFIXES:  # as the command line's -o
        raise CaseError(f"{named}: a figure's name; expected an HDF5 path such as "
                        "results/name.h5")
    refuse_non_directory_parents(target, named)
    figure = target.with_suffix(".png") if plot else None
    execute(validated, target, figure=figure, figure_option="plot=True:",
            overwrite_option="overwrite=True", jobs=jobs, backend=backend,
            scheduler=scheduler, resume=resume, overwrite=overwrite, chunk_size=chunk_size,
            publish=None if figure is None else (lambda result: draw(target, figure)))
    return open_result(target)


# --------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------


def open_result(path: str | os.PathLike[str], part: str | None = None) -> xarray.Dataset:
    """Read a stabmap HDF5 result into memory as an :class:`xarray.Dataset`.

    Values, dtypes and attributes are as stored: no masking, scaling or
    time decoding (an ``elapsed_time`` in seconds stays a float).

    ``part``: None, the whole file; ``"grid"``, the variables whose dimensions
    are exactly the sweep axes (``to_dataframe()`` gives one row per grid
    point); ``"products"``, every other variable (per-mode or per-sample
    arrays, located edges, loci, overlays, branches) and every coordinate no
    grid variable uses: the two parts are the whole file.  See docs/files.md.
    """
    import xarray

    from stabmap.store import PARTS, select_part

    if part is not None and part not in PARTS:
        raise ResultError(f"part={part!r}: expected one of {', '.join(PARTS)} or None")

    file = Path(path)
    if not file.is_file():
        raise ResultError(f"{file}: no such result file")
    try:
        with xarray.open_dataset(file, engine="h5netcdf", mask_and_scale=False,
                                 decode_times=False, decode_timedelta=False) as dataset:
            loaded = dataset.load()
    except (OSError, ValueError) as error:
        raise ResultError(f"{file}: cannot open as a stabmap result "
                          f"({str(error).splitlines()[0][:120]})") from None
    for key in ("model", "analysis", "case_normalised"):
        if key not in loaded.attrs:
            raise ResultError(f"{file}: root attribute {key!r} missing; expected a "
                              "stabmap result")
    return select_part(loaded, part, file)


def _attribute(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray) and value.dtype.kind in "OSU":
        return [v.decode() if isinstance(v, bytes) else str(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _number(value: Any) -> Any:
    if value in ("inf", "-inf"):
        return math.inf if value == "inf" else -math.inf
    return value


def as_result(dataset: xarray.Dataset) -> Result:
    """The plotting layer's :class:`~stabmap.result.Result` of a Dataset."""
    import json

    from stabmap.result import Result

    result = Result()
    result.attrs = {key: _attribute(value) for key, value in dataset.attrs.items()}
    for key in ("model", "analysis", "case_normalised"):
        if key not in result.attrs:
            raise ResultError(f"dataset: attribute {key!r} missing; expected a stabmap "
                              "result (stabmap.run or stabmap.open_result)")
    for name, variable in list(dataset.coords.items()) + list(dataset.data_vars.items()):
        result.data[str(name)] = np.asarray(variable.values)
        result.dims[str(name)] = tuple(str(dim) for dim in variable.dims)
        result.variable_attrs[str(name)] = {key: _attribute(value)
                                            for key, value in variable.attrs.items()}
    normalised = json.loads(result.attrs["case_normalised"])
    result.axes = tuple(normalised.get("axes", result.attrs.get("axes", ())))
    result.parameters = {key: _number(value) for key, value in
                         copy.deepcopy(normalised["parameters"]).items()}
    result.attrs["solver"] = normalised.get("solver", {})
    return result


def plot(result: xarray.Dataset | str | os.PathLike[str],
         path: str | os.PathLike[str] | None = None, *,
         overwrite: bool = False) -> Figure:
    """Draw the figure of a result (a Dataset or a result file); never recomputes.

    Parameters
    ----------
    result
        What :func:`run` or :func:`open_result` returned, or an HDF5 path.
    path
        Also write the figure there, in the format its suffix names (``.png``,
        ``.pdf``, ``.svg``).  As ``stabmap plot -o``: never onto a file that
        is not a figure stabmap made (a result, a case file, notes).
    overwrite
        Replace an existing stabmap figure at ``path``.

    Returns
    -------
    matplotlib.figure.Figure
        A bare Figure (no pyplot state): displayed by a notebook as it is.
    """
    from stabmap import plots

    if path is not None:  # before any work, as `stabmap plot -o`
        from stabmap.plots.files import check_figure_path

        check_figure_path(Path(path), "path", overwrite, "overwrite=True")
    if isinstance(result, (str, os.PathLike)):
        from stabmap.store import read_result

        loaded = read_result(Path(result))
    else:
        loaded = as_result(result)
    if path is not None:  # the file exactly as `stabmap plot` writes it
        draw(loaded, Path(path))
    return plots.draw(loaded)

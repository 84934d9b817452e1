"""Atomic file output: a result file is either complete or absent; a run's folder, all or nothing.

Each writer writes a temporary file in the target's directory and renames it
over the target (``os.replace`` is atomic on POSIX and Windows), so an
interrupted run never leaves a half-written file or destroys an older one.

The output rules every command follows (:func:`check_output`, before anything is
computed): never write over an input; an existing output file or a non-empty output
folder is refused unless ``--force``. :func:`output_folder` writes a run's files into
a temporary folder beside the target and moves it into place when all are written.
"""

from __future__ import annotations

import contextlib
import csv
import enum
import functools
import io
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # matplotlib is imported by whoever makes the figure, not by every writer
    from matplotlib.figure import Figure

__all__ = [
    "MAX_JSON_BYTES",
    "OutputConflict",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output",
    "file_mode",
    "folder_mode",
    "jsonable",
    "output_folder",
    "read_json",
    "save_figure",
    "write_csv",
    "write_json",
]


@functools.cache
def _umask() -> int:
    """The process umask (read once: os.umask can only be read by setting it; it is restored at once)."""
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Permissions of a new result file: ``0o666`` less the process umask (read once, at the first write)."""
    return 0o666 & ~_umask()


def folder_mode() -> int:
    """Permissions of a new output folder: ``0o777`` less the process umask."""
    return 0o777 & ~_umask()


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return the path.

    Parameters
    ----------
    path : str or os.PathLike
        The file (its folder is made).
    data : bytes
        The content.

    Returns
    -------
    Path
        The path written.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.chmod(tmp, file_mode())  # mkstemp makes 0600; results are ordinary files
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The file (its folder is made).
    text : str
        The content.

    Returns
    -------
    Path
        The path written.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples, enums and non-finite floats to JSON values (NaN, inf -> None).

    An enum member becomes its ``label`` (its name if it has none), not its integer value.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numpy values, enums and scalars.

    Returns
    -------
    object
        The same structure in plain JSON types.

    Examples
    --------
    >>> import numpy as np
    >>> jsonable({"a": np.arange(3), "b": (1.5, float("nan")), "c": np.float64(2.0)})
    {'a': [0, 1, 2], 'b': [1.5, None], 'c': 2.0}
    """
    if isinstance(obj, enum.Enum):
        return getattr(obj, "label", obj.name)
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The file (its folder is made).
    obj : object
        Anything :func:`jsonable` converts.

    Returns
    -------
    Path
        The path written.
    """
    return atomic_write_text(path, json.dumps(jsonable(obj), indent=2) + "\n")


def write_csv(path: str | os.PathLike[str], header: Sequence[str], rows: Iterable[Sequence[Any]]) -> Path:
    """Write a CSV table atomically (floats in full precision, None as empty).

    Parameters
    ----------
    path : str or os.PathLike
        The file (its folder is made).
    header : sequence of str
        Column names.
    rows : iterable of sequence
        One sequence of values per row.

    Returns
    -------
    Path
        The path written.
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in row])
    return atomic_write_text(path, buf.getvalue())


def save_figure(fig: Figure, stem: str | os.PathLike[str], *, formats: Sequence[str] = ("png", "svg")) -> list[Path]:
    """Save ``fig`` as ``stem.<fmt>`` for each format, atomically; return the paths.

    Parameters
    ----------
    fig : Figure
        A matplotlib figure.
    stem : str or os.PathLike
        Path without the suffix.
    formats : sequence of str, keyword-only
        File formats, e.g. ``("png", "svg")``.

    Returns
    -------
    list of Path
        The paths written, one per format.
    """
    out = []
    for fmt in formats:
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=120)
        out.append(atomic_write_bytes(Path(f"{stem}.{fmt}"), buf.getvalue()))
    return out


# ----------------------------------------------------------------------------- output rules


class OutputConflict(ValueError):
    """An output path that is refused: it would replace an input or an earlier result, or cannot be one."""


def _resolved(path: str | os.PathLike[str]) -> Path:
    return Path(os.path.abspath(os.path.expanduser(path)))


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def check_output(
    text: str | os.PathLike[str] | None,
    *,
    folder: bool,
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    force: bool = False,
    keep: bool = False,
    option: str = "--out",
) -> Path:
    """Check an output path before anything is computed; return it.

    The rules (one :class:`OutputConflict` line each, naming the path):

    - the path is not empty and not ``-`` (no command writes its results to stdout through ``--out``
      unless it says so itself and handles ``-`` before calling this);
    - every existing folder above it is a folder (not a regular file);
    - a ``folder`` output is not an existing file, a file output not an existing folder;
    - it is not an input and (a folder) holds no input: never, ``force`` or not;
    - an existing file, or a non-empty folder, is refused unless ``force``;
    - ``force`` never replaces the current folder, the home folder or a folder holding either;
    - the nearest existing folder above it can be written in.

    Parameters
    ----------
    text : str or path-like
        The path given (e.g. ``--out``).
    folder : bool
        Whether the output is a folder (else a file).
    inputs : iterable of path-like or None
        The files the run reads (None entries are skipped).
    force : bool
        Replace an existing output (``--force``).
    keep : bool
        An existing output is the command's own to continue (``sweep --resume``): not refused here.
    option : str
        The option named in the messages.

    Returns
    -------
    Path
        ``Path(text)``.
    """
    shown = repr(str(text)) if text is not None else "''"
    if text is None or str(text).strip() in ("", "-"):
        what = "a folder" if folder else "a file"
        why = "is empty" if text is None or not str(text).strip() else "is not stdout here (this command writes files)"
        raise OutputConflict(f"{option} {shown} {why}; give {what} name")
    path = Path(text)
    target = _resolved(path)
    for above in path.expanduser().parents:  # as given, so that the message names what the user typed
        if above.exists():
            if not above.is_dir():
                raise OutputConflict(f"{option} {shown}: {str(above)!r} is a file, not a directory")
            if not os.access(above, os.W_OK | os.X_OK):
                raise OutputConflict(f"{option} {shown}: cannot write in {str(above)!r} (permission denied)")
            break
    if folder and target.exists() and not target.is_dir():
        raise OutputConflict(f"{option} {shown} is a file, not a directory")
    if not folder and target.is_dir():
        raise OutputConflict(f"{option} {shown} is a directory; give a file name")
    for source in inputs:
        if source is None or not Path(source).exists():
            continue
        src = _resolved(source)
        same = target.exists() and os.path.samefile(src, target)
        if same or (folder and _inside(src, target)):
            where = "is" if same else "holds"
            raise OutputConflict(f"{option} {shown} {where} the input {str(source)!r}; write the output elsewhere")
    if keep or not target.exists() or (target.is_dir() and not any(target.iterdir())):
        return path
    if not force:
        what = "holds files of an earlier run" if folder else "exists"
        raise OutputConflict(f"{option} {shown} {what}; --force replaces it")
    if folder:
        here = {_resolved(Path.cwd()), _resolved(Path.home())}
        if any(_inside(h, target) for h in here):
            raise OutputConflict(
                f"{option} {shown} is or holds the current or home folder; --force replaces only a run's folder"
            )
    return path


@contextlib.contextmanager
def output_folder(target: str | os.PathLike[str], *, force: bool = False) -> Iterator[Path]:
    """Write a run's outputs into a temporary folder and move it to ``target`` when the block ends.

    The temporary folder (``.NAME.*.partial``) lies beside ``target``; on an exception
    (Ctrl-C included) it is removed and ``target`` is left as it was. On success an
    earlier ``target`` (empty, or any with ``force``) is moved aside, the new folder
    renamed into its place, and the earlier one deleted: the earlier results are never
    destroyed before the new ones are complete.

    Parameters
    ----------
    target : path-like
        The output folder (checked by :func:`check_output` first).
    force : bool
        Replace a non-empty ``target``.

    Yields
    ------
    Path
        The temporary folder to write into.
    """
    final = Path(target)
    parent = _resolved(final).parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial", dir=parent))
    try:
        os.chmod(tmp, folder_mode())  # mkdtemp makes 0700; outputs are ordinary folders
        yield tmp
        _commit(tmp, final, force=force)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _commit(tmp: Path, final: Path, *, force: bool) -> None:
    """Move ``tmp`` to ``final``, replacing an empty ``final`` (any with ``force``) only once ``tmp`` is complete."""
    old = None
    if final.is_dir():
        if any(final.iterdir()) and not force:  # filled by someone else while this run computed
            raise OutputConflict(f"--out {str(final)!r} holds files of an earlier run; --force replaces it")
        old = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".old", dir=tmp.parent))
        os.rename(final, old / final.name)
    try:
        os.rename(tmp, final)
    except BaseException:
        if old is not None:
            os.rename(old / final.name, final)
            shutil.rmtree(old, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


MAX_JSON_BYTES = 256 * 2**20
"""Largest JSON input read, bytes (256 MiB: the toolkit's own files are at most a few MB)."""


def read_json(path: str | os.PathLike[str], what: str) -> Any:
    """The parsed JSON of the ``what`` file at ``path``; a :class:`ValueError` of one line if it is not one.

    Refused, each naming the file: unreadable, larger than :data:`MAX_JSON_BYTES`, not UTF-8 (a
    binary file), not JSON, or nested too deep for the parser (a ``RecursionError`` otherwise).

    Parameters
    ----------
    path : str or os.PathLike
        The file to read (UTF-8 JSON, at most :data:`MAX_JSON_BYTES` bytes).
    what : str
        What the file holds (``"design"``, ``"bound"``), named in the error messages.

    Returns
    -------
    Any
        The parsed value, as :func:`json.loads` returns it (dict, list, str, int,
        float, bool or None); not checked against any schema.

    Raises
    ------
    ValueError
        One line naming the file, for each refusal above.
    """
    name = f"{what} file {str(path)!r}"
    try:
        size = Path(path).stat().st_size
        if size > MAX_JSON_BYTES:
            raise ValueError(f"{name} is {size / 2**20:.0f} MiB; at most {MAX_JSON_BYTES / 2**20:.0f} MiB")
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"cannot read {name}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{name} is not text (not UTF-8): not a JSON file") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{name} is not JSON: {exc}") from None
    except RecursionError:
        raise ValueError(f"{name} is nested too deeply to be a {what} file") from None

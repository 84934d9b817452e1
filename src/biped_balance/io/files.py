"""Atomic file output: a result file is either complete or absent.

Each writer writes a temporary file in the target's directory and renames it
over the target (``os.replace`` is atomic on POSIX and Windows), so an
interrupted run never leaves a half-written file or destroys an older one.
"""

from __future__ import annotations

import csv
import enum
import functools
import io
import json
import math
import os
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # matplotlib is imported by whoever makes the figure, not by every writer
    from matplotlib.figure import Figure

__all__ = [
    "MAX_JSON_BYTES",
    "atomic_write_bytes",
    "atomic_write_text",
    "file_mode",
    "jsonable",
    "read_json",
    "save_figure",
    "write_csv",
    "write_json",
]


@functools.cache
def file_mode() -> int:
    """Permissions of a new result file: ``0o666`` less the process umask (read once, at the first write)."""
    # os.umask can only be read by setting it; it is restored at once.
    mask = os.umask(0o077)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return the path."""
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
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples, enums and non-finite floats to JSON values (NaN, inf -> None).

    An enum member becomes its ``label`` (its name if it has none), not its integer value.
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
    """Write ``obj`` as indented JSON atomically."""
    return atomic_write_text(path, json.dumps(jsonable(obj), indent=2) + "\n")


def write_csv(path: str | os.PathLike[str], header: Sequence[str], rows: Iterable[Sequence[Any]]) -> Path:
    """Write a CSV table atomically (floats in full precision, None as empty)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in row])
    return atomic_write_text(path, buf.getvalue())


def save_figure(fig: Figure, stem: str | os.PathLike[str], *, formats: Sequence[str] = ("png", "svg")) -> list[Path]:
    """Save ``fig`` as ``stem.<fmt>`` for each format, atomically; return the paths."""
    out = []
    for fmt in formats:
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=120)
        out.append(atomic_write_bytes(Path(f"{stem}.{fmt}"), buf.getvalue()))
    return out


MAX_JSON_BYTES = 256 * 2**20
"""Largest JSON input read, bytes (256 MiB: the toolkit's own files are at most a few MB)."""


def read_json(path: str | os.PathLike[str], what: str) -> Any:
    """The parsed JSON of the ``what`` file at ``path``; a :class:`ValueError` of one line if it is not one.

    Refused, each naming the file: unreadable, larger than :data:`MAX_JSON_BYTES`, not UTF-8 (a
    binary file), not JSON, or nested too deep for the parser (a ``RecursionError`` otherwise).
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

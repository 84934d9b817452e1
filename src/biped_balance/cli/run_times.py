"""The measured run times that ``--help`` states, and the rounding rule every stated time follows.

The times come from ``benchmarks/commands.py``, which writes the small table
``biped_balance/data/run_times.json`` (shipped with the package); nothing here states a time by
hand.  The table is read only when a help text is formatted, with the standard library alone, so
``--help`` stays fast.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Any

TABLE = Path(__file__).resolve().parent.parent / "data" / "run_times.json"
"""The packaged table: per command its command line, wall time (s) and where it was measured."""

MINUTES_FROM = 90.0
"""Times from this many seconds on are stated in minutes."""

CACHES = {"warm": "warm caches", "cold": "cold caches", "as found": "no warm-up run"}
"""How each cache state of a measurement (``warm``, ``cold``, ``as found``) is written."""


def format_seconds(seconds: float) -> str:
    """A run time to two significant figures: seconds under 90 s, minutes from there.

    Parameters
    ----------
    seconds : float
        Wall-clock time, s (> 0).

    Returns
    -------
    str
        ``"9.9 s"``, ``"30 s"``, ``"2.5 min"``, ``"12 min"``.

    Examples
    --------
    >>> format_seconds(9.94), format_seconds(30.4), format_seconds(152.0), format_seconds(725.0)
    ('9.9 s', '30 s', '2.5 min', '12 min')
    """
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"a run time must be finite and > 0 s (got {seconds!r})")
    value, unit = (seconds, "s") if seconds < MINUTES_FROM else (seconds / 60.0, "min")
    rounded = float(f"{value:.2g}")  # two significant figures (9.96 -> 10, not 10.0)
    decimals = max(0, 1 - math.floor(math.log10(rounded)))
    return f"{rounded:.{decimals}f} {unit}"


@functools.cache
def table(path: Path = TABLE) -> dict[str, Any]:
    """The packaged table's ``commands`` (empty when the file is missing or unreadable)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    commands = data.get("commands") if isinstance(data, dict) else None
    return commands if isinstance(commands, dict) else {}


def note(command: str, path: Path = TABLE) -> str | None:
    """The sentence ``biped-balance COMMAND --help`` ends with, or ``None`` when it has no measurement.

    Parameters
    ----------
    command : str
        The subcommand's name (``"bound"``).
    path : Path
        The table (default: the packaged one).

    Returns
    -------
    str or None
        E.g. ``"Run time: `biped-balance bound --out bound-output` took 2.5 min (AMD EPYC, 2 cores,
        2026-12-22, load 3.1, warm caches; benchmarks/commands.py)."``
    """
    entry = table(path).get(command)
    if not isinstance(entry, dict):
        return None
    try:
        took = format_seconds(float(entry["wall_s"]))
        caches = CACHES.get(entry["caches"], f"caches {entry['caches']}")
        where = f"{entry['machine']}, {entry['date']}, load {float(entry['load']):.2g}, {caches}"
        return f"Run time: `{entry['command']}` took {took} ({where}; benchmarks/commands.py)."
    except (KeyError, TypeError, ValueError):
        return None

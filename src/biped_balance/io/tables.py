"""Table cells: the one formatter every Markdown report uses for a value."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["MISSING", "cell"]

MISSING = "—"
"""What a missing value (None) shows as."""

Cell = float | int | str | bool | np.number | np.bool_ | Sequence["Cell"] | None


def cell(value: Cell, spec: str = ".4g") -> str:
    """One table cell.

    Parameters
    ----------
    value : float, int, str, bool, None, or a sequence of them
        Floats (also numpy floats) are formatted with ``spec``; integers and
        strings as they are; booleans as yes/no; None as :data:`MISSING`; a
        list or tuple as its cells joined by " / ".
    spec : str
        A format spec for floats, e.g. ``".4g"`` (default), ``".3f"``, ``"+.1f"``.

    Returns
    -------
    str
        The formatted cell.

    Examples
    --------
    >>> cell(0.123456), cell([1.0, 2.5], ".2f"), cell(None), cell(True)
    ('0.1235', '1.00 / 2.50', '—', 'yes')
    """
    if value is None:
        return MISSING
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, list | tuple):
        return " / ".join(cell(v, spec) for v in value)
    if isinstance(value, float | np.floating):
        return format(value, spec)
    return str(value)

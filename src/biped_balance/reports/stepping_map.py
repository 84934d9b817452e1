"""The strategy-selection map of ``biped-balance stepping``: its figure and its section of ``stepping.md``.

The map itself is computed by :func:`biped_balance.studies.stepping.selection.selection_map`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from biped_balance.studies.stepping.selection import STRATEGY_CLASSES, InPlaceLimits, SelectionMap

__all__ = ["COLORS", "map_section", "plot_selection_map"]

COLORS = ("#2c7bb6", "#abd9e9", "#ffffbf", "#fdae61", "#f4a582", "#d7191c")
"""One colour per :data:`~biped_balance.studies.stepping.selection.STRATEGY_CLASSES` entry."""


def map_section(maps: Sequence[SelectionMap], in_place: Sequence[InPlaceLimits]) -> list[str]:
    """The map's section of ``stepping.md``: how it is made, and each region's upper impulse per height (lines).

    Parameters
    ----------
    maps : sequence of SelectionMap
        The selection maps, forward and backward.
    in_place : sequence of InPlaceLimits
        The in-place limits the maps were made from (the first names their source).

    Returns
    -------
    list of str
        Markdown lines, starting with an empty line: the heading, the method, a table row per
        direction and height (upper impulse of each region, N·s; height, m) and the caveats.
    """
    lines = [
        "",
        "## Strategy-selection map (stepping-map.png)",
        "",
        "The least strategy that recovers each push, after the push-recovery diagrams of Maki and McIlroy (1997) "
        f"and Stephens (2007). In place: {in_place[0].source}. Stepping: the pendulum's closed forms "
        "(foot+torque). "
        "Upper impulse of each region per height, N·s:",
        "",
        "| direction | height (m) | ankle | ankle+hip | one step | two steps | more steps |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in maps:
        for h, th in zip(m.heights, m.thresholds, strict=True):
            lines.append(
                f"| {'forward' if m.direction > 0 else 'backward'} | {h:.3f} | {' | '.join(f'{v:.3f}' for v in th)} |"
            )
    lines += [
        "",
        "A region is empty where the one before reaches further (a robot that recovers in place need not step). "
        "The pendulum ignores the angular momentum the push gives the trunk, the swing leg's mass and the CoM's "
        "drop during the step; the in-place limits are those of today's controllers, not bounds.",
    ]
    return lines


def plot_selection_map(maps: Sequence[SelectionMap], *, trunk_height: float | None = None, ax: Any = None) -> Figure:
    """The strategy regions over signed impulse (backward < 0 < forward) and push height.

    Each region lies between the upper limits of the class below and its own,
    drawn through the computed heights (markers) and linear between them;
    ``trunk_height`` (m) is marked when given.

    Parameters
    ----------
    maps : sequence of SelectionMap
        The selection maps (a backward map is drawn at negative impulse).
    trunk_height : float or None
        Height of the trunk's CoM above the ankle, m, drawn as a dotted line; None: not drawn.
    ax : matplotlib.axes.Axes or None
        Axes to draw into; None: a new 9 x 5.5 in figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (that of ``ax`` when given).
    """
    if ax is None:
        fig = Figure(figsize=(9, 5.5), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.get_figure()
    reach = 1.1 * max(float(m.thresholds.max()) for m in maps)
    for m in maps:
        d = m.direction
        edges = np.column_stack([np.zeros(m.heights.size), m.thresholds, np.full(m.heights.size, reach)])
        for j, color in enumerate(COLORS):
            ax.fill_betweenx(m.heights, d * edges[:, j], d * edges[:, j + 1], color=color, lw=0)
        for j in range(m.thresholds.shape[1]):
            ax.plot(d * m.thresholds[:, j], m.heights, color="k", lw=0.6, marker=".", ms=3)
    ax.axvline(0.0, color="k", lw=0.8)
    if trunk_height is not None:
        ax.axhline(trunk_height, color="k", ls=":", lw=0.8)
        ax.annotate("trunk CoM", (-reach, trunk_height), xytext=(3, 3), textcoords="offset points", fontsize=8)
    ax.set_xlim(-reach, reach)
    ax.set_xlabel("impulse (N·s): backward < 0 < forward")
    ax.set_ylabel("push height above the ankle (m)")
    ax.set_title("Strategy-selection map, NAO (in place: simulated controllers; stepping: LIP capturability)")
    ax.legend(
        handles=[Patch(color=c, label=n) for c, n in zip(COLORS, STRATEGY_CLASSES, strict=True)],
        loc="upper right",
        fontsize=8,
    )
    return fig

"""``biped-balance basin``: the recoverable region of a strategy over a 2-D grid, as files and a figure.

The map is computed by :func:`biped_balance.studies.search.basin.compute`; this module
times it (:func:`run`), summarises it (:func:`render`), draws it
(:func:`plot_basin`) and writes ``basin.npz``, ``basin.csv``, ``basin.json``
and the figure (:func:`write`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure

from biped_balance.control.strategies import Strategy, StrategySettings
from biped_balance.io.files import atomic_write_bytes, save_figure, write_csv, write_json
from biped_balance.model.events import OUTCOME_LABELS
from biped_balance.model.params import TwoLinkParams
from biped_balance.studies.search.basin import UNITS, BasinMap, compute

__all__ = ["BasinReport", "plot_basin", "render", "run", "write"]

COLORS = ("#2ca02c", "#ff7f0e", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22")


@dataclass(frozen=True, eq=False)
class BasinReport:
    """A basin map and how long it took.

    Attributes
    ----------
    map : BasinMap
    elapsed_s : float
        Wall time of the computation, s.
    """

    map: BasinMap
    elapsed_s: float


def run(
    params: TwoLinkParams,
    strategy: Strategy,
    *,
    axes: tuple[str, str] = ("q1", "q2"),
    ranges: tuple[tuple[float, float], tuple[float, float]] | None = None,
    grid: tuple[int, int] = (41, 41),
    settings: StrategySettings | None = None,
) -> BasinReport:
    """Compute the map (:func:`biped_balance.studies.search.basin.compute`, same arguments) and time it.

    Parameters
    ----------
    params : TwoLinkParams
        Body parameters.
    strategy : Strategy
        The balance strategy simulated at every grid point.
    axes : tuple of str
        The two grid axes: a pair of states (``q1``, ``q2`` rad; ``dq1``, ``dq2`` rad/s) in
        state order, or ``("impulse", "height")`` (N·s, m).
    ranges : tuple of tuple of float or None
        ``((x_min, x_max), (y_min, y_max))`` in the axes' units; None: the default ranges.
    grid : tuple of int
        Points per axis ``(nx, ny)``, each >= 2.
    settings : StrategySettings or None
        Simulation and controller settings; None: the defaults.

    Returns
    -------
    BasinReport
        The map and the wall time of its computation, s.

    Raises
    ------
    ParameterError
        Unknown axes, a grid under 2x2 or too large, an empty or non-finite range, a push
        height off the robot.
    """
    start = time.perf_counter()
    basin = compute(params, strategy, axes=axes, ranges=ranges, grid=grid, settings=settings)
    return BasinReport(basin, time.perf_counter() - start)


def render(report: BasinReport) -> str:
    """One line: strategy, axes, recovered share and area, grid, time.

    Parameters
    ----------
    report : BasinReport
        A computed map.

    Returns
    -------
    str
        The line, ending in a newline.
    """
    b = report.map
    nx, ny = b.grid
    return (
        f"{b.strategy} over {','.join(b.axes)}: recovered {100 * b.recovered_fraction:.1f} % of "
        f"{nx}x{ny} points (area {b.recovered_area:.4g}) in {report.elapsed_s:.1f} s\n"
    )


def plot_basin(basin: BasinMap, *, ax: Any = None) -> Figure:
    """Outcome map: recovered and each failure type by colour.

    Parameters
    ----------
    basin : BasinMap
        The map to draw.
    ax : matplotlib.axes.Axes or None
        Axes to draw into; None: a new 7 x 5.5 in figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the map (that of ``ax`` when given).
    """
    if ax is None:
        fig = Figure(figsize=(7, 5.5), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.get_figure()
    cmap = ListedColormap(COLORS[: len(OUTCOME_LABELS)])
    norm = BoundaryNorm(np.arange(len(OUTCOME_LABELS) + 1) - 0.5, cmap.N)
    x, y = basin.x_values, basin.y_values
    # rasterized: a 100x100 map written as 10^4 SVG paths takes seconds
    ax.pcolormesh(x, y, basin.outcome, cmap=cmap, norm=norm, shading="nearest", rasterized=True)
    present = sorted(set(np.unique(basin.outcome).tolist()))
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color=COLORS[k], label=OUTCOME_LABELS[k]) for k in present], fontsize=7, loc="upper right")
    ax.set_xlabel(f"{basin.axes[0]} ({UNITS[basin.axes[0]]})")
    ax.set_ylabel(f"{basin.axes[1]} ({UNITS[basin.axes[1]]})")
    ax.set_title(f"{basin.strategy}: recovered {100 * basin.recovered_fraction:.1f} % of the grid")
    return fig


def write(report: BasinReport, out: str | Path) -> list[Path]:
    """Write ``basin.npz``, ``basin.csv``, ``basin.json`` and the figure (PNG, SVG) into ``out``.

    Parameters
    ----------
    report : BasinReport
        A computed map.
    out : str or Path
        Output folder; created if needed. Each file is written atomically.

    Returns
    -------
    list of Path
        The files written: the arrays, the per-point table, the summary, then ``basin.png``
        and ``basin.svg``.
    """
    import io

    basin = report.map
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    np.savez(
        buf,
        x_values=basin.x_values,
        y_values=basin.y_values,
        outcome=basin.outcome,
        return_time=basin.return_time,
        event_time=basin.event_time,
        outcome_names=np.array(OUTCOME_LABELS),
        axes=np.array(basin.axes),
    )
    paths = [atomic_write_bytes(out / "basin.npz", buf.getvalue())]
    X, Y = np.meshgrid(basin.x_values, basin.y_values)
    rows = (
        [float(a), float(b), int(c), OUTCOME_LABELS[int(c)], None if np.isnan(r) else float(r)]
        for a, b, c, r in zip(X.ravel(), Y.ravel(), basin.outcome.ravel(), basin.return_time.ravel(), strict=True)
    )
    paths.append(write_csv(out / "basin.csv", [*basin.axes, "outcome", "outcome_name", "return_time"], rows))
    summary = {
        "strategy": basin.strategy,
        "axes": basin.axes,
        "recovered_fraction": basin.recovered_fraction,
        "recovered_area": basin.recovered_area,
        "counts": {OUTCOME_LABELS[k]: int(np.count_nonzero(basin.outcome == k)) for k in range(len(OUTCOME_LABELS))},
        "settings": _settings(basin),
    }
    paths.append(write_json(out / "basin.json", summary))
    paths += save_figure(plot_basin(basin), out / "basin")
    return paths


def _settings(basin: BasinMap) -> dict[str, Any]:
    s = basin.settings
    return {
        "params": basin.params.as_dict(),
        "duration": s.duration,
        "dt": s.dt,
        "band": s.band,
        "criteria": s.criteria.as_dict(),
        "R": s.R,
        "Q": list(s.Q),
        "grid": list(basin.grid),
    }

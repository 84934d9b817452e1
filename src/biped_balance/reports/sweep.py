"""``biped-balance sweep``: run a spec, then summarise and plot the table it fills.

:func:`run` fills the sweep folder (:func:`biped_balance.studies.sweep.runner.run_sweep`)
and finds the best point per metric; :func:`render` is the Markdown summary;
:func:`write` adds ``results.csv``, ``summary.md`` and the figures to the folder.

Figures (one per numeric metric): with two or more numeric grid axes of at
least three values, maps of the metric over the first two (one panel per value
of the others, at most four); with one, the metric against it (one line per
value of the others);
with sampled axes only, the metric against each.  Axis ``marks`` (e.g. the
golden section 1/(1+φ)) are drawn as dashed lines.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from biped_balance.io.files import atomic_write_text, save_figure
from biped_balance.io.tables import MISSING, cell
from biped_balance.studies.sweep.evaluate import metric_columns
from biped_balance.studies.sweep.executor import ExecutorKind
from biped_balance.studies.sweep.runner import SweepRun, run_sweep
from biped_balance.studies.sweep.spec import METRICS, Axis, SweepSpec, axis_marks

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["BestPoint", "SweepReport", "best_points", "plot_metric", "render", "run", "write"]

_LABELS = {
    "return_time": "return time (s)",
    "peak_ankle_torque": "peak ankle torque (N·m)",
    "peak_hip_torque": "peak hip torque (N·m)",
    "push_forward": "recoverable push forward (N·s)",
    "push_backward": "recoverable push backward (N·s)",
    "basin_area": "basin area",
    "basin_fraction": "basin fraction",
    "spectral_abscissa": "spectral abscissa (rad/s)",
    "spectral_radius": "spectral radius (rad/s)",
}
_LOWER_IS_BETTER = {"return_time", "peak_ankle_torque", "peak_hip_torque", "spectral_abscissa", "spectral_radius"}


@dataclass(frozen=True)
class BestPoint:
    """Where one metric does best: ``metric``, its ``value`` there and the axes' values ``at`` (name, value)."""

    metric: str
    value: float
    at: tuple[tuple[str, float | str], ...]


@dataclass(frozen=True, eq=False)
class SweepReport:
    """A finished (or partly finished) sweep.

    Attributes
    ----------
    spec : SweepSpec
    run : SweepRun
        What the runner did; ``run.frame`` holds every finished point (None if none finished).
    best : tuple of BestPoint
        Per numeric metric with a finite value, the best point.
    """

    spec: SweepSpec
    run: SweepRun
    best: tuple[BestPoint, ...]


def run(
    spec: SweepSpec,
    out: str | Path,
    *,
    executor: ExecutorKind | str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = True,
) -> SweepReport:
    """Run the sweep into the folder ``out`` (see :func:`biped_balance.studies.sweep.runner.run_sweep`).

    Parameters
    ----------
    spec : SweepSpec
        The sweep: axes, metrics, settings.
    out : str or Path
        Output folder (created; an existing one must hold the same spec, and needs ``resume``).
    executor : str
        ``"local"`` (processes on this machine) or ``"dask"``.
    scheduler : str or None
        ``tcp://host:port`` of a running Dask scheduler (``dask`` only); None: start a LocalCluster.
    workers : int or None
        LocalCluster worker processes; None: the executor's default.
    resume : bool
        Continue an existing folder of this spec: its finished chunks are kept, the rest computed.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    SweepReport
        The spec, what the runner did (its table of finished points, or None) and the best
        point per numeric metric.

    Raises
    ------
    SpecError
        A bad executor choice, or an output folder that cannot be used.
    """
    result = run_sweep(
        spec, out, executor=executor, scheduler=scheduler, workers=workers, resume=resume, progress=progress
    )
    best = best_points(spec, result.frame) if result.frame is not None else ()
    return SweepReport(spec, result, best)


def numeric_columns(spec: SweepSpec) -> list[str]:
    """The metric columns holding numbers (all but ``event``).

    Parameters
    ----------
    spec : SweepSpec
        The sweep (its metrics).

    Returns
    -------
    list of str
        Column names of the results table, in the metrics' order.
    """
    return [c for c in metric_columns(spec.metrics) if c != "event"]


def best_points(spec: SweepSpec, frame: pd.DataFrame) -> tuple[BestPoint, ...]:
    """Per numeric metric, the point that does best (lowest or highest as the metric says).

    Parameters
    ----------
    spec : SweepSpec
        The sweep (its axes and metrics).
    frame : pandas.DataFrame
        The results table: a column per axis and per metric column, a row per point.

    Returns
    -------
    tuple of BestPoint
        One per numeric metric with a finite value: the lowest return time, torque and
        spectral values, the highest of the others, with the axes' values there.
    """
    out = []
    axes = [a.name for a in spec.axes]
    for col in numeric_columns(spec):
        values = frame[col].to_numpy(dtype=float)
        if not np.isfinite(values).any():
            continue
        i = int(np.nanargmin(values) if col in _LOWER_IS_BETTER else np.nanargmax(values))
        out.append(BestPoint(col, float(values[i]), tuple((a, frame[a].iloc[i]) for a in axes)))
    return tuple(out)


def render(report: SweepReport) -> str:
    """A short Markdown summary: counts, ranges and the best point per metric.

    Parameters
    ----------
    report : SweepReport
        A finished (or partly finished) sweep.

    Returns
    -------
    str
        The Markdown of ``summary.md``, ending in a newline (a short note when no chunk finished).
    """
    spec, run, frame = report.spec, report.run, report.run.frame
    if frame is None:
        return f"# Sweep `{spec.name}`\n\nNo chunk finished; failures: {run.failed}\n"
    errors = int((frame["error"] != "").sum())
    lines = [
        f"# Sweep `{spec.name}`",
        "",
        f"{len(frame)} of {spec.n_points} points; {errors} with errors; chunks: {run.computed} computed, "
        f"{run.skipped} already done, {len(run.failed)} failed; {run.elapsed:.1f} s. Spec hash `{spec.hash[:12]}`.",
        "",
        "| metric | min | median | max | best at |",
        "|---|---|---|---|---|",
    ]
    best = {b.metric: b for b in report.best}
    for col in numeric_columns(spec):
        v = frame[col].to_numpy(dtype=float)
        if col not in best:
            lines.append(f"| {col} |" + f" {MISSING} |" * 4)
            continue
        where = ", ".join(f"{k}={cell(val)}" for k, val in best[col].at)
        stats = " | ".join(cell(float(x)) for x in (np.nanmin(v), np.nanmedian(v), np.nanmax(v)))
        lines.append(f"| {col} | {stats} | {where} |")
    if "event" in frame:
        counts = frame["event"].value_counts()
        lines += ["", "Nominal-trial outcomes: " + ", ".join(f"{k or 'error'} {int(n)}" for k, n in counts.items())]
    lines += ["", "Metrics: " + "; ".join(f"`{m}`: {METRICS[m]}" for m in spec.metrics)]
    return "\n".join(lines) + "\n"


def _title(rest: list[Axis], combo: tuple[Any, ...]) -> str:
    return ", ".join(f"{x.name}={cell(v)}" for x, v in zip(rest, combo, strict=True))


def _select(frame: pd.DataFrame, rest: list[Axis], combo: tuple[Any, ...]) -> pd.DataFrame:
    sel = np.ones(len(frame), dtype=bool)
    for axis, v in zip(rest, combo, strict=True):
        sel &= (frame[axis.name] == v).to_numpy()
    return frame[sel]


def _grid_axes(spec: SweepSpec) -> tuple[list[Axis], list[Axis]]:
    """(grid axes, those of them that are numeric with at least 3 values: map or line axes)."""
    grid = [a for a in spec.axes if not a.sampled]
    numeric = [a for a in grid if len(a.values) >= 3 and all(isinstance(v, float) for v in a.values)]
    return grid, numeric


def plot_metric(spec: SweepSpec, frame: pd.DataFrame, metric: str, *, ax: Any = None) -> Figure:
    """One figure of ``metric`` over the sweep's axes (see the module docstring).

    Parameters
    ----------
    spec : SweepSpec
        The sweep (its axes and their marks).
    frame : pandas.DataFrame
        The results table.
    metric : str
        A numeric metric column of ``frame``.
    ax : matplotlib.axes.Axes or None
        Axes to draw into (maps: only the first panel); None: a new pyplot figure (the caller
        closes it).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (that of ``ax`` when given).
    """
    import matplotlib.pyplot as plt

    _, numeric = _grid_axes(spec)
    if len(numeric) >= 2:
        return _plot_maps(spec, frame, metric, ax=ax)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
    else:
        fig = ax.figure
    draw: Callable[..., None] = _plot_lines if len(numeric) == 1 else _plot_scatter
    draw(spec, frame, metric, ax)
    ax.set_ylabel(_LABELS.get(metric, metric))
    ax.grid(alpha=0.3)
    return fig


def _plot_maps(spec: SweepSpec, frame: pd.DataFrame, metric: str, *, ax: Any) -> Figure:
    """Maps over the first two numeric grid axes, one panel per value of the others (at most four)."""
    import matplotlib.pyplot as plt

    grid, numeric = _grid_axes(spec)
    xa, ya = numeric[0], numeric[1]
    rest = [a for a in grid if a not in (xa, ya)]
    combos = list(itertools.product(*(a.values for a in rest)))[:4]
    if ax is None:
        fig, axs = plt.subplots(1, len(combos), figsize=(4.6 * len(combos), 4.0), squeeze=False, layout="constrained")
        axes_list = list(axs[0])
    else:
        fig, axes_list, combos = ax.figure, [ax], combos[:1]
    values = frame[metric].to_numpy(dtype=float)
    finite = np.isfinite(values).any()
    lo, hi = (np.nanmin(values), np.nanmax(values)) if finite else (0.0, 1.0)
    marks = axis_marks(spec)
    xi = {v: i for i, v in enumerate(xa.values)}
    yi = {v: i for i, v in enumerate(ya.values)}
    for a, combo in zip(axes_list, combos, strict=True):
        sub = _select(frame, rest, combo)
        Z = np.full((len(ya.values), len(xa.values)), np.nan)
        for xv, yv, zv in zip(sub[xa.name], sub[ya.name], sub[metric], strict=True):
            Z[yi[yv], xi[xv]] = zv
        mesh = a.pcolormesh(xa.values, ya.values, Z, shading="nearest", vmin=lo, vmax=hi, cmap="viridis")
        for m in marks.get(xa.name, ()):
            a.axvline(m, color="w", ls="--", lw=1)
        for m in marks.get(ya.name, ()):
            a.axhline(m, color="w", ls="--", lw=1)
        if np.isfinite(Z).any():
            best = np.nanargmin(Z) if metric in _LOWER_IS_BETTER else np.nanargmax(Z)
            r, c = np.unravel_index(best, Z.shape)
            a.plot(xa.values[c], ya.values[r], marker="*", color="r", ms=12, ls="none", label="best")
            a.legend(loc="upper right", fontsize=8)
        a.set_xlabel(xa.name)
        a.set_ylabel(ya.name)
        a.set_title(_title(rest, combo) or spec.name, fontsize=9)
    fig.colorbar(mesh, ax=axes_list, label=_LABELS.get(metric, metric))
    return fig


def _plot_lines(spec: SweepSpec, frame: pd.DataFrame, metric: str, ax: Any) -> None:
    """The metric against the one numeric grid axis, one line per value of the others."""
    grid, numeric = _grid_axes(spec)
    xa = numeric[0]
    rest = [a for a in grid if a is not xa]
    for combo in itertools.product(*(a.values for a in rest)):
        sub = _select(frame, rest, combo).sort_values(xa.name)
        ax.plot(sub[xa.name], sub[metric], marker="o", ms=3, label=_title(rest, combo) or metric)
    if xa.kind == "logspace":
        ax.set_xscale("log")
    for m in axis_marks(spec).get(xa.name, ()):
        ax.axvline(m, color="k", ls="--", lw=1)
    ax.set_xlabel(xa.name)
    ax.legend(fontsize=8)


def _plot_scatter(spec: SweepSpec, frame: pd.DataFrame, metric: str, ax: Any) -> None:
    """The metric against the first sampled axis (or the first grid axis)."""
    grid, _ = _grid_axes(spec)
    a0 = ([a for a in spec.axes if a.sampled] or grid)[0]
    ax.scatter(frame[a0.name], frame[metric], s=10)
    if a0.log:
        ax.set_xscale("log")
    for m in axis_marks(spec).get(a0.name, ()):
        ax.axvline(m, color="k", ls="--", lw=1)
    ax.set_xlabel(a0.name)


def write(report: SweepReport, out: str | Path | None = None, *, figures: bool = True) -> list[Path]:
    """``results.csv``, ``summary.md`` and one PNG per numeric metric, in ``out`` (default: the sweep folder).

    Nothing is written when no chunk finished; no figure for a spec without axes (one point)
    or while points are missing.

    Parameters
    ----------
    report : SweepReport
        A finished (or partly finished) sweep.
    out : str or Path or None
        Output folder; None: the sweep's own folder. Each file is written atomically.
    figures : bool
        Also write the figures (``<metric>.png``, one per numeric metric with a finite value).

    Returns
    -------
    list of Path
        The files written (empty when no chunk finished).
    """
    import matplotlib.pyplot as plt

    spec, frame = report.spec, report.run.frame
    if frame is None:
        return []
    folder = Path(out) if out is not None else report.run.folder
    written = [atomic_write_text(folder / "results.csv", frame.to_csv(index=False))]
    written.append(atomic_write_text(folder / "summary.md", render(report)))
    if figures and spec.axes and len(frame) == spec.n_points:
        for col in numeric_columns(spec):
            if not np.isfinite(frame[col].to_numpy(dtype=float)).any():
                continue
            fig = plot_metric(spec, frame, col)
            written += save_figure(fig, folder / f"{col}", formats=("png",))
            plt.close(fig)
    return written

"""The metrics of many points, in a handful of batches; a point's failure is data.

Fixed-gain designs run together on the compiled kernel; a policy design (MPC,
capture point) runs alone on the policy loop
(:func:`biped_balance.sim.policy_loop.run_closed_loop`: one design per batch).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from biped_balance.control.analysis import DesignError, loop_spectrum
from biped_balance.control.law import Controller
from biped_balance.control.strategies import StrategySettings
from biped_balance.model.events import OUTCOME_LABELS, outcome_codes
from biped_balance.model.linearize import linearize
from biped_balance.model.params import ParameterError, model_error_draws, perturbed_params
from biped_balance.sim.policy_loop import Policy, run_closed_loop
from biped_balance.studies.search.basin import state_grid
from biped_balance.studies.search.push import push_limits
from biped_balance.studies.sweep.points import PointDesign, point_design
from biped_balance.studies.sweep.spec import SpecError, SweepSpec, TrialSpec

__all__ = ["DESIGN_ERRORS", "evaluate_points", "metric_columns"]


def metric_columns(metrics: Sequence[str]) -> list[str]:
    """Column names the metrics produce, in order.

    Parameters
    ----------
    metrics : sequence of str
        Metric names of a sweep spec (``peak_torque`` gives two columns, ankle and hip;
        ``basin_area`` gives ``basin_area`` and ``basin_fraction``; any other its own name).

    Returns
    -------
    list of str
        The column names.

    Examples
    --------
    >>> metric_columns(["return_time", "peak_torque", "basin_area"])
    ['return_time', 'peak_ankle_torque', 'peak_hip_torque', 'basin_area', 'basin_fraction']
    """
    cols: list[str] = []
    for m in metrics:
        if m == "peak_torque":
            cols += ["peak_ankle_torque", "peak_hip_torque"]
        elif m == "basin_area":
            cols += ["basin_area", "basin_fraction"]
        else:
            cols.append(m)
    return cols


@dataclass(frozen=True, eq=False)
class _Batch:
    designs: list[PointDesign]
    trial: TrialSpec


def _laws(designs: Sequence[PointDesign], repeat: int = 1) -> list[Controller] | Policy:
    """Each design's law ``repeat`` times (fixed gains), or the one policy of a one-design batch."""
    if len(designs) == 1 and not isinstance(designs[0].controller, Controller):
        return designs[0].controller
    return [d.controller for d in designs for _ in range(repeat)]


def _nominal(b: _Batch, settings: StrategySettings) -> dict[str, np.ndarray]:
    res = run_closed_loop(
        [d.params for d in b.designs],
        _laws(b.designs),
        np.array([d.x0 for d in b.designs]),
        duration=b.trial.duration,
        dt=b.trial.dt,
        pushes=[d.push for d in b.designs],
        criteria=settings.criteria,
        band=b.trial.band,
        period=b.trial.period,
    )
    codes = outcome_codes(res.event, res.recovered)
    return {
        "return_time": np.where(res.recovered, res.return_time, np.nan),
        "event": np.array([OUTCOME_LABELS[int(c)] for c in codes], dtype=object),
        "peak_ankle_torque": res.peak_torque[:, 0],
        "peak_hip_torque": res.peak_torque[:, 1],
    }


def _basin(b: _Batch, settings: StrategySettings) -> dict[str, np.ndarray]:
    t = b.trial
    (xlo, xhi), (ylo, yhi) = t.basin_ranges
    nx, ny = t.basin_grid
    _, _, grid = state_grid(t.basin_axes, t.basin_ranges, t.basin_grid)
    nd, n = len(b.designs), nx * ny
    res = run_closed_loop(
        [d.params for d in b.designs for _ in range(n)],
        _laws(b.designs, n),
        np.tile(grid, (nd, 1)),
        duration=t.duration,
        dt=t.dt,
        criteria=settings.criteria,
        band=t.band,
        period=t.period,
    )
    count = res.recovered.reshape(nd, n).sum(axis=1)
    cell = (xhi - xlo) / (nx - 1) * (yhi - ylo) / (ny - 1)
    return {"basin_area": count * cell, "basin_fraction": count / n}


def _push(b: _Batch, settings: StrategySettings) -> dict[str, np.ndarray]:
    t = b.trial
    heights = {d.limit_height for d in b.designs}
    fwd = np.full(len(b.designs), np.nan)
    bwd = np.full(len(b.designs), np.nan)
    for h in sorted(heights):
        idx = [i for i, d in enumerate(b.designs) if d.limit_height == h]
        limits = push_limits(
            [b.designs[i].params for i in idx],
            [b.designs[i].controller for i in idx],
            [h],
            settings=settings,
            max_impulse=t.max_impulse,
            grid=t.push_grid,
            refine=t.push_refine,
            period=t.period,
        )
        for i, lim in zip(idx, limits, strict=True):
            fwd[i], bwd[i] = lim[0].impulse, lim[1].impulse
    return {"push_forward": fwd, "push_backward": bwd}


def _spectral(b: _Batch) -> dict[str, np.ndarray]:
    rad, absc = [], []
    for d in b.designs:
        if not isinstance(d.controller, Controller):
            raise DesignError(f"the spectral metrics are a fixed gain's ({d.strategy} is a policy, not a gain)")
        lin = linearize(d.params, model="physical", actuation="ankle+hip")
        spectrum = loop_spectrum(lin, d.controller, period=b.trial.period)  # the held law's, with a period
        rad.append(spectrum.spectral_radius)
        absc.append(spectrum.spectral_abscissa)
    return {"spectral_radius": np.array(rad), "spectral_abscissa": np.array(absc)}


DESIGN_ERRORS = (ParameterError, DesignError, SpecError, ValueError, ArithmeticError, np.linalg.LinAlgError)


def _by_batch(spec: SweepSpec, designs: list[PointDesign]) -> dict[str, np.ndarray]:
    """Fixed gains in one batch, each policy design in its own; the columns in the designs' order."""
    gains = [i for i, d in enumerate(designs) if isinstance(d.controller, Controller)]
    groups = [gains] * bool(gains) + [[i] for i in range(len(designs)) if i not in set(gains)]
    out: dict[str, np.ndarray] = {}
    for group in groups:
        for name, v in _evaluate_designs(spec, [designs[i] for i in group]).items():
            if name not in out:
                out[name] = np.empty(len(designs), dtype=v.dtype)
            out[name][group] = v
    return out


def _evaluate_designs(spec: SweepSpec, designs: list[PointDesign]) -> dict[str, np.ndarray]:
    if len(designs) > 1 and not all(isinstance(d.controller, Controller) for d in designs):
        return _by_batch(spec, designs)
    if any(d.model_error > 0 for d in designs):
        return _worst_case(spec, designs)
    b = _Batch(designs, spec.trial)
    settings = designs[0].settings  # the trial settings (criteria, dt, band) are the same for all points
    m = set(spec.metrics)
    out: dict[str, np.ndarray] = {}
    if m & {"return_time", "event", "peak_torque"}:
        out.update(_nominal(b, settings))
    if m & {"push_forward", "push_backward"}:
        out.update(_push(b, settings))
    if "basin_area" in m:
        out.update(_basin(b, settings))
    if m & {"spectral_abscissa", "spectral_radius"}:
        out.update(_spectral(b))
    return out


# How the draws of one point combine: the worst case of each metric.
_WORST = {
    "push_forward": np.min,
    "push_backward": np.min,
    "basin_area": np.min,
    "basin_fraction": np.min,
    "peak_ankle_torque": np.max,
    "peak_hip_torque": np.max,
    "return_time": np.max,  # NaN (not recovered) in any draw propagates
    "spectral_abscissa": np.max,
    "spectral_radius": np.max,
}


def _worst_case(spec: SweepSpec, designs: list[PointDesign]) -> dict[str, np.ndarray]:
    """Each design's controller on ``model_draws`` perturbed robots; the worst case of each metric.

    The gains stay those designed for the nominal robot (as on a real robot
    whose model is wrong); draws are common to every point (common random numbers).
    """
    draws = model_error_draws(spec.trial.model_draws, spec.trial.model_seed, stream=2)
    n = len(draws)
    expanded = [
        replace(d, params=perturbed_params(d.params, d.model_error, u), model_error=0.0) for d in designs for u in draws
    ]
    values = _evaluate_designs(spec, expanded)
    out: dict[str, np.ndarray] = {}
    for name, v in values.items():
        per = v.reshape(len(designs), n)
        if name == "event":
            # recovered only if every draw recovered; else the first failure among the draws
            out[name] = np.array([next((e for e in row if e != "recovered"), "recovered") for row in per], dtype=object)
        else:
            out[name] = _WORST[name](per, axis=1)
    return out


def evaluate_points(spec: SweepSpec, pts: Sequence[tuple[int, Mapping[str, Any]]]) -> dict[str, list[Any]]:
    """Evaluate points in a few batches; returns the result columns.

    Columns: ``point`` (index), each axis, the :func:`metric_columns`, and
    ``error`` (empty string, or the reason this point has no metrics).

    Parameters
    ----------
    spec : SweepSpec
        The sweep: its axes, metrics, trial settings and fixed design options.
    pts : sequence of (int, mapping of str to Any)
        The points: each its index and its axis values by axis name.

    Returns
    -------
    dict of str to list
        One list per column, one entry per point in the order of ``pts``: the metric columns
        float (NaN where a point has none; ``event`` a str, "" where none), ``error`` a str.
    """
    cols = metric_columns(spec.metrics)
    rows: dict[int, dict[str, Any]] = {}
    designs: list[tuple[int, PointDesign]] = []
    for index, point in pts:
        row: dict[str, Any] = {"point": index, **{a.name: point[a.name] for a in spec.axes}}
        row.update(dict.fromkeys(cols))
        row["error"] = ""
        rows[index] = row
        try:
            designs.append((index, point_design(spec, point)))
        except DESIGN_ERRORS as exc:
            row["error"] = f"{type(exc).__name__}: {exc}"
    if designs:
        try:
            values = _evaluate_designs(spec, [d for _, d in designs])
            for k, (index, _) in enumerate(designs):
                for c in cols:
                    rows[index][c] = values[c][k]
        except Exception:
            # Isolate the failing point: evaluate one at a time so the rest keep their results.
            for index, d in designs:
                try:
                    single = _evaluate_designs(spec, [d])
                    for c in cols:
                        rows[index][c] = single[c][0]
                except DESIGN_ERRORS as exc:  # a point's own failure is data, not a crash of the sweep
                    rows[index]["error"] = f"{type(exc).__name__}: {exc}"
                # anything else (memory, a compile error) fails the chunk, which a rerun retries
    order = [rows[i] for i, _ in pts]
    names = ["point", *(a.name for a in spec.axes), *cols, "error"]
    table: dict[str, list[Any]] = {n: [r[n] for r in order] for n in names}
    for c in cols:
        if c != "event":
            table[c] = [math.nan if v is None else float(v) for v in table[c]]
        else:
            table[c] = ["" if v is None else str(v) for v in table[c]]
    return table

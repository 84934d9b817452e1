"""Figures of ``biped-balance validate`` (:mod:`biped_balance.studies.validation`): overlay, paper cases, outcomes."""

from __future__ import annotations

from typing import Any

from matplotlib.figure import Figure

from biped_balance.studies.validation.grid import GridRow
from biped_balance.studies.validation.parts import (
    DT,
    MODELS,
    OVERLAY_PUSH,
    PAPER_CASES,
    PREDICTIONS,
    VALIDATED_STRATEGIES,
    Overlay,
    PaperCases,
)

__all__ = ["plot_outcomes", "plot_overlay", "plot_paper_cases"]


def plot_overlay(overlay: Overlay, period: float) -> Figure:
    """Angles, torques and CoP of the overlay push on the predictions and both models (``period`` in s).

    Parameters
    ----------
    overlay : Overlay
        The runs of the overlay push: the toolkit's linear and nonlinear predictions, the
        MuJoCo twin, NAO and NAO with welded knees.
    period : float
        Controller period, s (for the title).

    Returns
    -------
    matplotlib.figure.Figure
        Five panels over time (s): q1, q2 (rad), ankle and hip torque (N·m), CoP and ZMP (m).
    """
    r = overlay.runs
    s = r.stride
    fig = Figure(figsize=(9, 9), layout="constrained")
    axes = fig.subplots(5, 1, sharex=True)
    traces: tuple[tuple[str, Any, Any, Any, Any, str], ...] = (
        # the toolkit's 1 ms samples thinned to the controller period (lighter figures)
        ("toolkit linear", r.linear.t[::s], r.linear.x[::s, :2], r.linear.u[::s], None, "-"),
        ("toolkit nonlinear", r.nonlinear.t[::s], r.nonlinear.x[::s, :2], r.nonlinear.u[::s], None, "-"),
        ("MuJoCo twin", r.twin.t, r.twin.q, r.twin.u, r.twin.cop, "--"),
        ("MuJoCo NAO", r.nao.t, r.nao.q, r.nao.u, r.nao.cop, "--"),
        ("MuJoCo NAO, knees welded", r.locked.t, r.locked.q, r.locked.u, None, ":"),
    )
    for label, t, q, u, contact, style in traces:
        for i in range(2):
            axes[i].plot(t, q[:, i], style, label=label)
            axes[2 + i].plot(t, u[:, i], style, label=label)
        if contact is not None:
            axes[4].plot(t, contact, style, label=f"{label} CoP (contacts)")
    axes[4].plot(r.nonlinear.t[::s], r.zmp, label="toolkit ZMP")
    axes[4].plot(r.nonlinear.t[::s], r.cop, label="toolkit CoP (with the foot)")
    for ax, label in zip(axes, ("q1 (rad)", "q2 (rad)", "ankle τ (N·m)", "hip τ (N·m)", "x (m)"), strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(fontsize=7)
    axes[4].legend(fontsize=7)
    fig.suptitle(f"{OVERLAY_PUSH} N·s push at the trunk CoM, combined LQR, controller every {1000 * period:.0f} ms")
    return fig


def plot_paper_cases(paper: PaperCases, period: float) -> Figure:
    """Toolkit (sampled at ``period``, s) and pinned twin angles of each of the paper's cases.

    Parameters
    ----------
    paper : PaperCases
        The paper's cases on the toolkit (a batch) and on the pinned MuJoCo twin.
    period : float
        Controller period, s: the toolkit's 1 ms samples are thinned to it.

    Returns
    -------
    matplotlib.figure.Figure
        A 3 x 4 grid: one row per controller, one column per preset and disturbance; q1 and q2
        (rad) against time (s).
    """
    fig = Figure(figsize=(11, 9), layout="constrained")
    grid = fig.subplots(3, 4, sharex=True)
    stride = round(period / DT)
    sampled = paper.toolkit
    assert sampled.x is not None and sampled.t is not None
    for k, (name, ctrl, dist) in enumerate(PAPER_CASES):
        twin = paper.twins[k]
        x_tk = sampled.x[k][::stride]
        ax = grid[
            ("hip", "lqr+pd", "dlqr").index(ctrl), 2 * ("paper-mid", "paper-golden").index(name) + (dist == "upper")
        ]
        for i in range(2):
            ax.plot(sampled.t[::stride], x_tk[:, i], label=f"toolkit q{i + 1}")
            ax.plot(twin.t, twin.x[:, i], "--", label=f"twin q{i + 1}")
        ax.set_title(f"{name}, {ctrl}, {dist}", fontsize=8)
        ax.grid(alpha=0.3)
    grid[0, 0].legend(fontsize=6)
    fig.suptitle(
        f"The paper's cases (LQR R = 1, discrete LQR R = 1e-11), controller every {1000 * period:.0f} ms, "
        "pinned twin dashed"
    )
    return fig


def plot_outcomes(rows: tuple[GridRow, ...], *, ax: Any = None) -> Figure:
    """Fall (x) / no fall (o) per strategy and impulse for each prediction and model.

    Parameters
    ----------
    rows : tuple of GridRow
        The push grid: one row per strategy and impulse (N·s), with each source's outcome.
    ax : matplotlib.axes.Axes or None
        Axes to draw into; None: a new 9 x 4 in figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (that of ``ax`` when given).
    """
    if ax is None:
        fig = Figure(figsize=(9, 4), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    sources = (*PREDICTIONS, *MODELS)
    for r in rows:
        s = VALIDATED_STRATEGIES.index(r.strategy)
        for j, src in enumerate(sources):
            y = s * (len(sources) + 1) + j
            falls = r.source(src).falls
            ax.plot(r.impulse, y, "x" if falls else "o", color="C3" if falls else "C2", ms=5)
    ticks = [s * (len(sources) + 1) + j for s in range(len(VALIDATED_STRATEGIES)) for j in range(len(sources))]
    labels = [f"{name}: {src}" for name in VALIDATED_STRATEGIES for src in sources]
    ax.set_yticks(ticks, labels, fontsize=7)
    ax.set_xlabel("impulse at the trunk CoM (N·s)")
    ax.set_title("falls (x) and recoveries (o): toolkit predictions and MuJoCo models")
    ax.grid(alpha=0.3)
    return fig

"""``biped-balance tune``: the best design found, against the paper's, on the same objective.

:func:`run` tunes (:func:`biped_balance.studies.sweep.tune.tune`) and scores the
paper's design with the same evaluator; :func:`render` is the Markdown
comparison; :func:`write` writes ``tune.json`` (settings, best, paper, history),
``tune.md``, ``best-design.json`` and ``paper-design.json`` (the format of
``biped-balance export --format json``, readable by ``robustness --design``)
and ``convergence.png``/``.svg``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from biped_balance.io.files import atomic_write_text, save_figure, write_json
from biped_balance.io.tables import cell
from biped_balance.studies.sweep.executor import Executor
from biped_balance.studies.sweep.tune import (
    Candidate,
    TuneResult,
    TuneSettings,
    default_variables,
    design_of,
    evaluate_designs,
    paper_knobs,
    tune,
)

if TYPE_CHECKING:
    from biped_balance.io.designs import ControllerDesign

__all__ = ["PAPER_PD", "TuneReport", "plot_convergence", "render", "run", "write"]

PAPER_PD = {"kp": 20.0, "kd": 2.0}
"""The ankle PD of the paper's design (the paper prints no gains; these are the toolkit's defaults)."""

_SHOWN = (
    "push_forward",
    "push_backward",
    "return_time",
    "basin_area",
    "peak_ankle_torque",
    "peak_hip_torque",
    "spectral_abscissa",
    "event",
)


@dataclass(frozen=True, eq=False)
class TuneReport:
    """The tuned design and the paper's, scored by the same evaluator.

    Attributes
    ----------
    result : TuneResult
        The search (best design, history, settings).
    paper_golden : Candidate
        The paper's design (Q = I, R = 1e-11, hip LQR + ankle PD) on the golden-section robot.
    paper_on_robot : Candidate
        The same design on the preset's own mass distribution.
    best_design, paper_design : ControllerDesign
        The two designs as export records.
    """

    result: TuneResult
    paper_golden: Candidate
    paper_on_robot: Candidate
    best_design: ControllerDesign
    paper_design: ControllerDesign

    @property
    def settings(self) -> TuneSettings:
        """The settings of the search (those of ``result``)."""
        return self.result.settings


def _objective(c: Candidate) -> float | None:
    """The objective of a feasible candidate (higher is better), None if infeasible."""
    return -c.objective if c.feasible else None


def run(settings: TuneSettings, *, executor: Executor, progress: bool = True) -> TuneReport:
    """Tune, then evaluate the paper's design on the same objective (on the executor, opened here).

    Parameters
    ----------
    settings : TuneSettings
        The search: objective, strategy, preset, variables, trial and budget.
    executor : Executor
        Where the designs are evaluated; opened and closed by this call.
    progress : bool
        Show a progress bar.

    Returns
    -------
    TuneReport
        The search, the paper's design (Q = I, R = 1e-11, hip LQR + ankle PD) scored on the
        golden-section robot and on the preset's own, and both designs as export records.
    """
    with executor:
        result = tune(settings, executor=executor, progress=progress)
        # The paper's design: Q = I, R = 1e-11, hip LQR + ankle PD, on the golden-section robot
        # and on the real robot, scored by the same evaluator.
        paper_settings = replace(settings, strategy="lqr+pd", variables=default_variables("lqr+pd"))
        golden_knobs = {**paper_knobs(), **PAPER_PD}
        robot_knobs = {k: v for k, v in golden_knobs.items() if k != "lc_ratio"}
        golden, real = evaluate_designs(paper_settings, [golden_knobs, robot_knobs], executor)
    return TuneReport(
        result=result,
        paper_golden=golden,
        paper_on_robot=real,
        best_design=design_of(settings, result.best.knobs, name="tuned"),
        paper_design=design_of(paper_settings, golden.knobs, name="paper"),
    )


def plot_convergence(result: TuneResult, *, paper: float | None = None, ax: Any = None) -> Figure:
    """Best objective per generation (and the paper design's as a line).

    Parameters
    ----------
    result : TuneResult
        The search (its history per generation).
    paper : float or None
        The paper design's objective (higher is better), drawn as a dashed line; None: not drawn.
    ax : matplotlib.axes.Axes or None
        Axes to draw into; None: a new pyplot figure (the caller closes it).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (that of ``ax`` when given).
    """
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(6.0, 3.6), layout="constrained")
    else:
        fig = ax.figure
    gens = [h.generation for h in result.history]
    best = [-h.best_objective if h.best_objective < 1e3 else float("nan") for h in result.history]
    ax.plot(gens, best, marker="o", ms=3, label="best so far")
    if paper is not None:
        ax.axhline(paper, color="k", ls="--", lw=1, label="paper's design")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel(f"objective ({result.settings.objective})")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def _candidate(c: Candidate) -> dict[str, Any]:
    return {
        "knobs": c.knobs,
        "objective": _objective(c),
        "feasible": c.feasible,
        "violation": c.violation,
        "metrics": {k: v for k, v in c.metrics.items() if k in _SHOWN},
    }


def _summary(report: TuneReport) -> dict[str, Any]:
    """What ``tune.json`` holds."""
    settings, result = report.settings, report.result
    return {
        "objective": settings.objective,
        "strategy": settings.strategy,
        "preset": settings.preset,
        "settings": {
            **{k: v for k, v in asdict(settings).items() if k not in ("variables", "trial", "base")},
            "variables": [asdict(v) for v in settings.variables],
            "trial": asdict(settings.trial),
            "base": dict(settings.base),
        },
        "best": _candidate(result.best),
        "paper_golden": _candidate(report.paper_golden),
        "paper_on_robot": _candidate(report.paper_on_robot),
        "history": [asdict(h) for h in result.history],
        "evaluations": result.evaluations,
        "elapsed_s": result.elapsed,
    }


def write(report: TuneReport, out: str | Path) -> list[Path]:
    """``tune.json``, ``tune.md``, both designs as JSON and the convergence figure, into ``out``.

    Parameters
    ----------
    report : TuneReport
        A finished tuning.
    out : str or Path
        Output folder; created if needed. Each file is written atomically.

    Returns
    -------
    list of Path
        ``best-design.json``, ``paper-design.json``, ``tune.json``, ``tune.md``,
        ``convergence.png`` and ``convergence.svg``.
    """
    import matplotlib.pyplot as plt

    from biped_balance.io.designs import save_design

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        save_design(report.best_design, out / "best-design.json"),
        save_design(report.paper_design, out / "paper-design.json"),
    ]
    paths.append(write_json(out / "tune.json", _summary(report)))
    paths.append(atomic_write_text(out / "tune.md", render(report)))
    fig = plot_convergence(report.result, paper=_objective(report.paper_golden))
    paths += save_figure(fig, out / "convergence")
    plt.close(fig)
    return paths


def render(report: TuneReport) -> str:
    """Markdown: the tuned design against the paper's, metric by metric.

    Parameters
    ----------
    report : TuneReport
        A finished tuning.

    Returns
    -------
    str
        The Markdown of ``tune.md``, ending in a newline.
    """
    s, result = report.settings, report.result
    cols = [("tuned", result.best), ("paper (golden)", report.paper_golden), ("paper on robot", report.paper_on_robot)]
    lines = [
        f"# Tuning: objective `{s.objective}`, strategy `{s.strategy}` on `{s.preset}`",
        "",
        f"{result.evaluations} designs evaluated in {result.elapsed:.1f} s.",
        "",
        "| | " + " | ".join(name for name, _ in cols) + " |",
        "|---|" + "---|" * len(cols),
        "| objective | "
        + " | ".join(cell(_objective(c)) if c.feasible else f"infeasible ({c.violation})" for _, c in cols)
        + " |",
    ]
    for key in _SHOWN:
        lines.append(f"| {key} | " + " | ".join(cell(c.metrics.get(key)) for _, c in cols) + " |")
    for key in sorted({k for _, c in cols for k in c.knobs}):
        lines.append(f"| {key} | " + " | ".join(cell(c.knobs.get(key)) for _, c in cols) + " |")
    best = _objective(result.best)
    for paper_c, where in (
        (report.paper_golden, "on the golden-section robot"),
        (report.paper_on_robot, "on the same robot"),
    ):
        paper = _objective(paper_c)
        if best is not None and paper is not None:
            verdict = "beats" if best > paper else "does not beat"
            lines += ["", f"The tuned design {verdict} the paper's {where} ({best:.4g} vs {paper:.4g})."]
    lines += [
        "",
        "The paper's design is Q = I, R = 1e-11 I (hip LQR) plus the ankle PD kp = 20, kd = 2 (the paper prints no "
        "gains), on the golden-section robot (lc/l = 1/(1+φ) on both links) and on the real robot.",
    ]
    return "\n".join(lines) + "\n"

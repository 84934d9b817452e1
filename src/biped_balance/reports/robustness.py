"""``biped-balance robustness``: the report of :func:`biped_balance.studies.robustness.study.run_robustness`.

``run(designs, spec) -> RobustnessResult``, ``render(result) -> str`` (markdown),
``write(result, out)`` (``robustness.{json,csv,md,png,svg}``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from biped_balance.io.files import atomic_write_text, save_figure, write_csv, write_json
from biped_balance.model.params import ParameterError
from biped_balance.studies.robustness.spec import FAMILIES, MUJOCO_FAMILIES, RobustnessSpec
from biped_balance.studies.robustness.study import RobustnessResult, run_robustness

if TYPE_CHECKING:
    from biped_balance.studies.robustness.trials import TrialDesign

__all__ = ["CSV_COLUMNS", "plot_robustness", "render", "run", "write"]

CSV_COLUMNS = ("design", "strategy", "family", "level", "unit", "score", "recovered", "trials", "nominal", "failure")


def run(
    designs: Sequence[TrialDesign[Any]], spec: RobustnessSpec | None = None, *, progress: bool = False
) -> RobustnessResult:
    """Score the designs (:func:`biped_balance.studies.robustness.study.run_robustness`).

    Parameters
    ----------
    designs : sequence of TrialDesign
        The designs compared side by side (fixed gains or a policy), each run on
        ``spec.robot``; designs that share a name are labelled apart.
    spec : RobustnessSpec or None
        Pushes, perturbation families and levels, engine and settings; None: the defaults.
    progress : bool
        Show a progress bar.

    Returns
    -------
    RobustnessResult
        One score row per design, family and level (fraction of pushes recovered), the
        nominal scores and failures, notes and the wall time, s.

    Raises
    ------
    ParameterError
        No design.
    """
    return run_robustness(designs, spec, progress=progress)


def _unit(spec: RobustnessSpec, family: str) -> str:
    """The family's unit; a delay says how long its period is."""
    return f"periods of {spec.base_period() * 1e3:g} ms" if family == "delay" else FAMILIES[family].unit


def _counts(failures: Mapping[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in failures.items())


def render(result: RobustnessResult) -> str:
    """Markdown: one table per family, a column per design.

    Parameters
    ----------
    result : RobustnessResult
        A finished study.

    Returns
    -------
    str
        The Markdown of ``robustness.md``: the pushes and settings, the nominal scores, a table
        per family (the nominal level in bold) and the notes; it ends in a newline.
    """
    spec = result.spec
    pushes = spec.pushes()
    step = f"dt {spec.settings.dt * 1e3:g} ms" if spec.engine == "two-link" else "MuJoCo timestep 1 ms"
    runnable = FAMILIES if spec.engine == "two-link" else MUJOCO_FAMILIES[spec.engine]
    sampled = [f for f in spec.families if FAMILIES[f].sampled and f in runnable]
    lines = [
        "# Robustness: fraction of pushes recovered",
        "",
        f"{len(pushes)} pushes: impulses {', '.join(f'{v:g}' for v in spec.impulses)} N·s forward and backward at "
        f"{', '.join(f'{h:.4f}' for h in spec.push_heights)} m above the ankle; "
        + (f"{spec.samples} samples per push ({', '.join(sampled)}); " if sampled else "")
        + f"seed {spec.seed}; control period "
        f"{'every integration step' if spec.period is None else f'{spec.period * 1e3:g} ms'} "
        f"({step}, horizon {spec.settings.duration:g} s, band {spec.settings.band:g} rad).",
        "",
        "Nominal scores (failures by outcome): "
        + "; ".join(
            f"{k} {v:.3f}" + (f" ({_counts(result.nominal_failures[k])})" if result.nominal_failures[k] else "")
            for k, v in result.nominal.items()
        )
        + ".",
        "",
    ]
    for family in spec.families:
        fam = FAMILIES[family]
        unit = _unit(spec, family)
        lines += [
            f"## {family}: {fam.label} ({unit})",
            "",
            "| level | " + " | ".join(result.designs) + " |",
            "|---|" + "---|" * len(result.designs),
        ]
        for level in spec.levels[family]:
            cells = []
            for name in result.designs:
                row = next(r for r in result.rows if r.design == name and r.family == family and r.level == level)
                cell = "n/a" if math.isnan(row.score) else f"{row.score:.3f}"
                cells.append(f"**{cell}**" if row.nominal else cell)
            lines.append(f"| {level:g} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["Bold: the level that reproduces the design's nominal run.", ""]
    lines += [f"- {note}" for note in result.notes]
    lines.append("")
    return "\n".join(lines)


def plot_robustness(result: RobustnessResult, ax: Any = None) -> Figure:
    """Score against level, one panel per family, one line per design.

    Parameters
    ----------
    result : RobustnessResult
        A finished study.
    ax : sequence of Axes, optional
        One per family of ``result.spec.families``; default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of the panels (that of ``ax`` when given).

    Raises
    ------
    ParameterError
        ``ax`` gives fewer Axes than there are families.
    """
    families = result.spec.families
    if ax is None:
        cols = min(3, len(families))
        rows = math.ceil(len(families) / cols)
        fig = Figure(figsize=(3.8 * cols, 2.8 * rows), layout="constrained")
        axes = list(np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel())
        for extra in axes[len(families) :]:
            extra.set_visible(False)
    else:
        axes = list(np.atleast_1d(ax))
        if len(axes) < len(families):
            raise ParameterError(f"ax must give one Axes per family ({len(families)}), got {len(axes)}")
        fig = axes[0].get_figure()
    for a, family in zip(axes, families, strict=False):
        levels = np.asarray(result.spec.levels[family])
        for i, name in enumerate(result.designs):
            # Styles differ per design so that coinciding lines (often all at 0 or 1) stay visible.
            a.plot(
                levels,
                result.scores(name, family),
                marker="osD^v<>"[i % 7],
                ms=5.0 - 0.5 * (i % 4),
                ls=("-", "--", "-.", ":")[i % 4],
                lw=1.4,
                label=name,
            )
        a.set_title(FAMILIES[family].label, fontsize=8.5)
        a.set_xlabel(f"{family} ({_unit(result.spec, family)})", fontsize=8)
        a.set_ylim(-0.03, 1.03)
        a.grid(True, alpha=0.3)
        a.tick_params(labelsize=7)
    axes[0].set_ylabel("fraction recovered", fontsize=8)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Robustness ({result.spec.engine}, {len(result.spec.pushes())} pushes)", fontsize=10)
    return fig


def write(result: RobustnessResult, out: str | Path) -> list[Path]:
    """Write ``robustness.{json,csv,md,png,svg}`` into ``out``; return the paths.

    Parameters
    ----------
    result : RobustnessResult
        A finished study.
    out : str or Path
        Output folder; created if needed. Each file is written atomically.

    Returns
    -------
    list of Path
        ``robustness.json``, ``robustness.csv`` (the columns of ``CSV_COLUMNS``),
        ``robustness.md``, ``robustness.png`` and ``robustness.svg``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = result.table()
    payload = {
        "spec": result.spec.describe(),
        "designs": list(result.designs),
        "nominal": result.nominal,
        "nominal_failures": result.nominal_failures,
        "rows": table,
        "notes": list(result.notes),
        "elapsed_s": result.elapsed_s,
    }
    paths = [write_json(out / "robustness.json", payload)]
    paths.append(write_csv(out / "robustness.csv", CSV_COLUMNS, ([r[c] for c in CSV_COLUMNS] for r in table)))
    paths.append(atomic_write_text(out / "robustness.md", render(result)))
    paths += save_figure(plot_robustness(result), out / "robustness")
    return paths

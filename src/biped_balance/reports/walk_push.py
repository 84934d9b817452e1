"""``biped-balance walk --pushes``: the quick-push table as text and files.

:func:`render` gives ``walk_pushes.md`` (per direction and phase the largest recovered Δv, then
NAO's worst phase beside Atlas's figures as Δv/√(gh) and their ratio); :func:`write` writes it and
``walk_pushes.json`` (:meth:`~biped_balance.studies.walk.push.WalkPushResult.as_dict`).  The study is
:mod:`biped_balance.studies.walk.push`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from biped_balance.io.files import atomic_write_text, write_json
from biped_balance.studies.polar.study import ATLAS_COM_HEIGHT
from biped_balance.studies.walk.push import WalkPushResult

__all__ = ["render", "render_all", "write"]

_PROTOCOL = {"quick": "IHMC's quick protocol", "long": "IHMC's long protocol"}
_TIMING = {"none": "fixed timing", "location": "step location adapted", "location+timing": "location + timing adapted"}


def _dv(value: float, bracketed: bool) -> str:
    return f"{value:.3f}" if bracketed else f"≥ {value:.3f}"


def render(result: WalkPushResult) -> str:
    """Markdown of ``walk_pushes.md``.

    Parameters
    ----------
    result : WalkPushResult
        A finished study.

    Returns
    -------
    str
        The protocol, the per-phase table and the comparison with Atlas.
    """
    spec, walk = result.spec, result.spec.walk
    who = _who(result)
    lines = [
        f"# Pushes while {who} walks in MuJoCo ({_PROTOCOL[spec.protocol]}, {_TIMING[spec.adaptation]}"
        + (", stance CoP in the step QP)" if spec.stance_cop else ")"),
        "",
        f"Step {spec.step} of a walk of {walk.steps} steps of {walk.step_length:g} m in {walk.step_time:g} s, "
        f"CoM {walk.com_height:g} m: a horizontal force Δv·m/{spec.duration:g} s on the torso at its CoM "
        f"(m = {result.mass:.3f} kg) from a fraction of the single support on; recovered = the walk ends without "
        f"a fall. Largest recovered Δv by bisection on [0, {spec.dv_max:g}] m/s to {spec.tolerance:g} m/s, "
        f"{result.walks} walks in {result.elapsed_s:.0f} s.",
        "",
    ]
    if result.unpushed_fell:
        lines += ["**The unpushed walk fell: no limit was searched.**", ""]
    phases = spec.phases
    ceilings = result.ceilings()
    lines += [
        "| direction | "
        + " | ".join(f"{p:.0%} of single support, m/s" for p in phases)
        + " | LIP ceiling, m/s ("
        + " / ".join(f"{p:.0%}" for p in phases)
        + ") |",
        "|---|" + "---:|" * (len(phases) + 1),
    ]
    for direction in spec.directions:
        cells = [lim for lim in result.limits if lim.direction == direction]
        tops = [c.dv for lim, c in zip(result.limits, ceilings, strict=True) if lim.direction == direction]
        lines.append(
            f"| {direction} | "
            + " | ".join(_dv(c.recovered, c.bracketed) for c in cells)
            + " | "
            + " / ".join(f"{v:.3f}" for v in tops)
            + " |"
        )
    if walk.robot is None:
        sole = "NAO's sole (toe 0.10 m, heel 0.05 m, half-width 0.044 m), step bounds (±0.08 m, ankle "
        sole += "separation 0.088-0.16 m, no cross-over) and 0.25 s shortest step"
    else:
        f, g = walk.walker.foot, walk.walker.gait
        sole = f"its sole (toe {f.toe:.3g} m, heel {f.heel:.3g} m, half-width {f.width / 2:.3g} m), step bounds "
        sole += f"(±{g.step_length:.3g} m, ankle separation {g.min_width:.3g}-{g.max_width:.3g} m, no cross-over) "
        sole += f"and {g.step_time:.3g} s shortest step"
    lines += [
        "",
        "LIP ceiling: the largest Δv any stepping strategy captures on the linear inverted pendulum of the walk's "
        f"CoM height with {sole}, unlimited steps (biped_balance.control.gait.ceiling).",
        "",
        "",
        f"Worst phase against Atlas (Δv/√(gh): {who}'s h the walk's CoM height, Atlas's "
        f"g/ω0² = {ATLAS_COM_HEIGHT:.2f} m):",
        "",
        f"| direction | {who} Δv, m/s | {who} Δv/√(gh) | Atlas Δv, m/s | Atlas Δv/√(gh) | {who} / Atlas "
        "| LIP ceiling, m/s | LIP ceiling Δv/√(gh) | beating Atlas possible |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for row in result.comparison():
        lo, hi = row["atlas_dv"]
        nlo, nhi = row["atlas_normalised"]
        rlo, rhi = row["ratio"]
        atlas = f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"
        atlas_n = f"{nlo:.3f}" if lo == hi else f"{nlo:.3f}-{nhi:.3f}"
        ratio = f"{rlo:.2f}" if lo == hi else f"{rlo:.2f}-{rhi:.2f}"
        lines.append(
            f"| {row['direction']} | {_dv(row['robot_dv'], row['robot_bracketed'])} | {row['robot_normalised']:.3f} | "
            f"{atlas} | {atlas_n} | {ratio} | {_ceiling(row)} |"
        )
    return "\n".join(lines) + "\n"


def _who(result: WalkPushResult) -> str:
    """The robot pushed, as the tables name it: NAO, or the imported robot's name."""
    walk = result.spec.walk
    return "NAO" if walk.robot is None else walk.walker.name


def _ceiling(row: dict[str, object]) -> str:
    """The comparison row's LIP-ceiling cells: Δv (m/s), Δv/√(gh), whether it beats Atlas's figure."""
    return f"{row['ceiling_dv']:.3f} | {row['ceiling_normalised']:.3f} | {'yes' if row['atlas_possible'] else 'no'}"


def render_all(results: Sequence[WalkPushResult]) -> str:
    """Markdown of several studies: a summary (worst phase per direction, per protocol and adaptation) then each table.

    Parameters
    ----------
    results : sequence of WalkPushResult
        Finished studies (protocols × adaptations).

    Returns
    -------
    str
        The summary table (Δv m/s and Δv/√(gh) beside Atlas's) followed by :func:`render` of each.
    """
    who = _who(results[0]) if results else "NAO"
    lines = [
        f"# Pushes while {who} walks in MuJoCo: summary",
        "",
        "Worst phase per direction, largest recovered Δv in m/s (Δv/√(gh)), beside Atlas's figure "
        f"(Atlas's h = g/ω0² = {ATLAS_COM_HEIGHT:.2f} m):",
        "",
        f"| protocol | adaptation | direction | {who} Δv, m/s | {who} Δv/√(gh) | Atlas Δv/√(gh) | {who} / Atlas "
        "| LIP ceiling, m/s | LIP ceiling Δv/√(gh) | beating Atlas possible |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for result in results:
        for row in result.comparison():
            nlo, nhi = row["atlas_normalised"]
            rlo, rhi = row["ratio"]
            atlas_n = f"{nlo:.3f}" if nlo == nhi else f"{nlo:.3f}-{nhi:.3f}"
            ratio = f"{rlo:.2f}" if nlo == nhi else f"{rlo:.2f}-{rhi:.2f}"
            lines.append(
                f"| {result.spec.protocol} | {result.spec.adaptation}{' + CoP' if result.spec.stance_cop else ''} | "
                f"{row['direction']} | "
                f"{_dv(row['robot_dv'], row['robot_bracketed'])} | {row['robot_normalised']:.3f} | "
                f"{atlas_n} | {ratio} | "
                f"{_ceiling(row)} |"
            )
    text = "\n".join(lines) + "\n"
    return text + "".join("\n" + render(result) for result in results)


def write(result: WalkPushResult | Sequence[WalkPushResult], out: str | Path) -> list[Path]:
    """Write ``walk_pushes.json`` and ``walk_pushes.md`` into ``out``; return the paths.

    Parameters
    ----------
    result : WalkPushResult or sequence of WalkPushResult
        A finished study (the json is its :meth:`~biped_balance.studies.walk.push.WalkPushResult.as_dict`),
        or several (the json is ``{"runs": [...]}``, the markdown :func:`render_all`).
    out : str or Path
        Output folder (created if needed); each file is written atomically.

    Returns
    -------
    list of Path
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if isinstance(result, WalkPushResult):
        data, text = result.as_dict(), render(result)
    else:
        data, text = {"runs": [r.as_dict() for r in result]}, render_all(result)
    return [write_json(out / "walk_pushes.json", data), atomic_write_text(out / "walk_pushes.md", text)]

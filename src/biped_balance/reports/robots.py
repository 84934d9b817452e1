"""``biped-balance robots``: which body plan balances best? The strategies across the robot library.

For every robot (:mod:`biped_balance.robots`), the largest impulse at the
trunk's CoM that each strategy recovers from, forward and backward, on that
robot's own torque, velocity and joint limits and foot.  Robots of different
size compare through the dimensionless push ``p = J / (m sqrt(g h))`` with
``m = m1 + m2`` and ``h`` the two-link CoM height above the sole: the CoM
velocity the push gives, in units of the pendulum's natural speed.  The
capture-point bound of a point mass is ``p = toe / h`` forward.  Where the
toolkit ships a bound record for the robot (``biped-balance bound --robot NAME``,
:mod:`biped_balance.studies.bound.records`), the ``ankle+hip`` bound, the largest
push any torque history recovers under the robot's limits, is given beside them.

Designs are made dimensionless the same way: NAO's settings (Q = I, R = 1,
ankle PD 20 N·m/rad and 2 N·m·s/rad, hip lock 60 N·m/rad and 3 N·m·s/rad) are
kept for NAO and scaled for each robot by ``s = m g h / (m g h)_NAO`` (gains
times s, R divided by s²), so that each robot gets the same design relative to
its own weight and size; what differs is the body plan and the limits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from tqdm import tqdm

from biped_balance.control.strategies import (
    LQR_STRATEGIES,
    Strategy,
    StrategySettings,
    scaled_design,
    strategy_controller,
)
from biped_balance.io.files import atomic_write_text, save_figure, write_csv, write_json
from biped_balance.io.robot_file import RobotFile
from biped_balance.model.events import FailureCriteria
from biped_balance.studies.bound.records import shipped_bound
from biped_balance.studies.search.push import lip_push_limit, push_limits

__all__ = [
    "RobotRow",
    "RobotsResult",
    "body_plan",
    "design_scale",
    "nao_design_scale",
    "plot",
    "render",
    "run",
    "study_settings",
    "write",
]


@dataclass(frozen=True)
class RobotRow:
    """One robot's two-link equivalent, limits and push limits.

    Attributes
    ----------
    name : str
    mass : float
        m1 + m2, kg (the feet stay on the ground).
    com_height : float
        Two-link CoM above the sole, m.
    leg_mass_fraction : float
        m1 / (m1 + m2).
    leg_com, trunk_com : float
        lc1 / l1 and lc2 / l2.
    trunk_gyration : float
        sqrt(J2 / m2) / h: the trunk's radius of gyration in units of h.
    ankle_authority, hip_authority : float
        Torque limit / (m g h): how far (in units of h) the ankle (hip) torque can move the CoP-equivalent.
    toe, heel : float
        Foot in front of (behind) the ankle, in units of h.
    scale : float
        s = m g h / (m g h)_NAO of the designs.
    impulse : dict
        strategy -> (forward, backward) largest recoverable impulse, N·s.
    normalised : dict
        strategy -> (forward, backward) in units of m sqrt(g h).
    lip : (float, float)
        Capture-point bound (forward, backward), normalised.
    bound : (float, float) or None
        The ``ankle+hip`` bound (forward, backward), normalised; None where no record is shipped.
    failure : dict
        strategy -> (forward, backward) event just above the limit.
    source : str
        Repository and file.
    """

    name: str
    mass: float
    com_height: float
    leg_mass_fraction: float
    leg_com: float
    trunk_com: float
    trunk_gyration: float
    ankle_authority: float
    hip_authority: float
    toe: float
    heel: float
    scale: float
    impulse: dict[Strategy, tuple[float, float]]
    normalised: dict[Strategy, tuple[float, float]]
    lip: tuple[float, float]
    failure: dict[Strategy, tuple[str, str]]
    source: str
    bound: tuple[float, float] | None = None


@dataclass(frozen=True)
class RobotsResult:
    """Rows, the strategies compared and the wall time, s."""

    rows: tuple[RobotRow, ...]
    strategies: tuple[Strategy, ...]
    elapsed_s: float


def body_plan(robot: RobotFile) -> tuple[float, float, float]:
    """(m, h, m g h): moving mass kg, two-link CoM height above the sole m, weight moment N·m.

    Parameters
    ----------
    robot : RobotFile
        The robot (its two-link parameters and foot).

    Returns
    -------
    tuple of float
        ``(m, h, m g h)``: ``m = m1 + m2``, kg; ``h``, the two-link CoM height plus the sole
        height, m; the weight moment, N·m.
    """
    p = robot.params
    m = p.total_mass
    h = p.com_height + robot.foot.sole_height
    return m, h, m * p.g * h


def design_scale(robot: RobotFile, reference: RobotFile) -> float:
    """s = m g h / (m g h)_reference: the factor of the designs scaled to ``robot`` (:func:`body_plan`).

    Parameters
    ----------
    robot : RobotFile
        The robot the designs are scaled to.
    reference : RobotFile
        The robot whose designs are unscaled (NAO V5 in the studies).

    Returns
    -------
    float
        The ratio of the weight moments (dimensionless, > 0).
    """
    return body_plan(robot)[2] / body_plan(reference)[2]


def nao_design_scale(robot: RobotFile) -> float:
    """The scale of NAO's designs on ``robot`` (:func:`design_scale` against NAO V5), 1 for NAO itself.

    A robot within 0.1 % of NAO V5's weight moment (the ``nao`` preset, the NAO V5 files) keeps
    the designs as given, so that ``--robot nao`` runs exactly the default design.

    Parameters
    ----------
    robot : RobotFile
        The robot the designs are scaled to.

    Returns
    -------
    float
        The design scale s (dimensionless, > 0).
    """
    from biped_balance.robots import robot_preset

    scale = design_scale(robot, robot_preset("nao-v5"))
    return 1.0 if math.isclose(scale, 1.0, rel_tol=1e-3) else scale


def study_settings(robot: RobotFile, scale: float) -> StrategySettings:
    """NAO's strategy settings scaled by ``scale`` (gains times s, R over s²) on ``robot``'s limits and foot.

    Parameters
    ----------
    robot : RobotFile
        Gives the torque limits (N·m), velocity limits (rad/s), joint ranges (rad) and foot.
    scale : float
        Design scale s (:func:`design_scale`).

    Returns
    -------
    StrategySettings
        The default settings with ``robot``'s limits and failure criteria, PD gains times s and
        R divided by s².
    """
    criteria = FailureCriteria(foot=robot.foot, joint_range=robot.joint_range)
    unscaled = StrategySettings(torque_limit=robot.torque_limit, velocity_limit=robot.velocity_limit, criteria=criteria)
    return scaled_design(unscaled, scale)


def run(
    robots: Sequence[RobotFile],
    *,
    reference: RobotFile,
    strategies: tuple[Strategy, ...] = LQR_STRATEGIES,
    max_push: float = 1.5,
    progress: bool = True,
) -> RobotsResult:
    """Largest recoverable push per strategy for each robot (see module docstring).

    Parameters
    ----------
    robots : sequence of RobotFile
        The robots compared, in the order of the rows.
    reference : RobotFile, keyword-only
        The robot whose designs are the unscaled ones (NAO V5).
    strategies : tuple of str
        The strategies compared (default: the LQR-based ones).
    max_push : float
        Search limit, in units of m sqrt(g h).
    progress : bool
        Show a progress bar (one step per robot).

    Returns
    -------
    RobotsResult
        One row per robot (its body plan, push limits in N·s and normalised, the
        capture-point bound and the shipped ``ankle+hip`` bound), the strategies and the wall
        time, s.
    """
    start = time.perf_counter()
    rows = []
    for robot in tqdm(robots, desc="robots", disable=not progress, unit="robot"):
        p = robot.params
        m, h, weight = body_plan(robot)
        scale = design_scale(robot, reference)
        settings = study_settings(robot, scale)
        unit = m * math.sqrt(p.g * h)
        controllers = [strategy_controller(name, p, settings) for name in strategies]
        limits = push_limits(
            [p] * len(strategies), controllers, [p.l1 + p.lc2], settings=settings, max_impulse=max_push * unit
        )
        impulse = {name: (lim[0].impulse, lim[1].impulse) for name, lim in zip(strategies, limits, strict=True)}
        failure = {name: (lim[0].failure, lim[1].failure) for name, lim in zip(strategies, limits, strict=True)}
        lip = lip_push_limit(p, robot.foot)
        bound = shipped_bound(
            p,
            torque_limit=robot.torque_limit,
            velocity_limit=robot.velocity_limit,
            criteria=settings.criteria,
            height=p.l1 + p.lc2,
        )
        rows.append(
            RobotRow(
                name=robot.name,
                mass=m,
                com_height=h,
                leg_mass_fraction=p.m1 / m,
                leg_com=p.lc1 / p.l1,
                trunk_com=p.lc2 / p.l2,
                trunk_gyration=math.sqrt(p.J2 / p.m2) / h,
                ankle_authority=robot.torque_limit[0] / weight,
                hip_authority=robot.torque_limit[1] / weight,
                toe=robot.foot.toe / h,
                heel=robot.foot.heel / h,
                scale=scale,
                impulse=impulse,
                normalised={k: (f / unit, b / unit) for k, (f, b) in impulse.items()},
                lip=(lip[0] / unit, lip[1] / unit),
                failure=failure,
                source=f"{robot.source.repository}: {robot.source.file}",
                bound=None if bound is None else (bound.forward / unit, bound.backward / unit),
            )
        )
    return RobotsResult(rows=tuple(rows), strategies=strategies, elapsed_s=time.perf_counter() - start)


def render(result: RobotsResult) -> str:
    """Markdown: the body plans, then the normalised push limits (forward / backward).

    Parameters
    ----------
    result : RobotsResult
        A finished comparison.

    Returns
    -------
    str
        The Markdown of ``robots.md``, ending in a newline.
    """
    lines = [
        "# Push recovery across the robot library",
        "",
        "Each robot's two-link equivalent: m = m1 + m2 the moving mass, h the two-link CoM height above the sole; "
        "m1/m the legs' share of it; lc1/l1 and lc2/l2 where the legs' and the trunk's CoMs sit along their links; "
        "r2/h the trunk's radius of gyration sqrt(J2 / m2) in units of h; τa/mgh and τh/mgh the ankle and hip "
        "torque limits over the weight moment m g h (how far, in units of h, each torque can move the CoP); "
        "toe/h and heel/h the sole ahead of and behind the ankle in units of h.",
        "",
        "| robot | m (kg) | h (m) | m1/m | lc1/l1 | lc2/l2 | r2/h | τa/mgh | τh/mgh | toe/h | heel/h |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result.rows:
        lines.append(
            f"| {r.name} | {r.mass:.3g} | {r.com_height:.3f} | {r.leg_mass_fraction:.3f} | {r.leg_com:.3f} | "
            f"{r.trunk_com:.3f} | {r.trunk_gyration:.3f} | {r.ankle_authority:.3f} | {r.hip_authority:.3f} | "
            f"{r.toe:.3f} | {r.heel:.3f} |"
        )
    lines += ["", "Largest recoverable push at the trunk CoM, J / (m sqrt(g h)), forward / backward:", ""]
    lines.append("| robot | " + " | ".join(result.strategies) + " | capture point | bound (ankle+hip) |")
    lines.append("|---|" + "---|" * (len(result.strategies) + 2))
    for r in result.rows:
        cells = [f"{r.normalised[s][0]:.3f} / {r.normalised[s][1]:.3f}" for s in result.strategies]
        bound = "—" if r.bound is None else f"{r.bound[0]:.3f} / {r.bound[1]:.3f}"
        lines.append(f"| {r.name} | " + " | ".join(cells) + f" | {r.lip[0]:.3f} / {r.lip[1]:.3f} | {bound} |")
    lines += [
        "",
        "Bound: the largest push any torque history recovers under the robot's limits (trajectory optimisation "
        "on the full model, the record shipped in `biped_balance/robots/bounds/`; `biped-balance bound --robot "
        "NAME` recomputes it); — where none is shipped.",
    ]
    return "\n".join(lines) + "\n"


def plot(result: RobotsResult, *, ax: Any = None) -> Figure:
    """Grouped bars: normalised forward push limit per robot and strategy; the capture-point bound as a tick.

    Parameters
    ----------
    result : RobotsResult
        A finished comparison.
    ax : matplotlib.axes.Axes or None
        Axes to draw into; None: a new 9 x 4.5 in figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (that of ``ax`` when given).
    """
    if ax is None:
        fig = Figure(figsize=(9, 4.5), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.get_figure()
    n, k = len(result.rows), len(result.strategies)
    width = 0.8 / k
    x = np.arange(n)
    for i, name in enumerate(result.strategies):
        ax.bar(x + (i - (k - 1) / 2) * width, [r.normalised[name][0] for r in result.rows], width, label=name)
    ax.scatter(x, [r.lip[0] for r in result.rows], marker="_", s=900, color="k", label="capture point", zorder=3)
    shipped = [(i, r.bound[0]) for i, r in enumerate(result.rows) if r.bound is not None]
    if shipped:
        ax.scatter(*zip(*shipped, strict=True), marker="v", color="k", label="bound (ankle+hip)", zorder=4)
    ax.set_xticks(x, [r.name for r in result.rows], rotation=15)
    ax.set_ylabel("largest forward push / (m sqrt(g h))")
    ax.set_title("Push recovery across body plans (two-link equivalents, push at the trunk CoM)")
    top = [r.lip[0] for r in result.rows] + [r.bound[0] for r in result.rows if r.bound is not None]
    ax.set_ylim(0.0, 1.12 * max([*top, 0.05]))
    ax.legend(fontsize="small", ncols=k + 2, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    ax.grid(axis="y", alpha=0.3)
    return fig


def write(result: RobotsResult, out: str | Path) -> list[Path]:
    """``robots.{json,csv,md,png,svg}`` into ``out``; returns the paths.

    Parameters
    ----------
    result : RobotsResult
        A finished comparison.
    out : str or Path
        Output folder; each file is written atomically.

    Returns
    -------
    list of Path
        ``robots.json``, ``robots.csv`` (one row per robot, strategy and direction),
        ``robots.md``, ``robots.png`` and ``robots.svg``.
    """
    out = Path(out)
    paths = [write_json(out / "robots.json", {"rows": [asdict(r) for r in result.rows], "elapsed_s": result.elapsed_s})]
    header = ["robot", "strategy", "direction", "impulse", "normalised", "failure"]
    table = [
        [r.name, s, d, r.impulse[s][i], r.normalised[s][i], r.failure[s][i]]
        for r in result.rows
        for s in result.strategies
        for i, d in enumerate(("forward", "backward"))
    ]
    paths.append(write_csv(out / "robots.csv", header, table))
    paths.append(atomic_write_text(out / "robots.md", render(result)))
    paths += save_figure(plot(result), out / "robots")
    return paths

"""``biped-balance bound``: the largest push any torque history recovers, by trajectory optimisation.

For each mode (``ankle``, ``hip``, ``ankle+hip``), direction and push height,
:func:`biped_balance.studies.bound.study.bound_search` finds the bound on the full
nonlinear model under NAO's limits, with the constraints that hold it and the
open-loop re-simulation of the optimal motion.  The ankle bound is set beside
the capture-point estimates and the difference decomposed step by step.

Outputs: ``bound.json`` (one record per mode, direction and height),
``bound.md``, ``bound-<mode>-<direction>.{png,svg}`` (joint angles, torques
against their limits, CoP against the foot) and ``bound.gif`` / ``bound.mp4``
(the ankle+hip optimum forward, or the first record).
"""

from __future__ import annotations

import multiprocessing
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure
from tqdm import tqdm

from biped_balance import __version__
from biped_balance.io.files import atomic_write_text, save_figure, write_json
from biped_balance.model.contact import balance_quantities
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.model.pushes import Push
from biped_balance.studies.bound.ocp import RecoveryProblem
from biped_balance.studies.bound.records import settings_dict
from biped_balance.studies.bound.recovery_model import MODES
from biped_balance.studies.bound.study import (
    DIRECTIONS,
    BoundRecord,
    BoundSettings,
    bound_search,
    rigid_body_capture_limit,
)
from biped_balance.studies.search.push import lip_push_limit

__all__ = ["BoundResult", "Decomposition", "plot_motion", "render", "run", "write"]


@dataclass(frozen=True)
class Decomposition:
    """From the capture-point estimate to the ankle bound, one assumption at a time (N·s).

    Attributes
    ----------
    direction : str
    point_mass : float
        Linear inverted pendulum, a point mass at the CoM height pushed at it
        (:func:`~biped_balance.studies.search.push.lip_push_limit`).
    pushed_at_height : float
        The same pendulum frequency, but the impulse on the rigid body (hip
        locked) at the push height: its CoM velocity is ``P h c / I``.
    rigid_body : float
        Linear rigid body about the ankle: its own frequency ``sqrt(M g c / I)``
        and the static CoP bound with the feet's weight
        (:func:`~biped_balance.studies.bound.study.rigid_body_capture_limit`).
    nonlinear : float or None
        The optimised ankle bound (full nonlinear dynamics, dynamic CoP, every
        limit); None without an ``ankle`` record.
    """

    direction: str
    point_mass: float
    pushed_at_height: float
    rigid_body: float
    nonlinear: float | None


@dataclass(frozen=True, eq=False)
class BoundResult:
    """Everything ``bound`` computed.

    Attributes
    ----------
    params : TwoLinkParams
    settings : BoundSettings
    records : tuple of BoundRecord
        Mode-major, then height, then direction.
    decomposition : tuple of Decomposition
        Forward and backward, at the first height.
    seconds : float
        Wall time of the search.
    owner : str
        Whose limits these are, for the report (``"NAO's"``, ``"unitree-g1's"``).
    """

    params: TwoLinkParams
    settings: BoundSettings
    records: tuple[BoundRecord, ...]
    decomposition: tuple[Decomposition, ...]
    seconds: float
    owner: str = "NAO's"

    def record(self, mode: str, direction: str, height: float | None = None) -> BoundRecord:
        """The record of (mode, direction, height); the first height by default.

        Parameters
        ----------
        mode : str
            ``"ankle"``, ``"hip"`` or ``"ankle+hip"``.
        direction : str
            ``"forward"`` or ``"backward"``.
        height : float or None
            Push height, m (matched exactly); None: the first record of the mode and direction.

        Returns
        -------
        BoundRecord
            The matching record.

        Raises
        ------
        KeyError
            No record matches.
        """
        for r in self.records:
            if r.mode == mode and r.direction == direction and (height is None or r.height == height):
                return r
        raise KeyError((mode, direction, height))


def run(
    params: TwoLinkParams,
    *,
    modes: tuple[str, ...] = MODES,
    heights: tuple[float, ...] | None = None,
    settings: BoundSettings | None = None,
    owner: str = "NAO's",
    progress: bool = True,
    jobs: int = 1,
) -> BoundResult:
    """Search the bound of each mode, height and direction (``heights`` default: the trunk's CoM).

    One NLP per mode serves every height and direction (the push enters as a
    parameter); each search is warm-started from the previous one of its mode
    and direction.  With ``jobs`` 2 the searches are shared between two
    processes (:func:`_in_processes`, each building the NLPs it needs), each with
    the warm start it has in one: the same records, in the same order.

    Parameters
    ----------
    params : TwoLinkParams
        Body parameters.
    modes : tuple of str
        Actuation modes to search, from ``"ankle"``, ``"hip"``, ``"ankle+hip"`` (at least one).
    heights : tuple of float or None
        Push heights above the ankle, m; None or empty: the trunk's CoM height ``l1 + lc2``.
    settings : BoundSettings or None
        Optimal-control and search settings; None: the defaults (NAO's limits).
    owner : str
        Whose limits these are, written in the report (``"NAO's"``, ``"unitree-g1's"``).
    progress : bool
        Show a progress bar (one step per search).
    jobs : int
        Processes: 1 (serial) or 2.

    Returns
    -------
    BoundResult
        The records (mode-major, then height, then direction), the capture-point
        decomposition at the first height and the wall time, s.

    Raises
    ------
    ParameterError
        An unknown mode, no mode, or ``jobs`` other than 1 or 2.
    """
    s = settings or BoundSettings()
    for m in modes:
        if m not in MODES:
            raise ParameterError(f"mode must be one of {', '.join(MODES)} (got {m!r})")
    if not modes:
        raise ParameterError("give at least one mode")
    if jobs not in (1, 2):
        raise ParameterError(f"jobs must be 1 or 2 (got {jobs})")
    hs = heights if heights else (params.l1 + params.lc2,)
    start = time.perf_counter()
    # closed before an interrupt reaches the command line, whose message is then the last line
    with tqdm(total=len(modes) * len(hs) * 2, desc="bound", unit="search", disable=not progress) as bar:
        if jobs == 1:
            records = _searches(params, tuple((m, d) for m in modes for d in DIRECTIONS), hs, s, bar)
        else:
            records = _in_processes(params, modes, hs, s, bar)
    return BoundResult(
        params=params,
        settings=s,
        records=tuple(records),
        decomposition=_decompose(params, s, hs[0], records),
        seconds=time.perf_counter() - start,
        owner=owner,
    )


def _searches(
    params: TwoLinkParams,
    pairs: tuple[tuple[str, str], ...],
    hs: tuple[float, ...],
    s: BoundSettings,
    bar: Any = None,
) -> list[BoundRecord]:
    """The searches of ``pairs`` (mode, direction) at every height, in :func:`run`'s order.

    A mode's problem is built once.  Ankle+hip maximises from a cold start and,
    when ``pairs`` holds it, from the ankle optimum of that direction and height,
    and keeps the larger (its NLP has several local optima: NAO backward 1.5158
    N·s cold, 1.5038 from the ankle optimum); every other search starts from the
    previous height of its mode and direction (cold at the first).
    """
    records: list[BoundRecord] = []
    primal: dict[tuple[float, str], dict[str, Any]] = {}
    for mode in dict.fromkeys(m for m, _ in pairs):
        if bar is not None:
            bar.set_postfix_str(f"{mode}: building the NLP")
        problem = RecoveryProblem(params, mode, s.ocp)
        previous: dict[str, dict[str, Any]] = {}  # per direction: the last height's solution
        for h in hs:
            for direction in DIRECTIONS:
                if (mode, direction) not in pairs:
                    continue
                if bar is not None:
                    bar.set_postfix_str(f"{mode} {direction} {h:.3f} m")
                # The ankle optimum (hip torque = its holding torque) is a feasible start for ankle+hip.
                if mode == "ankle+hip":
                    ankle = primal.get((h, direction))
                    starts = {"cold": None} if ankle is None else {"ankle optimum": ankle, "cold": None}
                else:
                    starts = {"previous height" if direction in previous else "cold": previous.get(direction)}
                rec = bound_search(problem, params, direction=direction, height=float(h), settings=s, starts=starts)
                records.append(rec)
                previous[direction] = rec.solution.warm
                if mode == "ankle":
                    primal[(h, direction)] = {"x": _with_hold_torque(rec)}
                if bar is not None:
                    bar.update()
    return records


def _ignore_interrupt() -> None:
    """A worker's initializer: Ctrl-C is the parent's, which ends the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _groups(modes: tuple[str, ...]) -> list[tuple[tuple[str, str], ...]]:
    """The two processes' (mode, direction) pairs: see :func:`_in_processes`."""
    every = [(m, d) for m in modes for d in DIRECTIONS]
    return [tuple(p for p in every if p[1] == d) for d in DIRECTIONS]


def _in_processes(
    params: TwoLinkParams,
    modes: tuple[str, ...],
    hs: tuple[float, ...],
    s: BoundSettings,
    bar: Any,
    worker: Callable[..., list[BoundRecord]] | None = None,
) -> list[BoundRecord]:
    """:func:`_searches` in two processes, merged in the order of one process.

    One process takes the backward searches, the other the forward ones, each
    search with the warm start it has in one process (ankle+hip starts from the
    ankle optimum of its direction; the others are independent).  On NAO's
    defaults the two take about the same CPU time (``benchmarks/bound.py --jobs 2``
    prints each worker's): every mode's NLP is built in both.  ``worker`` (default
    :func:`_searches`, same arguments) runs one process's searches:
    ``benchmarks/bound.py`` passes a timed one.
    """
    groups = _groups(modes)
    bar.set_postfix_str(f"{', '.join(modes)}: forward and backward in two processes")
    # A fresh interpreter per worker (spawn): CasADi's state is not forked; the pool's exit ends them all.
    with multiprocessing.get_context("spawn").Pool(len(groups), initializer=_ignore_interrupt) as pool:
        pending = [(pool.apply_async(worker or _searches, (params, g, hs, s)), len(g)) for g in groups]
        found = []
        for p, n in pending:
            found += p.get()
            bar.update(n * len(hs))
    order = {(m, h, d): i for i, (m, h, d) in enumerate((m, h, d) for m in modes for h in hs for d in DIRECTIONS)}
    return sorted(found, key=lambda r: order[(r.mode, r.height, r.direction)])


def _with_hold_torque(rec: BoundRecord) -> Any:
    """The ankle optimum's variables with the hip torque set to its holding torque."""
    n = rec.solution.control.shape[0]
    w = rec.solution.warm["x"].copy()
    w[4 * (n + 1) + 1 : 4 * (n + 1) + 2 * n : 2] = rec.solution.u[:, 1]
    return w


def _decompose(
    params: TwoLinkParams, settings: BoundSettings, height: float, records: list[BoundRecord]
) -> tuple[Decomposition, ...]:
    crit = settings.ocp.criteria
    assert crit.foot is not None
    point = lip_push_limit(params, crit.foot, crit.stance)
    at_height = lip_push_limit(params, crit.foot, crit.stance, height=height)
    rigid = rigid_body_capture_limit(params, crit.foot, height=height)
    out = []
    for i, direction in enumerate(DIRECTIONS):
        ankle = next(
            (r.impulse for r in records if (r.mode, r.direction, r.height) == ("ankle", direction, height)), None
        )
        out.append(Decomposition(direction, point[i], at_height[i], rigid[i], ankle))
    return tuple(out)


def _active_text(rec: BoundRecord) -> str:
    if rec.optimum != rec.optimum:  # NaN: the maximisation did not converge
        return "not known (the maximisation did not converge; bracket from fixed-push solves)"
    if not rec.active:
        return "none found"
    return "; ".join(f"{a.name} {a.start:.2f}–{a.end:.2f} s" for a in rec.active)


def render(result: BoundResult) -> str:
    """bound.md: the bounds, what holds them, the re-simulation margins and the capture-point comparison.

    Parameters
    ----------
    result : BoundResult
        A finished search.

    Returns
    -------
    str
        The Markdown text of ``bound.md``.
    """
    s = result.settings
    o = s.ocp
    lines = [
        "# The largest recoverable push (trajectory optimisation)",
        "",
        f"Full nonlinear two-link model; torques held over {o.dt * 1e3:g} ms, multiple shooting with {o.substeps} RK4 "
        f"steps of {o.dt / o.substeps * 1e3:g} ms inside each hold (the simulator's own integrator), horizon "
        f"{o.horizon:g} s ending at rest upright; IPOPT through CasADi. Joint ranges ({o.range_margin:g} rad kept "
        f"free), CoP, friction and ground force are constrained at every RK4 step. Limits ({result.owner}): torque "
        f"{o.torque_limit[0]:.3f} / {o.torque_limit[1]:.3f} N·m, velocity {o.velocity_limit[0]:.3f} / "
        f"{o.velocity_limit[1]:.3f} rad/s, joint ranges, CoP inside the foot ({o.cop_margin * 1e3:g} mm kept "
        f"free), friction coefficient {o.criteria.friction_coefficient:g}, vertical ground force >= "
        f"{o.min_normal_force:g} N. "
        f"A bound is the largest impulse whose optimal trajectory also survives the open-loop re-simulation "
        f"(RK4 at {s.resim_dt * 1e3:g} ms, the toolkit's failure events); the bracket's upper end is the smallest "
        f"impulse with no recovering trajectory found. Search time {result.seconds:.0f} s.",
        "",
        "| mode | direction | height (m) | bound (N·s) | bracket (N·s) | maximised P* (N·s) | verified "
        "| active at the limit |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in result.records:
        ok = (
            "yes"
            if r.verified
            else "**no**: " + ("re-simulation drifts" if r.margins.survived else "re-simulation fails")
        )
        lines.append(
            f"| {r.mode} | {r.direction} | {r.height:.4f} | {r.impulse:.3f} | [{r.bracket[0]:.3f}, {r.bracket[1]:.3f}] "
            f"| {r.optimum:.3f} | {ok} | {_active_text(r)} |"
        )
    several = [r for r in result.records if len(r.optima) > 1]
    if several:
        each = "; ".join(
            f"{r.mode} {r.direction} {r.height:.4f} m: " + ", ".join(f"{p:.4f} from {name}" for name, p in r.optima)
            for r in several
        )
        lines += [
            "",
            "The NLP is not convex, so these searches maximised from several starts and bracketed the largest "
            "P* whose trajectory re-simulates, else the largest (each start's P*, N·s, nan where it did not "
            f"converge): {each}.",
        ]
    lines += [
        "",
        "Verified: the open-loop re-simulation is event-free with every margin >= 0 *and* follows the optimiser "
        "(deviation and final state within 0.01). A row marked no is not a bound. The optimiser's discrete "
        "dynamics are the simulator's RK4 at the re-simulation step, so a verified row is a torque history that "
        "the toolkit's simulator, with its event checks, brings to rest. With the hip free the plant is strongly "
        "open-loop unstable, so an open-loop torque history is reproduced only by the integrator it was "
        "optimised on: the half-step column (re-simulation at half the step against the optimum) shows by how much "
        "another step moves the *motion* (an optimiser on a 5 ms RK4, or on a 10 ms Radau collocation, drifted from "
        "the 1 ms re-simulation by about 1e-2 rad for that reason). The bound is a statement about the existence of "
        "a torque history; the check says that it is not an artefact of the optimiser.",
    ]
    lines += [
        "",
        "## Open-loop re-simulation at the bound",
        "",
        "Smallest margins along the re-simulated optimal motion (negative would be a violation); deviation is the",
        "largest difference from the optimiser's states at its nodes, final the largest |x| at the horizon.",
        "",
        "| mode | direction | height (m) | event | toe (mm) | heel (mm) | mu - abs(Fx)/Fz | min Fz (N) "
        "| torque (N·m) | velocity (rad/s) | range (rad) | deviation | final | half-step |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result.records:
        m = r.margins
        lines.append(
            f"| {r.mode} | {r.direction} | {r.height:.4f} | {m.event} | {m.toe * 1e3:.3f} | {m.heel * 1e3:.3f} | "
            f"{m.friction:.3f} | {m.normal_force:.2f} | {m.torque:.3f} | {m.velocity:.3f} | {m.joint_range:.3f} | "
            f"{m.deviation:.1e} | {m.final:.1e} | {r.half_step:.1e} |"
        )
    lines += _render_decomposition(result)
    return "\n".join(lines) + "\n"


def _render_decomposition(result: BoundResult) -> list[str]:
    p = result.params
    lines = [
        "",
        "## The ankle bound against the capture point",
        "",
        "Each row changes one assumption of the linear-inverted-pendulum estimate, in N·s:",
        "",
        "| step | forward | backward |",
        "|---|---|---|",
    ]
    steps = (
        ("point mass at the CoM height, pushed at its CoM (LIP capture point)", "point_mass"),
        ("rigid body (hip locked) pushed at the push height, LIP frequency sqrt(g/z)", "pushed_at_height"),
        ("rigid body's own frequency sqrt(M g c / I), static CoP with the feet's weight", "rigid_body"),
        ("full nonlinear model, dynamic CoP, every limit (the ankle bound)", "nonlinear"),
    )
    fwd, back = result.decomposition
    for label, name in steps:
        a, b = getattr(fwd, name), getattr(back, name)
        lines.append(f"| {label} | {_num(a)} | {_num(b)} |")
    mass = p.m1 + p.m2
    lines += [
        "",
        f"The LIP treats the robot as a point mass ({mass:.3f} kg) at a constant height pushed at its CoM. A push on "
        "the rigid body at a height h gives its CoM the velocity P h c / I rather than P / M (I about the ankle, c "
        "the CoM's distance from it): the second row. The body's inertia about its own CoM slows its fall, so its "
        "pendulum frequency is sqrt(M g c / I) rather than sqrt(g / z), and the feet's weight enters the vertical "
        "force that bounds the CoP: the third row, a linear estimate of the same rigid body. The last row is the "
        "optimisation on the full model: the CoP there is the dynamic one (the vertical force drops while the body "
        "rotates and the horizontal force acts through the sole height), the motion is nonlinear, and every limit "
        "(torque, hip holding torque, velocity, range, friction) is imposed. The active-constraint column above says "
        "which of them holds the bound; where only the CoP is active the torque limit does not bind.",
    ]
    return lines


def _num(value: float | None) -> str:
    return "—" if value is None else f"{value:.3f}"


def plot_motion(record: BoundRecord, params: TwoLinkParams, settings: BoundSettings, *, ax: Any = None) -> Figure:
    """Joint angles, torques against their limits and the CoP against the foot, optimiser and re-simulation.

    ``ax``: three axes to draw on (default: a new figure).

    Parameters
    ----------
    record : BoundRecord
        One bound record: its optimiser solution and its open-loop re-simulation.
    params : TwoLinkParams
        Body parameters of the search.
    settings : BoundSettings
        The search's settings (torque limits, N·m; foot and stance for the CoP bounds, m).
    ax : sequence of matplotlib.axes.Axes or None
        Three axes (angles rad, torques N·m, ground x m, over time s); None: a new 7.5 x 8 in
        figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of the three panels.
    """
    if ax is None:
        fig = Figure(figsize=(7.5, 8.0), layout="constrained")
        axes = fig.subplots(3, 1, sharex=True)
    else:
        axes = ax
        fig = axes[0].get_figure()
    sol, sim, o = record.solution, record.simulation, settings.ocp
    crit = o.criteria
    assert crit.foot is not None
    for i, name in enumerate(("q1 (ankle)", "q2 (hip)")):
        axes[0].plot(sim.t, sim.x[:, i], label=f"{name}, re-simulated")
        axes[0].plot(sol.t, sol.x[:, i], ".", ms=2, color=f"C{i}", label=f"{name}, optimiser nodes")
    axes[0].set_ylabel("angle (rad)")
    for i, name in enumerate(("tau1 (ankle)", "tau2 (hip)")):
        axes[1].plot(sim.t, sim.u[:, i], color=f"C{i}", label=name)
        axes[1].axhline(o.torque_limit[i], color=f"C{i}", ls="--", lw=0.7)
        axes[1].axhline(-o.torque_limit[i], color=f"C{i}", ls="--", lw=0.7)
    axes[1].set_ylabel("torque (N·m)")
    bq = balance_quantities(sim.x, sim.u, params, foot=crit.foot, stance=crit.stance)
    back, front = crit.stance.support_interval(crit.foot)
    axes[2].plot(sim.t, bq.cop, label="CoP")
    axes[2].plot(sim.t, bq.capture_point, lw=0.8, label="capture point")
    axes[2].axhline(front, color="k", ls="--", lw=0.7, label="toe / heel")
    axes[2].axhline(back, color="k", ls="--", lw=0.7)
    axes[2].set_ylabel("x on the ground (m)")
    axes[2].set_xlabel("time (s)")
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    axes[0].set_title(
        f"{record.mode}, {record.direction} push {record.impulse:.3f} N·s at {record.height:.3f} m: optimal recovery"
    )
    return fig


def write(result: BoundResult, out: str | Path, *, animation: bool = True) -> list[Path]:
    """Write bound.json, bound.md, the motion figures and the animation into ``out``; return the paths.

    Parameters
    ----------
    result : BoundResult
        A finished search.
    out : str or Path
        Output folder; created if needed. Each file is written atomically.
    animation : bool
        Also write ``bound.gif`` and ``bound.mp4`` (the ankle+hip forward optimum, or the
        first record, at 25 frames per second).

    Returns
    -------
    list of Path
        ``bound.json``, ``bound.md``, ``bound-<mode>-<direction>.png`` / ``.svg`` for each
        record at the first height, then the animation files.
    """
    from biped_balance.reports.animation import render_frames, write_animation

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    payload = {
        "params": result.params.as_dict(),
        "settings": settings_dict(result.settings),
        "records": [r.as_dict() for r in result.records],
        "decomposition": [d.__dict__ for d in result.decomposition],
        "seconds": result.seconds,
        "owner": result.owner,
        "provenance": {
            "toolkit": f"biped-balance {__version__}",
            "written": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        },
    }
    paths = [write_json(out / "bound.json", payload), atomic_write_text(out / "bound.md", render(result))]
    first = result.records[0].height
    for r in result.records:
        if r.height == first:
            paths += save_figure(plot_motion(r, result.params, result.settings), out / f"bound-{r.mode}-{r.direction}")
    if animation:
        pick = next((r for r in result.records if (r.mode, r.direction) == ("ankle+hip", "forward")), result.records[0])
        crit = result.settings.ocp.criteria
        assert crit.foot is not None
        push = Push("impulse", pick.impulse * (1 if pick.direction == "forward" else -1), pick.height)
        frames = render_frames(pick.simulation, result.params, fps=25.0, foot=crit.foot, stance=crit.stance, push=push)
        paths += write_animation(frames, out / "bound", fps=25.0)
    return paths

"""What the explorer computes for one configuration: a run, its balance quantities, a basin, push limits.

Every quantity comes from the library: the closed loop from the compiled
batch kernel (:func:`biped_balance.sim.kernel.run_batch`), the CoM / ZMP /
capture point from :func:`biped_balance.model.contact.balance_quantities`,
the basin from :func:`biped_balance.studies.search.basin.compute`, the push limits
from :func:`biped_balance.studies.search.push.push_limits` and the design files
from :mod:`biped_balance.io.designs`.  The basin and the push limits depend
on the design only (not on the push or the lean), so :class:`Explorer`
caches them: moving the push slider recomputes only the 4 s run.
"""

from __future__ import annotations

import io
import time
from collections import OrderedDict
from dataclasses import dataclass, replace

import numpy as np

from biped_balance.control.strategies import LQR_STRATEGIES, POLICY_STRATEGIES, strategy_controller, strategy_law
from biped_balance.explore.config import ExplorerConfig
from biped_balance.explore.robots import robot
from biped_balance.io.designs import design_for, export_text
from biped_balance.model.contact import balance_quantities
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.events import OUTCOME_LABELS, outcome_codes
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.pushes import push_point
from biped_balance.sim.policy_loop import run_closed_loop
from biped_balance.studies.search import basin
from biped_balance.studies.search.push import push_limits

__all__ = ["BASIN_GRID", "POLICY_BASIN_GRID", "Explorer", "ExplorerResult", "PushBars", "Run"]

BASIN_GRID = (25, 21)
"""Basin map resolution (impulse x height)."""
POLICY_BASIN_GRID = (9, 7)
"""The coarser basin map of a policy strategy (MPC, capture point: a QP per step, about 100x the kernel's cost)."""


@dataclass(frozen=True, eq=False)
class Run:
    """One closed-loop run and its balance quantities (n samples).

    Attributes
    ----------
    t : ndarray (n,)
        s.
    x : ndarray (n, 4)
        [q1, q2, dq1, dq2], rad and rad/s.
    u : ndarray (n, 2)
        Joint torques [ankle, hip], N·m.
    hip, head : ndarray (n, 2)
        (x, z) of the hip joint and the top of the trunk, m from the ankle axis.
    com : ndarray (n, 2)
        Whole-body CoM, m.
    zmp, capture_point : ndarray (n,)
        x on the ground, m.
    toe_margin, heel_margin : ndarray (n,)
        CoP distance inside the support interval's front and back ends, m.
    push_force : ndarray (n,)
        Horizontal push force, N (impulses: 0).
    push_at : ndarray (2,)
        Pushed point at the push's start, m.
    outcome : str
        An :data:`OUTCOME_LABELS` name ("recovered", a failure event, or "not-settled").
    event_time : float or None
        s, when a failure event ended the run.
    return_time : float or None
        s, when the robot settled within the return band.
    """

    t: FloatArray
    x: FloatArray
    u: FloatArray
    hip: FloatArray
    head: FloatArray
    com: FloatArray
    zmp: FloatArray
    capture_point: FloatArray
    toe_margin: FloatArray
    heel_margin: FloatArray
    push_force: FloatArray
    push_at: FloatArray
    outcome: str
    event_time: float | None
    return_time: float | None

    def csv(self) -> str:
        """The run as CSV text (one row per sample, SI units)."""
        cols = {
            "t": self.t,
            "q1": self.x[:, 0],
            "q2": self.x[:, 1],
            "dq1": self.x[:, 2],
            "dq2": self.x[:, 3],
            "tau1": self.u[:, 0],
            "tau2": self.u[:, 1],
            "com_x": self.com[:, 0],
            "com_z": self.com[:, 1],
            "zmp": self.zmp,
            "capture_point": self.capture_point,
            "toe_margin": self.toe_margin,
            "heel_margin": self.heel_margin,
            "push_force": self.push_force,
        }
        buf = io.StringIO()
        np.savetxt(
            buf, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="", fmt="%.9g"
        )
        return buf.getvalue()


@dataclass(frozen=True, eq=False)
class PushBars:
    """Largest recovered impulse of every strategy at the page's push height.

    Attributes
    ----------
    strategies : tuple of str
    forward, backward : ndarray (len(strategies),)
        N·s (magnitudes).
    height : float
        m above the ankle.
    """

    strategies: tuple[str, ...]
    forward: FloatArray
    backward: FloatArray
    height: float


@dataclass(frozen=True, eq=False)
class ExplorerResult:
    """Everything the page shows for one configuration.

    Attributes
    ----------
    config : ExplorerConfig
    run : Run
    basin : biped_balance.studies.search.basin.BasinMap
        Outcomes over (impulse, height) from upright for the page's design.
    bars : PushBars
    support : (float, float)
        Support interval [back, front] on the ground, m from the ankle axis.
    torque_limit : (float, float)
        N·m.
    joint_range : ((float, float), (float, float))
        rad.
    design_json, design_c : str
        The design in the ``export`` formats.
    seconds : dict of str to float
        Compute time of each part, s (0 when it came from the cache).
    """

    config: ExplorerConfig
    run: Run
    basin: basin.BasinMap
    bars: PushBars
    support: tuple[float, float]
    torque_limit: tuple[float, float]
    joint_range: tuple[tuple[float, float], tuple[float, float]]
    design_json: str
    design_c: str
    seconds: dict[str, float]


def _design_key(config: ExplorerConfig) -> ExplorerConfig:
    # Fields that do not change the design or its basin / push limits map to one key.
    return replace(
        config, impulse=1.0, direction="forward", push="impulse", force_duration=0.05, lean_q1=0.0, lean_q2=0.0
    )


class Explorer:
    """Computes :class:`ExplorerResult` s, caching what depends on the design only.

    Parameters
    ----------
    cache_size : int, keyword-only
        Designs kept (basins, push bars, design files).
    """

    def __init__(self, *, cache_size: int = 16) -> None:
        self._cache: OrderedDict[tuple[ExplorerConfig, float], tuple[basin.BasinMap, PushBars, str, str]] = (
            OrderedDict()
        )
        self._size = cache_size

    def compute(self, config: ExplorerConfig) -> ExplorerResult:
        """All views of ``config`` (see :class:`ExplorerResult`)."""
        seconds: dict[str, float] = {}
        start = time.perf_counter()
        run = simulate_run(config)
        seconds["run"] = time.perf_counter() - start
        key = (_design_key(config), config.push_height)
        if key in self._cache:
            self._cache.move_to_end(key)
            seconds["basin"] = seconds["bars"] = 0.0
        else:
            self._cache[key] = self._design_views(config, seconds)
            while len(self._cache) > self._size:
                self._cache.popitem(last=False)
        basin_map, bars, as_json, as_c = self._cache[key]
        s = config.settings()
        crit = s.criteria
        assert crit.joint_range is not None
        return ExplorerResult(
            config=config,
            run=run,
            basin=basin_map,
            bars=bars,
            support=crit.stance.support_interval(crit.foot or NAO_FOOT),
            torque_limit=s.torque_limit,
            joint_range=crit.joint_range,
            design_json=as_json,
            design_c=as_c,
            seconds=seconds,
        )

    @staticmethod
    def _design_views(config: ExplorerConfig, seconds: dict[str, float]) -> tuple[basin.BasinMap, PushBars, str, str]:
        params, s = config.params(), config.settings()
        start = time.perf_counter()
        top = params.l1 + params.l2
        span = robot(config.robot).impulse_span
        basin_map = basin.compute(
            params,
            config.strategy,
            axes=("impulse", "height"),
            ranges=((-span, span), (0.0, top)),
            grid=POLICY_BASIN_GRID if config.strategy in POLICY_STRATEGIES else BASIN_GRID,
            settings=s,
        )
        seconds["basin"] = time.perf_counter() - start
        start = time.perf_counter()
        controllers = [strategy_controller(name, params, s) for name in LQR_STRATEGIES]
        limits = push_limits(
            [params] * len(LQR_STRATEGIES),
            controllers,
            [config.push_height],
            settings=s,
            period=config.controller_period,
        )
        bars = PushBars(
            strategies=LQR_STRATEGIES,
            forward=np.array([lim[0].impulse for lim in limits]),
            backward=np.array([lim[1].impulse for lim in limits]),
            height=config.push_height,
        )
        seconds["bars"] = time.perf_counter() - start
        if config.strategy in POLICY_STRATEGIES:
            return basin_map, bars, *_policy_note(config)
        design = design_for(config.strategy, params, s, name=f"explorer {config.strategy} on {config.robot}")
        period = config.controller_period
        return (
            basin_map,
            bars,
            export_text(design, fmt="json", period=period),
            export_text(design, fmt="c", period=period),
        )


def _policy_note(config: ExplorerConfig) -> tuple[str, str]:
    """The design downloads of a policy strategy: what it is, and why there are no gains to export."""
    import json

    note = (
        f"{config.strategy} is a policy (a constrained QP every control period), not fixed gains: there is no "
        "K and u0 to export; run it with biped_balance.control.strategies.strategy_law"
    )
    doc = {"strategy": config.strategy, "robot": config.robot, "kind": "policy", "note": note}
    return json.dumps(doc, indent=2) + "\n", f"/* {note} */\n"


def simulate_run(config: ExplorerConfig) -> Run:
    """The closed loop of ``config`` on the nonlinear model (kernel or policy loop), with its balance quantities."""
    params, s = config.params(), config.settings()
    law = strategy_law(config.strategy, params, s, period=config.controller_period)
    push = config.push_event()
    x0 = np.array([[config.lean_q1, config.lean_q2, 0.0, 0.0]])
    batch = run_closed_loop(
        params,
        law,
        x0,
        duration=s.duration,
        dt=s.dt,
        pushes=[push],
        criteria=s.criteria,
        band=s.band,
        period=config.controller_period,
        record=True,
    )
    assert batch.t is not None and batch.x is not None and batch.u is not None
    t, x, u = batch.t, batch.x[0], batch.u[0]
    event_time = float(batch.event_time[0]) if np.isfinite(batch.event_time[0]) else None
    if event_time is not None:  # the kernel keeps the state after the event frozen: cut there
        keep = t <= event_time + 0.5 * s.dt
        t, x, u = t[keep], x[keep], u[keep]
    force = np.array([push.force_at(float(ti)) if push else 0.0 for ti in t])
    height = config.push_height
    bq = balance_quantities(
        x, u, params, foot=s.criteria.foot or NAO_FOOT, stance=s.criteria.stance, push_force=force, push_height=height
    )
    hip = params.l1 * np.column_stack([np.sin(x[:, 0]), np.cos(x[:, 0])])
    head = hip + params.l2 * np.column_stack([np.sin(x[:, 0] + x[:, 1]), np.cos(x[:, 0] + x[:, 1])])
    code = int(outcome_codes(batch.event, batch.recovered)[0])
    ret = float(batch.return_time[0])
    return Run(
        t=t,
        x=x,
        u=u,
        hip=hip,
        head=head,
        com=bq.com,
        zmp=bq.cop,
        capture_point=bq.capture_point,
        toe_margin=bq.toe_margin,
        heel_margin=bq.heel_margin,
        push_force=force,
        push_at=push_point(x0[0, :2], height, params),
        outcome=OUTCOME_LABELS[code],
        event_time=event_time,
        return_time=ret if code == 0 and np.isfinite(ret) else None,
    )

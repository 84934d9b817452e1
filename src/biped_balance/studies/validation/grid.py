"""The validation's push grid (:mod:`biped_balance.studies.validation.study`): every strategy under every impulse.

Each validated strategy under each impulse at the trunk's CoM on the
linear and nonlinear predictions (the compiled kernel, with the measurement
delay) and on the MuJoCo twin and NAO (:func:`push_grid`, one
:class:`GridRow` per push, each outcome a :class:`TrialResult`); fall / no
fall of one against another as confusion tables (:func:`confusion`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_balance.control.law import Controller
from biped_balance.control.strategies import Strategy, StrategySettings, strategy_controller
from biped_balance.model.events import Event
from biped_balance.model.params import TwoLinkParams
from biped_balance.model.pushes import Push
from biped_balance.mujoco.cache import ModelCache
from biped_balance.mujoco.multibody import NaoRun
from biped_balance.mujoco.nao import run_nao
from biped_balance.mujoco.twin import TwinRun, run_twin
from biped_balance.sim.kernel import BatchMetrics, Imperfections, run_batch
from biped_balance.sim.policy_loop import Policy
from biped_balance.sim.result import Trajectory
from biped_balance.sim.simulate import simulate_batch
from biped_balance.studies.validation.parts import (
    DT,
    MODELS,
    PREDICTIONS,
    VALIDATED_STRATEGIES,
    finite_or_none,
    peak_torque,
    return_to,
)

__all__ = ["Confusion", "GridRow", "TrialResult", "confusion", "model_runs", "push_grid"]


@dataclass(frozen=True)
class TrialResult:
    """One push on one model or prediction.

    Attributes
    ----------
    falls : bool
    event : str
        :class:`~biped_balance.model.events.Event` label.
    event_time, return_time : float or None
        s.
    peak_torque : list of 2 floats
        N·m, [ankle, hip].
    peak_knee, peak_foot_pitch : float or None
        rad, NAO only.
    """

    falls: bool
    event: str
    event_time: float | None
    return_time: float | None
    peak_torque: list[float]
    peak_knee: float | None = None
    peak_foot_pitch: float | None = None

    @classmethod
    def of(cls, run: Trajectory, band: float, reference: Any = 0.0) -> TrialResult:
        """The outcome of a recorded run (return time to ``reference``).

        Parameters
        ----------
        run : Trajectory
            A recorded run: the toolkit's, the twin's or NAO's (then the knee and foot pitch too).
        band : float
            Recovery band on both joint angles, rad.
        reference : float or array_like, shape (2,)
            The angles returned to, rad (NAO's standing posture, say).

        Returns
        -------
        TrialResult
            Falls, event and its time (s), return time (s, None if fallen or not back), peak torques (N·m).
        """
        back = None if run.failed else return_to(run.t, run.q, band, reference)
        knee = float(np.abs(run.knee).max()) if isinstance(run, NaoRun) else None
        foot = float(np.abs(run.foot_pitch).max()) if isinstance(run, NaoRun) else None
        return cls(
            falls=run.failed,
            event=run.event.label,
            event_time=run.event_time,
            return_time=back,
            peak_torque=peak_torque(run.u),
            peak_knee=knee,
            peak_foot_pitch=foot,
        )

    @classmethod
    def of_batch(cls, batch: BatchMetrics, i: int) -> TrialResult:
        """The outcome of member ``i`` of a two-link batch (kernel or policy loop).

        Parameters
        ----------
        batch : BatchMetrics
            The batch's metrics.
        i : int
            The member's index.

        Returns
        -------
        TrialResult
            Falls, event and its time (s), return time (s), peak torques (N·m); no NAO fields.
        """
        return cls(
            falls=bool(batch.event[i] != 0),
            event=Event(int(batch.event[i])).label,
            event_time=finite_or_none(batch.event_time[i]),
            return_time=finite_or_none(batch.return_time[i]),
            peak_torque=batch.peak_torque[i].tolist(),
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (the NAO fields only on NAO)."""
        out: dict[str, Any] = {
            "falls": self.falls,
            "event": self.event,
            "event_time": self.event_time,
            "return_time": self.return_time,
            "peak_torque": self.peak_torque,
        }
        if self.peak_knee is not None:
            out |= {"peak_knee": self.peak_knee, "peak_foot_pitch": self.peak_foot_pitch}
        return out


@dataclass(frozen=True)
class GridRow:
    """One (strategy, impulse) of the push grid on every prediction and model."""

    strategy: str
    impulse: float
    linear: TrialResult
    nonlinear: TrialResult
    twin: TrialResult
    nao: TrialResult

    def source(self, name: str) -> TrialResult:
        """The outcome of ``name`` (one of :data:`PREDICTIONS` or :data:`MODELS`).

        Parameters
        ----------
        name : {"linear", "nonlinear", "twin", "nao"}
            The prediction or model.

        Returns
        -------
        TrialResult
            Its outcome of this push.
        """
        return {"linear": self.linear, "nonlinear": self.nonlinear, "twin": self.twin, "nao": self.nao}[name]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping."""
        return {"strategy": self.strategy, "impulse": self.impulse} | {
            k: self.source(k).as_dict() for k in (*PREDICTIONS, *MODELS)
        }


@dataclass(frozen=True)
class Confusion:
    """Fall / no fall of ``a`` against ``b`` over the grid: counts keyed ``{a}_{falls|stands}_{b}_{falls|stands}``."""

    a: str
    b: str
    counts: Mapping[str, int]
    agreement: float
    rows: int

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping."""
        return {"counts": dict(self.counts), "agreement": self.agreement, "rows": self.rows}


def confusion(rows: tuple[GridRow, ...], a: str, b: str) -> Confusion:
    """The confusion table of ``a`` against ``b`` (prediction or model names).

    Parameters
    ----------
    rows : tuple of GridRow
        The push grid (at least one row).
    a, b : {"linear", "nonlinear", "twin", "nao"}
        The prediction or model compared, and the one compared with.

    Returns
    -------
    Confusion
        The four fall / stand counts and the fraction of rows on which the two agree.
    """
    counts = {
        f"{a}_{x}_{b}_{y}": sum(
            1 for r in rows if r.source(a).falls == (x == "falls") and r.source(b).falls == (y == "falls")
        )
        for x in ("falls", "stands")
        for y in ("falls", "stands")
    }
    agree = counts[f"{a}_falls_{b}_falls"] + counts[f"{a}_stands_{b}_stands"]
    return Confusion(a=a, b=b, counts=counts, agreement=agree / len(rows), rows=len(rows))


def model_runs(
    params: TwoLinkParams,
    law: Controller | Policy,
    push: Push | None,
    duration: float,
    period: float,
    delay: int,
    models: ModelCache,
) -> tuple[TwinRun, NaoRun]:
    """One push on the MuJoCo twin and on NAO (each compiled once in ``models``), at ``period`` with ``delay``.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants of the twin.
    law : Controller or Policy
        The control law, sampled at ``period``.
    push : Push or None
        The push (None: none).
    duration : float
        Simulated time, s.
    period : float
        Controller period, s.
    delay : int
        Measurement delay, controller periods.
    models : ModelCache
        Compiles the twin and NAO once.

    Returns
    -------
    twin : TwinRun
        The run on the twin, from upright at rest.
    nao : NaoRun
        The run on NAO's multi-body model, from its standing posture.
    """
    twin = run_twin(
        params, law, np.zeros(4), duration=duration, period=period, push=push, delay=delay, model=models.twin(params)
    )
    nao = run_nao(law, push=push, duration=duration, period=period, delay=delay, model=models.nao())
    return twin, nao


def push_grid(
    params: TwoLinkParams,
    *,
    period: float,
    duration: float,
    delay: int,
    impulses: tuple[float, ...],
    standing: Mapping[Strategy, NaoRun],
    models: ModelCache,
    progress: Any = None,
) -> tuple[GridRow, ...]:
    """Every strategy under every impulse at the trunk's CoM on the predictions, the twin and NAO.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants of the predictions, the twin and the controller designs.
    period : float, keyword-only
        Controller period, s (a multiple of the 1 ms step).
    duration : float, keyword-only
        Simulated time of each push, s.
    delay : int, keyword-only
        Measurement delay, controller periods (on the kernel, the twin and NAO).
    impulses : tuple of float, keyword-only
        The pushes at the trunk's CoM, N·s (signed: > 0 forward).
    standing : Mapping of str to NaoRun, keyword-only
        NAO standing unpushed under each strategy of
        :data:`~biped_balance.studies.validation.parts.VALIDATED_STRATEGIES`: its final
        posture is what NAO's return time is measured to.
    models : ModelCache, keyword-only
        Compiles each MuJoCo model once for every run of the protocol.
    progress : tqdm-like, optional, keyword-only
        Its ``update()`` is called once per strategy; None: no progress.

    Returns
    -------
    tuple of GridRow
        One row per (strategy, impulse), strategies in the order of
        :data:`~biped_balance.studies.validation.parts.VALIDATED_STRATEGIES`.
    """
    settings = StrategySettings(duration=duration, dt=DT)
    height = params.l1 + params.lc2
    imperfect = Imperfections(delay=delay) if delay else None
    rows = []
    for name in VALIDATED_STRATEGIES:
        controller = strategy_controller(name, params, settings)
        pushes: list[Push | None] = [Push("impulse", p, height) for p in impulses]
        zeros = np.zeros((len(impulses), 4))
        common: dict[str, Any] = {
            "duration": duration,
            "dt": DT,
            "pushes": pushes,
            "criteria": settings.criteria,
            "period": period,
        }
        nonlinear = run_batch(params, controller, zeros, band=settings.band, imperfections=imperfect, **common)
        linear = simulate_batch(params, controller, zeros, dynamics="linear", **common)
        eq = standing[name].q[-1]
        for i, impulse in enumerate(impulses):
            lin = linear.member(i)
            twin, nao = model_runs(params, controller, pushes[i], duration, period, delay, models)
            kernel = TrialResult.of_batch(nonlinear, i)
            rows.append(
                GridRow(
                    strategy=name,
                    impulse=impulse,
                    linear=TrialResult.of(lin, settings.band),
                    nonlinear=kernel,
                    twin=TrialResult.of(twin, settings.band),
                    nao=TrialResult.of(nao, settings.band, eq),
                )
            )
        if progress is not None:
            progress.update()
    return tuple(rows)

"""The one-step check: the largest push the scripted step recovers on the MuJoCo NAO, beside the pendulum's.

:func:`one_step_limit` bisects the impulse; each trial is :func:`~.script.run_step`
with the step that :func:`~biped_balance.model.lip.predicted_step`
plans (touchdown at the step time, at the capture point clipped to the step
length) and the stance CoP at the pendulum's reach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from biped_balance.model.lip import (
    NAO_STEPS,
    StepLimits,
    capture_region,
    predicted_step,
    stepping_limits,
)
from biped_balance.model.params import TwoLinkParams
from biped_balance.model.pushes import Push
from biped_balance.mujoco.engine import load_mujoco
from biped_balance.mujoco.step.planar import planar_nao_model
from biped_balance.mujoco.step.script import StepPlan, run_step

__all__ = ["OneStepCheck", "StepTrial", "one_step_limit"]


@dataclass(frozen=True)
class StepTrial:
    """One push and scripted step of :func:`one_step_limit`.

    Attributes
    ----------
    impulse : float
        Signed impulse, N·s.
    step_length : float
        Planned step (signed), m.
    landed_at : float
        Where the right ankle landed, m from the left one.
    predicted_icp : float
        The pendulum's capture point at touchdown, m from the stance ankle.
    touchdown_icp : float
        The MuJoCo robot's (:attr:`StepRun.touchdown_icp`), m.
    recovered : bool
    event : str
        The fall's label (``"none"``), or ``"not at rest"``.
    """

    impulse: float
    step_length: float
    landed_at: float
    predicted_icp: float
    touchdown_icp: float
    recovered: bool
    event: str


@dataclass(frozen=True)
class OneStepCheck:
    """The simulated one-step limit on the MuJoCo NAO against the pendulum's prediction.

    Attributes
    ----------
    direction : int
        +1 forward, -1 backward.
    height : float
        Push height above the ankle, m.
    predicted : float
        The pendulum's one-step limit ``P_1`` (magnitude), N·s.
    simulated : float
        The largest impulse magnitude the scripted step recovered (bisection), N·s.
    bracket : tuple of 2 floats
        [recovered, failed] magnitudes, N·s.
    agreement : float
        ``simulated / predicted``, a fraction.
    landed_reach : float
        The pendulum's ``r_1``: how far beyond the new ankle a capture point
        at touchdown can be caught, m (with the check's ``cop_margin``).
    trials : tuple of StepTrial
        Every run, in the order run.
    """

    direction: int
    height: float
    predicted: float
    simulated: float
    bracket: tuple[float, float]
    agreement: float
    landed_reach: float
    trials: tuple[StepTrial, ...]


def one_step_limit(
    params: TwoLinkParams,
    *,
    height: float,
    direction: int,
    steps: StepLimits = NAO_STEPS,
    cop_margin: float = 0.1,
    span: tuple[float, float] = (0.5, 1.5),
    iterations: int = 8,
    model: Any | None = None,
) -> OneStepCheck:
    """Bisect the largest impulse the scripted one-step recovery survives, beside the prediction.

    Each trial is :func:`run_step` with the step of
    :func:`~biped_balance.model.lip.predicted_step` (touchdown at the
    step time, at the capture point clipped to the step length) and the
    stance CoP at the pendulum's reach (``"foot+torque"``, ``cop_margin`` of
    the toe / heel kept free in both).  The bracket starts at ``span`` times
    the predicted limit; recovery is assumed monotone in the impulse.

    Parameters
    ----------
    params : TwoLinkParams
        The two-link model of the prediction.
    height : float, keyword-only
        Push height above the ankle axis, m.
    direction : int, keyword-only
        +1 forward, -1 backward.
    steps : StepLimits, keyword-only
        Step length and time, stance ankle torque.
    cop_margin : float, keyword-only
        Fraction of the foot kept free at the toe and heel.
    span : (float, float), keyword-only
        The bracket, as multiples of the predicted limit.
    iterations : int, keyword-only
        Bisection steps.
    model : mujoco.MjModel, optional, keyword-only
        A compiled :func:`~biped_balance.mujoco.step.planar.planar_nao_model`.

    Returns
    -------
    OneStepCheck
        The predicted and the bisected limit (N·s) and the trials.
    """
    region = capture_region(params, direction=direction, steps=steps, cop_margin=cop_margin)
    limit = next(
        s for s in stepping_limits(params, [height], steps=steps, cop_margin=cop_margin) if s.direction == direction
    )
    predicted = limit.stepping[0]
    model = planar_nao_model() if model is None else model
    data = load_mujoco().MjData(model)
    trials: list[StepTrial] = []

    def trial(magnitude: float) -> bool:
        impulse = direction * magnitude
        step = predicted_step(params, impulse, height, steps=steps, cop_margin=cop_margin)
        plan = StepPlan(step_time=step.step_time, step_length=step.step_length, stance_cop=region.stance_reach)
        run = run_step(Push("impulse", impulse, height), plan, model=model, data=data)
        event = str(run.event) if run.event.failed or run.recovered else "not at rest"
        trials.append(
            StepTrial(
                impulse,
                step.step_length,
                run.landed_at,
                step.capture_point,
                run.touchdown_icp,
                run.recovered,
                event,
            )
        )
        return run.recovered

    lo, hi = span[0] * predicted, span[1] * predicted
    if not trial(lo):
        return OneStepCheck(direction, height, predicted, 0.0, (0.0, lo), 0.0, region.landed_reach, tuple(trials))
    if trial(hi):
        ratio = hi / predicted
        return OneStepCheck(direction, height, predicted, hi, (hi, math.inf), ratio, region.landed_reach, tuple(trials))
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if trial(mid) else (lo, mid)
    return OneStepCheck(direction, height, predicted, lo, (lo, hi), lo / predicted, region.landed_reach, tuple(trials))

"""The trials of the robustness study (:mod:`biped_balance.studies.robustness.study`): what each family changes.

For one design, family and level, :func:`trial_batch` gives the robots,
controller, pushes, period and imperfections of the trials
(:class:`TrialBatch`); :func:`nominal_batch` the unperturbed ones and
:func:`is_nominal` whether a level reproduces them; :func:`run_trials` runs a
batch on the two-link kernel (a policy's on the policy loop,
:mod:`biped_balance.studies.robustness.policies`).

Families (level and unit):

``model-error``
    ±x (fraction): the robot's masses, lengths, CoM positions, inertias and
    friction coefficients each scaled by ``1 + x u``, ``u`` uniform in
    [-1, 1], drawn once per sample (the same draws at every level: common
    random numbers), while the controller keeps the gains designed for the
    nominal model.  A CoM position is kept below 0.95 of its link's length.
``angle-noise``, ``rate-noise``
    rad and rad/s: standard deviation of Gaussian noise on the measured
    angles (q1, q2) and rates (dq1, dq2) at each control update.
``torque-noise``
    N·m: standard deviation added to each commanded torque.
``torque-lag``
    s: time constant of a first-order torque response.
``delay``
    Control periods of measurement delay.
``period-zoh``
    s: controller period, the continuous gains held (zero-order hold); 0 is
    an update at every integration step.
``period-dlqr``
    s: controller period with the LQR part redesigned for the sampled system
    (discrete LQR of the zero-order-hold discretisation with the design's Q
    and R, :func:`biped_balance.control.redesign.discrete_controller_of`; PD rows and
    the ankle strategy's hip servo kept); 0 keeps the continuous design.  Not
    applicable to a plain PD (nothing to redesign).
``torque-limit``
    N·m per pitch joint: NAO's continuous 3.023 N·m and its stall 7.78 N·m
    (:data:`biped_balance.model.nao.JOINT_TORQUE`, :data:`~biped_balance.model.nao.JOINT_STALL_TORQUE`).
    The two-link model lumps both legs, so its ankle and hip limits are two
    joints in parallel, 2x the level (:data:`biped_balance.model.nao.NAO_TORQUE_LIMIT`
    = 6.046 N·m = 2 x 3.023 N·m).

The noise, lag and delay families use the batch kernel's ``imperfections``
(counter-based noise: a seed gives the same scores on every run).  The level
that reproduces the design's unperturbed (nominal) run is 0 for every family
except ``period-zoh`` (the spec's own control period) and ``torque-limit``
(the design's own limit); at that level the trials are bit for bit the
nominal ones (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, TypeAlias

import numpy as np

from biped_balance.control.law import Controller
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.nao import JOINT_TORQUE
from biped_balance.model.params import TwoLinkParams, model_error_draws, perturbed_params
from biped_balance.model.pushes import Push
from biped_balance.sim.kernel import BatchMetrics, Imperfections, run_batch
from biped_balance.sim.policy_loop import Policy
from biped_balance.studies.robustness.spec import FAMILIES, MUJOCO_FAMILIES, RobustnessSpec

if TYPE_CHECKING:
    from biped_balance.io.designs import ControllerDesign
    from biped_balance.studies.robustness.policies import PolicyDesign

    Design: TypeAlias = ControllerDesign | PolicyDesign

__all__ = ["TrialBatch", "discrete_design", "is_nominal", "model_draws", "nominal_batch", "run_trials", "trial_batch"]


@dataclass(frozen=True, eq=False)
class TrialBatch:
    """The trials of one (design, family, level)."""

    params: list[TwoLinkParams]
    controller: Controller | Policy
    pushes: list[Push]
    period: float | None
    imperfections: Imperfections | None = None  # the two-link engine
    delay: int = 0
    torque_limit: tuple[float, float] | None = None  # MuJoCo actuator range


def model_draws(spec: RobustnessSpec) -> FloatArray:
    """The model-error draws of ``spec``: u uniform in [-1, 1], shape (samples, 12)."""
    # One draw per sample, shared by every level and design (common random numbers).
    return np.array(model_error_draws(spec.samples, spec.seed, stream=1))


def _nominal_limit(controller: Controller) -> float | None:
    lim = controller.torque_limit
    return float(lim[0]) / 2 if lim[0] == lim[1] and math.isfinite(lim[0]) else None


def discrete_design(design: ControllerDesign, period: float) -> Controller | None:
    """The design with its LQR rows redesigned for ``period`` (None: no LQR part to redesign)."""
    from biped_balance.control.analysis import DesignError
    from biped_balance.control.redesign import discrete_controller_of

    if design.strategy == "pd":
        return None
    try:
        return discrete_controller_of(design, period)
    except DesignError:  # its K is not the LQR of its own Q and R
        return None


def _imperfections(family: str, level: float, seed: int) -> Imperfections:
    """The kernel's imperfections of one noise, lag or delay level."""
    # Each family its own noise stream, the same at every level (common random numbers).
    stream = seed * 16 + list(FAMILIES).index(family)
    return Imperfections(
        angle_noise=level if family == "angle-noise" else 0.0,
        rate_noise=level if family == "rate-noise" else 0.0,
        torque_noise=level if family == "torque-noise" else 0.0,
        torque_lag=level if family == "torque-lag" else 0.0,
        delay=round(level) if family == "delay" else 0,
        seed=stream,
    )


def trial_batch(design: Design, spec: RobustnessSpec, family: str, level: float) -> TrialBatch | None:
    """The trials of ``family`` at ``level`` (None: not applicable to this design or engine)."""
    from biped_balance.studies.robustness.policies import PolicyDesign, policy_trial_batch

    if isinstance(design, PolicyDesign):
        return policy_trial_batch(design, spec, family, level)
    pushes = spec.pushes()
    robot = spec.robot
    c = design.controller
    period = spec.period
    samples = spec.samples if FAMILIES[family].sampled else 1
    if spec.engine != "two-link":
        if family not in MUJOCO_FAMILIES[spec.engine]:
            return None
        if spec.engine == "mujoco-twin" and family == "delay" and level > 1:
            return None  # the twin delays by one period or none
        if spec.engine == "mujoco" and family == "torque-limit" and level > JOINT_TORQUE:
            return None  # the multi-body motors saturate at their own limit
        samples = spec.samples if family == "model-error" else 1
    params = [robot] * (samples * len(pushes))
    members = pushes * samples
    if family == "model-error":
        draws = model_draws(spec)
        params = [perturbed_params(robot, level, draws[i // len(pushes)]) for i in range(len(members))]
        return TrialBatch(params, c, members, period)
    if family in ("period-zoh", "period-dlqr"):
        period = level if level > 0 else None
        if spec.engine != "two-link" and period is None:
            return None  # the twin always runs at a controller period
        if family == "period-dlqr" and period is not None:
            sampled = discrete_design(design, period)
            if sampled is None:
                return None
            c = sampled
        return TrialBatch(params, c, members, period)
    if family == "torque-limit":
        limit = (2.0 * level, 2.0 * level)
        return TrialBatch(params, replace(c, torque_limit=np.array(limit)), members, period, torque_limit=limit)
    if spec.engine != "two-link":
        return TrialBatch(params, c, members, period, delay=round(level))
    return TrialBatch(params, c, members, period, imperfections=_imperfections(family, level, spec.seed))


def nominal_batch(design: Design, spec: RobustnessSpec) -> TrialBatch:
    """The unperturbed trials: the design's own controller on the robot at the spec's period."""
    from biped_balance.studies.robustness.policies import PolicyDesign, policy_nominal_batch

    if isinstance(design, PolicyDesign):
        return policy_nominal_batch(design, spec)
    return TrialBatch([spec.robot] * len(spec.pushes()), design.controller, spec.pushes(), spec.period)


def is_nominal(design: Design, spec: RobustnessSpec, family: str, level: float) -> bool:
    """Whether ``level`` of ``family`` reproduces the unperturbed run of ``design``."""
    from biped_balance.studies.robustness.policies import PolicyDesign

    if isinstance(design, PolicyDesign):  # level 0 of period-dlqr keeps the policy's own period
        lim = design.settings.torque_limit
        return lim[0] == lim[1] and lim[0] / 2 == level if family == "torque-limit" else level == 0
    if family == "period-zoh":
        return (level if level > 0 else None) == spec.period
    if family == "period-dlqr":
        return level == 0 and spec.period is None
    if family == "torque-limit":
        return _nominal_limit(design.controller) == level
    return level == 0


def run_trials(batch: TrialBatch, spec: RobustnessSpec) -> BatchMetrics:
    """The trials of ``batch`` on the compiled kernel, one member each (a policy's on the policy loop)."""
    if not isinstance(batch.controller, Controller):
        from biped_balance.studies.robustness.policies import run_policy_trials

        return run_policy_trials(batch, spec)
    s = spec.settings
    return run_batch(
        batch.params,
        batch.controller,
        np.zeros((len(batch.pushes), 4)),
        duration=s.duration,
        dt=s.dt,
        pushes=list(batch.pushes),
        criteria=s.criteria,
        band=s.band,
        period=batch.period,
        imperfections=batch.imperfections,
    )

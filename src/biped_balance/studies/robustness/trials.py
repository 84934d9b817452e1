"""The trials of the robustness study (:mod:`biped_balance.studies.robustness.study`): what each family changes.

What a trial runs is a :class:`TrialDesign`: for one family and level its
:meth:`~TrialDesign.trial_batch` gives the robots, controller, pushes, period
and imperfections of the trials (:class:`TrialBatch`);
:meth:`~TrialDesign.nominal_batch` the unperturbed ones and
:meth:`~TrialDesign.is_nominal` whether a level reproduces them;
:meth:`~TrialDesign.run_trials` runs a batch on the two-link engine.  Two kinds
implement it: a fixed-gain design
(:class:`biped_balance.studies.robustness.gains.GainDesign`, on the compiled
kernel: :func:`run_kernel_trials`) and a policy such as the MPC
(:class:`biped_balance.studies.robustness.policies.PolicyDesign`, on the policy
loop).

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

from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar

import numpy as np

from biped_balance.control.law import Controller
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.params import TwoLinkParams, model_error_draws
from biped_balance.model.pushes import Push
from biped_balance.sim.kernel import BatchMetrics, Imperfections, run_batch
from biped_balance.sim.policy_loop import Policy
from biped_balance.studies.robustness.spec import FAMILIES, RobustnessSpec

__all__ = ["TrialBatch", "TrialDesign", "kernel_imperfections", "model_draws", "run_kernel_trials"]

LawT = TypeVar("LawT", Controller, Policy)
"""What a batch's trials run: a fixed-gain :class:`~biped_balance.control.law.Controller` or a policy."""


@dataclass(frozen=True, eq=False)
class TrialBatch(Generic[LawT]):
    """The trials of one (design, family, level)."""

    params: list[TwoLinkParams]
    controller: LawT
    pushes: list[Push]
    period: float | None
    imperfections: Imperfections | None = None  # the two-link engine
    delay: int = 0
    torque_limit: tuple[float, float] | None = None  # MuJoCo actuator range


class TrialDesign(Protocol[LawT]):
    """What a robustness trial runs: a fixed-gain design or a policy, each with its own trials per family.

    Attributes: ``name`` (its label in the tables), ``strategy`` (its strategy's name) and ``params`` (the robot it
    is designed for).
    """

    @property
    def name(self) -> str:
        """Its label in the tables."""
        ...

    @property
    def strategy(self) -> str:
        """Its strategy's name."""
        ...

    @property
    def params(self) -> TwoLinkParams:
        """The robot it is designed for."""
        ...

    def labelled(self, name: str) -> TrialDesign[LawT]:
        """The same design under another label.

        Parameters
        ----------
        name : str
            The new label.

        Returns
        -------
        TrialDesign
            A copy of the design labelled ``name``.
        """
        ...

    def trial_batch(self, spec: RobustnessSpec, family: str, level: float) -> TrialBatch[LawT] | None:
        """The trials of ``family`` at ``level`` (None: not applicable to this design or engine).

        Parameters
        ----------
        spec : RobustnessSpec
            The run's robot, pushes, samples, seed, period and engine.
        family : str
            A name from ``FAMILIES``.
        level : float
            The family's level, in its unit (see the module docstring).

        Returns
        -------
        TrialBatch or None
            The trials, or None where the family does not apply.
        """
        ...

    def nominal_batch(self, spec: RobustnessSpec) -> TrialBatch[LawT]:
        """The unperturbed trials.

        Parameters
        ----------
        spec : RobustnessSpec
            The run's robot, pushes and period.

        Returns
        -------
        TrialBatch
            One trial per push of ``spec``, nothing perturbed.
        """
        ...

    def is_nominal(self, spec: RobustnessSpec, family: str, level: float) -> bool:
        """Whether ``level`` of ``family`` reproduces the unperturbed run.

        Parameters
        ----------
        spec : RobustnessSpec
            The run's spec (its period).
        family : str
            A name from ``FAMILIES``.
        level : float
            The family's level, in its unit.

        Returns
        -------
        bool
            True when the trials at this level are the nominal ones.
        """
        ...

    def run_trials(self, batch: TrialBatch[LawT], spec: RobustnessSpec) -> BatchMetrics:
        """The trials of ``batch`` on the two-link engine, one member each, in the batch's order.

        Parameters
        ----------
        batch : TrialBatch
            The trials to run.
        spec : RobustnessSpec
            The run's settings (horizon, step, band, criteria).

        Returns
        -------
        BatchMetrics
            Event, event time, return time and peak torque of each trial.
        """
        ...


def model_draws(spec: RobustnessSpec) -> FloatArray:
    """The model-error draws of ``spec``: u uniform in [-1, 1], shape (samples, 12).

    Parameters
    ----------
    spec : RobustnessSpec
        Its ``samples`` and ``seed`` fix the draws.

    Returns
    -------
    ndarray, shape (samples, 12)
        One row of draws per sample, the same at every level and design.
    """
    # One draw per sample, shared by every level and design (common random numbers).
    return np.array(model_error_draws(spec.samples, spec.seed, stream=1))


def kernel_imperfections(family: str, level: float, seed: int) -> Imperfections:
    """The kernel's imperfections of one noise, lag or delay level.

    Parameters
    ----------
    family : str
        ``"angle-noise"``, ``"rate-noise"``, ``"torque-noise"``, ``"torque-lag"`` or ``"delay"``
        (another family gives no imperfection but the seed).
    level : float
        The level in the family's unit: rad, rad/s, N·m (standard deviations), s (lag time
        constant) or control periods (delay, rounded).
    seed : int
        The run's seed; each family draws its own noise stream from it.

    Returns
    -------
    Imperfections
        The family's one imperfection at ``level``, the others zero.
    """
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


def run_kernel_trials(batch: TrialBatch[Controller], spec: RobustnessSpec) -> BatchMetrics:
    """The trials of a fixed-gain ``batch`` on the compiled kernel, one member each.

    Parameters
    ----------
    batch : TrialBatch
        The robots, controller, pushes, period and imperfections of the trials.
    spec : RobustnessSpec
        The run's settings (horizon, integration step, band, failure criteria).

    Returns
    -------
    BatchMetrics
        Event, event time, return time and peak torque of each trial, in the batch's order.
    """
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

"""The fixed-gain designs in the robustness study: a :class:`~biped_balance.io.designs.ControllerDesign` per trial.

:class:`GainDesign` is the :class:`~biped_balance.studies.robustness.trials.TrialDesign` of a design file's
controller (its gains, limits, PD rows): what each family changes is in
:mod:`biped_balance.studies.robustness.trials`; its trials run on the compiled
batch kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from biped_balance.control.law import Controller
from biped_balance.model.nao import JOINT_TORQUE
from biped_balance.model.params import TwoLinkParams, perturbed_params
from biped_balance.sim.kernel import BatchMetrics
from biped_balance.studies.robustness.spec import FAMILIES, MUJOCO_FAMILIES, RobustnessSpec
from biped_balance.studies.robustness.trials import TrialBatch, kernel_imperfections, model_draws, run_kernel_trials

if TYPE_CHECKING:
    from biped_balance.io.designs import ControllerDesign

__all__ = ["GainDesign", "discrete_design"]


def _nominal_limit(controller: Controller) -> float | None:
    lim = controller.torque_limit
    return float(lim[0]) / 2 if lim[0] == lim[1] and math.isfinite(lim[0]) else None


def discrete_design(design: ControllerDesign, period: float) -> Controller | None:
    """The design with its LQR rows redesigned for ``period`` (None: no LQR part to redesign).

    Parameters
    ----------
    design : ControllerDesign
        The fixed-gain design (a plain ``pd`` has nothing to redesign).
    period : float
        Controller period, s.

    Returns
    -------
    Controller or None
        The discrete-LQR controller at ``period``, or None when the design is a PD or its K is
        not the LQR of its own Q and R.
    """
    from biped_balance.control.analysis import DesignError
    from biped_balance.control.redesign import discrete_controller_of

    if design.strategy == "pd":
        return None
    try:
        return discrete_controller_of(design, period)
    except DesignError:  # its K is not the LQR of its own Q and R
        return None


@dataclass(frozen=True, eq=False)
class GainDesign:
    """A fixed-gain design as a robustness design (:class:`~biped_balance.studies.robustness.trials.TrialDesign`).

    Attributes
    ----------
    design : ControllerDesign
        The design: its controller runs every trial (redesigned for a period by ``period-dlqr``).
    """

    design: ControllerDesign

    @property
    def name(self) -> str:
        """The design's label in the tables."""
        return self.design.name

    @property
    def strategy(self) -> str:
        """The design's strategy."""
        return self.design.strategy

    @property
    def params(self) -> TwoLinkParams:
        """The robot the design is for."""
        return self.design.params

    @property
    def controller(self) -> Controller:
        """The design's controller."""
        return self.design.controller

    def labelled(self, name: str) -> GainDesign:
        """The same design under label ``name``.

        Parameters
        ----------
        name : str
            The new label.

        Returns
        -------
        GainDesign
            A copy of the design named ``name``.
        """
        return GainDesign(replace(self.design, name=name))

    def trial_batch(self, spec: RobustnessSpec, family: str, level: float) -> TrialBatch[Controller] | None:
        """The trials of ``family`` at ``level`` (None: not applicable to this design or engine).

        Parameters
        ----------
        spec : RobustnessSpec
            The run's robot, pushes, samples, seed, period and engine.
        family : str
            A name from ``FAMILIES``.
        level : float
            The family's level, in its unit (see :mod:`biped_balance.studies.robustness.trials`).

        Returns
        -------
        TrialBatch or None
            The trials, or None where the family or level does not apply (on MuJoCo, or a
            ``period-dlqr`` level with no LQR part to redesign).
        """
        pushes = spec.pushes()
        robot = spec.robot
        c = self.design.controller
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
                sampled = discrete_design(self.design, period)
                if sampled is None:
                    return None
                c = sampled
            return TrialBatch(params, c, members, period)
        if family == "torque-limit":
            limit = (2.0 * level, 2.0 * level)
            return TrialBatch(params, replace(c, torque_limit=np.array(limit)), members, period, torque_limit=limit)
        if spec.engine != "two-link":
            return TrialBatch(params, c, members, period, delay=round(level))
        return TrialBatch(params, c, members, period, imperfections=kernel_imperfections(family, level, spec.seed))

    def nominal_batch(self, spec: RobustnessSpec) -> TrialBatch[Controller]:
        """The unperturbed trials: the design's own controller on the robot at the spec's period.

        Parameters
        ----------
        spec : RobustnessSpec
            The run's robot, pushes and period.

        Returns
        -------
        TrialBatch
            One trial per push of ``spec``.
        """
        return TrialBatch([spec.robot] * len(spec.pushes()), self.design.controller, spec.pushes(), spec.period)

    def is_nominal(self, spec: RobustnessSpec, family: str, level: float) -> bool:
        """Whether ``level`` of ``family`` reproduces the unperturbed run of the design.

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
            True for the spec's own period (``period-zoh``), 0 with no period (``period-dlqr``),
            the design's own per-joint limit (``torque-limit``), else level 0.
        """
        if family == "period-zoh":
            return (level if level > 0 else None) == spec.period
        if family == "period-dlqr":
            return level == 0 and spec.period is None
        if family == "torque-limit":
            return _nominal_limit(self.design.controller) == level
        return level == 0

    def run_trials(self, batch: TrialBatch[Controller], spec: RobustnessSpec) -> BatchMetrics:
        """The trials of ``batch`` on the compiled kernel, one member each.

        Parameters
        ----------
        batch : TrialBatch
            The trials to run.
        spec : RobustnessSpec
            The run's settings.

        Returns
        -------
        BatchMetrics
            The metrics of each trial (:func:`~biped_balance.studies.robustness.trials.run_kernel_trials`).
        """
        return run_kernel_trials(batch, spec)

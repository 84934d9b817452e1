"""The policy strategies (MPC, capture point) in the robustness study.

A :class:`PolicyDesign` stands beside the fixed-gain designs
(:class:`biped_balance.studies.robustness.gains.GainDesign`), another
:class:`~biped_balance.studies.robustness.trials.TrialDesign`: a policy of
:func:`biped_balance.control.strategies.strategy_law`, rebuilt where a family
changes what it is designed with.  Per family:

``model-error``
    The policy designed on the nominal robot runs on each perturbed robot
    (one policy-loop batch per model draw: a policy runs one parameter set
    per batch).
``delay``
    Measurement delay in the policy loop (and on MuJoCo).
``period-dlqr``
    The policy redesigned at the level's period (its prediction model and
    horizon steps are the period's); 0 keeps its own period.
``torque-limit``
    The policy redesigned with the level's limits (its constraints are them).
``angle-noise``, ``rate-noise``, ``torque-noise``, ``torque-lag``, ``period-zoh``
    Not applicable: the policy loop simulates no sensor noise or motor lag
    (the kernel's), and a policy has no continuous gains to hold at another
    period.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from biped_balance.control.law import Controller
from biped_balance.control.strategies import POLICY_STRATEGIES, Strategy, StrategySettings, strategy_law
from biped_balance.model.params import ParameterError, TwoLinkParams, perturbed_params
from biped_balance.sim.kernel import BatchMetrics, Imperfections
from biped_balance.sim.policy_loop import Policy, run_closed_loop
from biped_balance.studies.robustness.spec import MUJOCO_FAMILIES, RobustnessSpec
from biped_balance.studies.robustness.trials import TrialBatch, model_draws

__all__ = ["POLICY_FAMILIES", "PolicyDesign", "policy_design", "run_policy_trials"]

POLICY_FAMILIES = ("model-error", "delay", "period-dlqr", "torque-limit")
"""The families that apply to a policy (see the module docstring)."""


@dataclass(frozen=True, eq=False)
class PolicyDesign:
    """A policy strategy as a robustness design.

    Attributes
    ----------
    name : str
        Label in the tables.
    strategy : str
        ``"mpc"`` or ``"capture-point"``.
    params : TwoLinkParams
        The robot it is designed for.
    settings : StrategySettings
        Its limits and support (torque and velocity limits, foot, friction).
    """

    name: str
    strategy: Strategy
    params: TwoLinkParams
    settings: StrategySettings = field(default_factory=StrategySettings)

    def law(self, *, period: float | None = None, torque_limit: tuple[float, float] | None = None) -> Policy:
        """A fresh policy (at ``period`` s, default the DCM's; with ``torque_limit`` N·m, default its own).

        Parameters
        ----------
        period : float or None, keyword-only
            Controller period, s; None: the strategy's default.
        torque_limit : tuple of float or None, keyword-only
            (ankle, hip) torque limits, N·m; None: those of ``settings``.

        Returns
        -------
        Policy
            A new policy of the strategy, designed on ``params``.

        Raises
        ------
        ParameterError
            When the strategy is a fixed-gain one.
        """
        s = self.settings if torque_limit is None else replace(self.settings, torque_limit=torque_limit)
        law = strategy_law(self.strategy, self.params, s, period=period)
        if isinstance(law, Controller):
            raise ParameterError(f"{self.strategy} is a fixed-gain strategy, not a policy")
        return law

    def labelled(self, name: str) -> PolicyDesign:
        """The same policy under label ``name``.

        Parameters
        ----------
        name : str
            The new label.

        Returns
        -------
        PolicyDesign
            A copy named ``name``.
        """
        return replace(self, name=name)

    def nominal_batch(self, spec: RobustnessSpec) -> TrialBatch[Policy]:
        """The unperturbed trials: the policy at the spec's period (its own when None).

        Parameters
        ----------
        spec : RobustnessSpec
            The run's robot, pushes and period.

        Returns
        -------
        TrialBatch
            One trial per push of ``spec``.
        """
        pushes = spec.pushes()
        return TrialBatch([spec.robot] * len(pushes), self.law(period=spec.period), pushes, spec.period)

    def trial_batch(self, spec: RobustnessSpec, family: str, level: float) -> TrialBatch[Policy] | None:
        """The trials of ``family`` at ``level`` for a policy (None: not applicable, see the module docstring).

        Parameters
        ----------
        spec : RobustnessSpec
            The run's robot, pushes, samples, seed, period and engine.
        family : str
            A name from ``FAMILIES``.
        level : float
            The family's level, in its unit.

        Returns
        -------
        TrialBatch or None
            The trials, or None where the family does not apply to a policy or the engine.
        """
        if family not in POLICY_FAMILIES or (spec.engine != "two-link" and family not in MUJOCO_FAMILIES[spec.engine]):
            return None
        pushes = spec.pushes()
        robot = spec.robot
        if family == "model-error":
            if spec.engine != "two-link":
                return None  # as for the gains: the MuJoCo bodies are their own
            draws = model_draws(spec)
            members = pushes * spec.samples
            params = [perturbed_params(robot, level, draws[i // len(pushes)]) for i in range(len(members))]
            return TrialBatch(params, self.law(period=spec.period), members, spec.period)
        base = [robot] * len(pushes)
        if family == "period-dlqr":
            period = level if level > 0 else spec.period
            if spec.engine != "two-link" and period is None:
                return None
            return TrialBatch(base, self.law(period=period), pushes, period)
        if family == "torque-limit":
            limit = (2.0 * level, 2.0 * level)
            law = self.law(period=spec.period, torque_limit=limit)
            return TrialBatch(base, law, pushes, spec.period, torque_limit=limit)
        assert family == "delay"
        delay = round(level)
        if spec.engine != "two-link":
            return TrialBatch(base, self.law(period=spec.period), pushes, spec.period, delay=delay)
        imperfect = Imperfections(delay=delay)
        return TrialBatch(base, self.law(period=spec.period), pushes, spec.period, imperfections=imperfect)

    def is_nominal(self, spec: RobustnessSpec, family: str, level: float) -> bool:
        """Whether ``level`` of ``family`` reproduces the policy's unperturbed run.

        Parameters
        ----------
        spec : RobustnessSpec
            The run's spec (unused: a policy's nominal level does not depend on it).
        family : str
            A name from ``FAMILIES``.
        level : float
            The family's level, in its unit.

        Returns
        -------
        bool
            True for the policy's own per-joint limit (``torque-limit``), else level 0.
        """
        # level 0 of period-dlqr keeps the policy's own period
        lim = self.settings.torque_limit
        return lim[0] == lim[1] and lim[0] / 2 == level if family == "torque-limit" else level == 0

    def run_trials(self, batch: TrialBatch[Policy], spec: RobustnessSpec) -> BatchMetrics:
        """The trials of ``batch`` on the policy loop (:func:`run_policy_trials`).

        Parameters
        ----------
        batch : TrialBatch
            The trials to run.
        spec : RobustnessSpec
            The run's settings.

        Returns
        -------
        BatchMetrics
            The metrics of each trial, in the batch's order.
        """
        return run_policy_trials(batch, spec)


def policy_design(name: Strategy, params: TwoLinkParams, settings: StrategySettings | None = None) -> PolicyDesign:
    """The :class:`PolicyDesign` of policy strategy ``name`` for ``params``.

    Parameters
    ----------
    name : str
        A policy strategy (``"mpc"`` or ``"capture-point"``); also the design's label.
    params : TwoLinkParams
        The robot it is designed for.
    settings : StrategySettings or None
        Its limits and support; None: the defaults.

    Returns
    -------
    PolicyDesign
        The design.

    Raises
    ------
    ParameterError
        When ``name`` is not a policy strategy.
    """
    if name not in POLICY_STRATEGIES:
        raise ParameterError(f"a policy design is one of {', '.join(POLICY_STRATEGIES)} (got {name!r})")
    return PolicyDesign(name=name, strategy=name, params=params, settings=settings or StrategySettings())


def run_policy_trials(batch: TrialBatch[Policy], spec: RobustnessSpec) -> BatchMetrics:
    """The trials of a policy batch on the policy loop: one run per parameter set, in the batch's order.

    Parameters
    ----------
    batch : TrialBatch
        The robots, policy, pushes, period and imperfections of the trials.
    spec : RobustnessSpec
        The run's settings (horizon, integration step, band, failure criteria).

    Returns
    -------
    BatchMetrics
        Event, event time (s), return time (s) and peak torque (N·m, shape (n, 2)) of each trial.
    """
    s = spec.settings
    groups: dict[TwoLinkParams, list[int]] = {}  # the members of each robot (one per model draw)
    for i, p in enumerate(batch.params):
        groups.setdefault(p, []).append(i)
    n = len(batch.pushes)
    event, event_time = np.zeros(n, dtype=np.int64), np.full(n, np.nan)
    return_time, peak = np.full(n, np.nan), np.zeros((n, 2))
    for members in groups.values():
        res = run_closed_loop(
            batch.params[members[0]],
            batch.controller,
            np.zeros((len(members), 4)),
            duration=s.duration,
            dt=s.dt,
            pushes=[batch.pushes[i] for i in members],
            criteria=s.criteria,
            band=s.band,
            period=batch.period,
            imperfections=batch.imperfections,
        )
        event[members], event_time[members] = res.event, res.event_time
        return_time[members], peak[members] = res.return_time, res.peak_torque
    return BatchMetrics(event=event, event_time=event_time, return_time=return_time, peak_torque=peak)

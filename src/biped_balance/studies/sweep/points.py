"""One point's design: the robot its model knobs describe and the controller its controller knobs make."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from biped_balance.control.strategies import Strategy, StrategySettings, strategy_law
from biped_balance.model.params import ParameterError, TwoLinkParams, add_boots
from biped_balance.model.pushes import Push
from biped_balance.studies.sweep.spec import MODEL_FIELDS, SweepSpec

__all__ = ["PointDesign", "point_design"]


@dataclass(frozen=True, eq=False)
class PointDesign:
    """What a point stands for: the robot, the strategy settings and the controller."""

    params: TwoLinkParams
    strategy: Strategy
    settings: StrategySettings
    controller: Any
    x0: tuple[float, float, float, float]
    push: Push | None
    limit_height: float
    model_error: float = 0.0


def _model(knobs: Mapping[str, Any]) -> TwoLinkParams:
    params = TwoLinkParams(**{k: knobs[k] for k in MODEL_FIELDS})
    ratio = knobs["leg_trunk_ratio"]
    if ratio is not None:
        height = params.l1 + params.l2
        l1 = height * ratio / (1.0 + ratio)
        s1, s2 = l1 / params.l1, (height - l1) / params.l2
        params = replace(
            params,
            l1=l1,
            l2=height - l1,
            lc1=params.lc1 * s1,
            lc2=params.lc2 * s2,
            J1=params.J1 * s1**2,
            J2=params.J2 * s2**2,
        )
    both = knobs["lc_ratio"]
    r1 = knobs["lc1_ratio"] if both is None else both
    r2 = knobs["lc2_ratio"] if both is None else both
    if r1 is not None:
        params = replace(params, lc1=r1 * params.l1)
    if r2 is not None:
        params = replace(params, lc2=r2 * params.l2)
    if knobs["boot_mass"] > 0:
        params = add_boots(params, knobs["boot_mass"], knobs["boot_height"])
    return params


def point_design(spec: SweepSpec, point: Mapping[str, Any]) -> PointDesign:
    """Build the robot and controller of one point (raises on an invalid design).

    Parameters
    ----------
    spec : SweepSpec
        The sweep: its fixed knobs (``base``) and trial settings.
    point : mapping of str to Any
        The swept knobs' values at this point; they override ``spec.base``.

    Returns
    -------
    PointDesign
        The point's robot, strategy, settings, controller, initial state (rad, rad/s), push,
        push-limit height (m) and model error.

    Raises
    ------
    ParameterError
        A push or limit height off the robot, or invalid model parameters.
    """
    knobs = {**spec.base, **point}
    params = _model(knobs)
    limit = knobs["torque_limit"]
    torque_limit = (limit, limit) if limit is not None else (knobs["ankle_torque_limit"], knobs["hip_torque_limit"])
    settings = StrategySettings(
        Q=(knobs["q1"], knobs["q2"], knobs["q3"], knobs["q4"]),
        R=knobs["r"],
        kp=knobs["kp"],
        kd=knobs["kd"],
        torque_limit=torque_limit,
        duration=spec.trial.duration,
        dt=spec.trial.dt,
        band=spec.trial.band,
    )
    # a policy (mpc, capture-point) is designed at the trial's period when one is given, else NAO's DCM period
    controller = strategy_law(knobs["strategy"], params, settings, period=spec.trial.period)
    top = params.l1 + params.l2
    trunk = params.l1 + params.lc2
    push = None
    if knobs["push_impulse"] != 0.0:
        height = trunk if knobs["push_height"] is None else knobs["push_height"]
        if not 0.0 <= height <= top:
            raise ParameterError(f"push_height must lie within 0..{top:g} m (got {height})")
        push = Push("impulse", knobs["push_impulse"], height)
    limit_height = trunk if spec.trial.limit_height is None else spec.trial.limit_height
    if not 0.0 < limit_height <= top:
        raise ParameterError(f"trial.limit_height must lie within (0, {top:g}] m (got {limit_height})")
    x0 = (knobs["x0_q1"], knobs["x0_q2"], knobs["x0_dq1"], knobs["x0_dq2"])
    return PointDesign(params, knobs["strategy"], settings, controller, x0, push, limit_height, knobs["model_error"])

"""The two-link model as a MuJoCo body tree, generated from the parameters.

Two variants of one generator:

* ``floor=True``: a foot box (NAO's sole, its mass and CoM) rests on a floor
  plane through contact, with a free joint: the foot can tip and slide, which
  the two-link model only checks for;
* ``floor=False``: the foot is welded to the world, the ankle axis at the
  origin: the bare two-link pendulum, whose mass matrix and bias forces must
  equal :mod:`biped_balance.model.dynamics` (tested).

Rotor inertia: the armature ``Ja1``, ``Ja2`` is the joint ``armature``.  A
point-mass link (``J = 0``) gets MuJoCo's smallest inertia, :data:`MJ_MINVAL`.
Friction: the viscous part is joint ``damping = v``; the Coulomb part is
joint ``frictionloss = c`` (MuJoCo's dry friction, a constraint, exact rather
than tanh-smoothed) or left out (``coulomb=False``).  Ground contact: MuJoCo's
default soft contact with friction coefficient ``mu`` on the sole.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from biped_balance.control.law import Controller
from biped_balance.model.dynamics import FloatArray, smooth_sign
from biped_balance.model.events import Event
from biped_balance.model.foot import Foot
from biped_balance.model.nao import NAO_FOOT, NAO_JOINT_RANGE, NAO_TORQUE_LIMIT
from biped_balance.model.params import TwoLinkParams
from biped_balance.model.pushes import Push, push_point
from biped_balance.mujoco.engine import compile_model, contact_cop, load_mujoco, new_data
from biped_balance.mujoco.engine import mjcf_number as _f
from biped_balance.sim.policy_loop import Policy, one_robot_law
from biped_balance.sim.result import Trajectory

__all__ = ["TwinRun", "run_twin", "twin_mjcf", "twin_model"]

MJ_MINVAL = 1e-15
"""``mujoco.mjMINVAL``, kg·m²: the smallest principal inertia MuJoCo accepts for a moving body.
A point-mass link (``J = 0``) gets it, ``1e-15 / (m lc²)`` relative in M (2e-14 for NAO)."""


def twin_mjcf(
    params: TwoLinkParams,
    *,
    foot: Foot = NAO_FOOT,
    floor: bool = True,
    coulomb: bool = True,
    mu: float = 0.7,
    torque_limit: tuple[float, float] = NAO_TORQUE_LIMIT,
    joint_range: tuple[tuple[float, float], tuple[float, float]] | None = NAO_JOINT_RANGE,
    timestep: float = 1e-3,
) -> str:
    """MJCF text of the twin (see module docstring).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    foot : Foot, keyword-only
        The foot (its box and mass); NAO V5's by default.
    floor : bool, keyword-only
        Foot on a floor; False: the ankle pinned to the world.
    coulomb : bool, keyword-only
        Joint Coulomb friction as ``frictionloss``.
    mu : float, keyword-only
        Sole-floor friction coefficient.
    torque_limit : (float, float), keyword-only
        Ankle and hip torque limits, N·m.
    joint_range : ((q1_min, q1_max), (q2_min, q2_max)) or None, keyword-only
        Joint ranges, rad; None: unlimited.
    timestep : float, keyword-only
        Physics step, s.

    Returns
    -------
    str
        MJCF text.
    """
    p = params
    h = foot.sole_height

    def joint(name: str, c: float, v: float, armature: float, rng: tuple[float, float] | None) -> str:
        limit = f' range="{_f(rng[0])} {_f(rng[1])}" limited="true"' if rng is not None else ""
        loss = f' frictionloss="{_f(c)}"' if coulomb and c > 0 else ""
        # MuJoCo's armature adds to the joint's diagonal of M, as Ja does in the model
        rotor = f' armature="{_f(armature)}"' if armature > 0 else ""
        return f'<joint name="{name}" type="hinge" axis="0 1 0" damping="{_f(v)}"{loss}{rotor}{limit}/>'

    def inertial(z: float, m: float, J: float) -> str:
        # The pitch inertia is J; the other two axes only need to be valid.  MuJoCo refuses a
        # moving body with an inertia below mjMINVAL: a point mass (J = 0) gets that floor.
        J = max(J, MJ_MINVAL)
        return f'<inertial pos="0 0 {_f(z)}" mass="{_f(m)}" diaginertia="{_f(J)} {_f(J)} {_f(J)}"/>'

    r1, r2 = joint_range if joint_range is not None else (None, None)
    links = (
        f'<body name="leg">{joint("ankle", p.c1, p.v1, p.Ja1, r1)}{inertial(p.lc1, p.m1, p.J1)}'
        f'<geom name="leg" type="capsule" fromto="0 0 0 0 0 {_f(p.l1)}" size="0.02" contype="0" conaffinity="0" '
        f'mass="0"/>'
        f'<body name="trunk" pos="0 0 {_f(p.l1)}">{joint("hip", p.c2, p.v2, p.Ja2, r2)}{inertial(p.lc2, p.m2, p.J2)}'
        f'<geom name="trunk" type="capsule" fromto="0 0 0 0 0 {_f(p.l2)}" size="0.03" contype="0" conaffinity="0" '
        f'mass="0"/>'
        f'<site name="trunk_top" pos="0 0 {_f(p.l2)}"/></body></body>'
    )
    if floor:
        length, width = foot.toe + foot.heel, foot.width
        box = (
            f'<geom name="sole" type="box" pos="{_f((foot.toe - foot.heel) / 2)} 0 {_f(-h / 2)}" '
            f'size="{_f(length / 2)} {_f(width / 2)} {_f(h / 2)}" friction="{_f(mu)} 0.005 0.0001" mass="0"/>'
        )
        Jf = foot.mass * (length**2 + h**2) / 12.0
        foot_inertial = (
            f'<inertial pos="{_f(foot.com_x)} 0 {_f(foot.com_z)}" mass="{_f(foot.mass)}" '
            f'diaginertia="{_f(Jf)} {_f(Jf)} {_f(Jf)}"/>'
        )
        body = (
            f'<geom name="floor" type="plane" size="3 3 0.1" friction="{_f(mu)} 0.005 0.0001"/>'
            f'<body name="foot" pos="0 0 {_f(h)}"><freejoint name="foot"/>{foot_inertial}{box}{links}</body>'
        )
    else:
        body = links
    actuators = "".join(
        f'<motor name="{name}" joint="{name}" ctrlrange="{_f(-limit)} {_f(limit)}" ctrllimited="true"/>'
        for name, limit in zip(("ankle", "hip"), torque_limit, strict=True)
    )
    return (
        f'<mujoco model="biped-balance two-link twin"><compiler angle="radian"/>'
        f'<option gravity="0 0 {_f(-p.g)}" timestep="{_f(timestep)}" integrator="implicitfast"/>'
        f"<worldbody>{body}</worldbody><actuator>{actuators}</actuator></mujoco>"
    )


def twin_model(params: TwoLinkParams, **options: Any) -> Any:
    """Compiled ``mujoco.MjModel`` of :func:`twin_mjcf` (same keyword options); pass it to :func:`run_twin`.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    **options
        Keyword options of :func:`twin_mjcf`.

    Returns
    -------
    mujoco.MjModel
        The compiled model.
    """
    return compile_model(twin_mjcf(params, **options))


@dataclass(frozen=True, eq=False, kw_only=True)
class TwinRun(Trajectory):
    """A closed-loop run of the twin: a :class:`~biped_balance.sim.result.Trajectory` and its contact CoP.

    ``t`` are the controller sample times, s; ``x`` the sensed [q1, q2, dq1,
    dq2] (leg angle from the vertical: foot pitch plus ankle angle, as an IMU
    would give it; hip angle; their rates); ``u`` the commanded torques after
    MuJoCo's ctrlrange clip, N·m; ``event`` :attr:`Event.DIVERGED` (|q1| or
    |q2| past ``fall_angle``) or :attr:`Event.FOOT_TILT` (the foot pitched
    past ``foot_tilt``).

    Attributes
    ----------
    cop : ndarray (n,)
        x of the centre of pressure of the sole contacts, m from the initial
        ankle position (NaN without contact, and on the pinned twin).
    """

    cop: FloatArray


def _foot_pitch(quat: FloatArray) -> float:
    w, x, y, z = quat
    return math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))


def _model_for(
    params: TwoLinkParams, model: Any | None, *, foot: Foot, model_options: dict[str, Any] | None, tanh_coulomb: bool
) -> Any:
    """``model`` once checked against the options, or the twin compiled from them (see :func:`run_twin`)."""
    if model is None:
        options = dict(model_options or {}, coulomb=False) if tanh_coulomb else (model_options or {})
        return twin_model(params, foot=foot, **options)
    if model_options is not None:
        raise ValueError("give either a compiled model or model_options, not both")
    if tanh_coulomb and np.any(model.dof_frictionloss > 0):
        raise ValueError("tanh_coulomb needs a model without frictionloss (twin_model(..., coulomb=False))")
    return model


def _apply_push(
    model: Any,
    data: Any,
    push: Push,
    pulse: float,
    params: TwoLinkParams,
    qpos: tuple[int, int],
    foot_id: int,
    body_of: dict[str, int],
) -> None:
    """The push's force, if due at ``data.time``, at its point on the leg or trunk (an impulse as a ``pulse`` s force).

    ``qpos``: the ankle and hip qpos addresses; ``foot_id``: the foot body (-1: pinned twin, the ankle at the origin).
    """
    mujoco = load_mujoco()
    width = pulse if push.kind == "impulse" else push.duration
    amount = push.magnitude / pulse if push.kind == "impulse" else push.magnitude
    if push.start <= data.time < push.start + width:
        q = np.array([data.qpos[qpos[0]], data.qpos[qpos[1]]])
        local = push_point(q, push.height, params)  # in the leg frame of the foot
        link = "leg" if push.height <= params.l1 else "trunk"
        base = data.xpos[foot_id] if foot_id >= 0 else np.zeros(3)
        point = base + np.array([local[0], 0.0, local[1]])
        force = np.array([amount, 0.0, 0.0])
        mujoco.mj_applyFT(model, data, force, np.zeros(3), point, body_of[link], data.qfrc_applied)


def run_twin(
    params: TwoLinkParams,
    controller: Controller | Policy,
    x0: ArrayLike,
    *,
    duration: float = 3.0,
    period: float = 0.01,
    push: Push | None = None,
    pulse: float = 0.01,
    delay: int = 0,
    foot: Foot = NAO_FOOT,
    fall_angle: float = math.pi / 2,
    foot_tilt: float = 0.5,
    tanh_coulomb: bool = False,
    model_options: dict[str, Any] | None = None,
    model: Any | None = None,
    data: Any | None = None,
) -> TwinRun:
    """Run ``controller`` on the twin at the controller ``period`` (DCM: 10 ms).

    The physics steps at the model's timestep; the control is held between
    controller samples (zero-order hold); the controller sees the state of
    ``delay`` periods earlier (the t = 0 state at first).  An impulse
    push becomes a force pulse of ``pulse`` seconds with the same impulse,
    applied at its height on the body.  A fall is |q1| or |q2| beyond
    ``fall_angle`` or the foot pitched more than ``foot_tilt``, rad.
    ``tanh_coulomb`` replaces ``frictionloss`` by the toolkit's smoothed law
    ``c tanh(alpha dq)`` on the joint velocities, applied every physics step.
    A policy (MPC, capture point) is called the same way, every ``period``
    (:class:`~biped_balance.sim.policy_loop.PolicyLaw`).

    The MuJoCo model is ``model`` (a compiled :func:`twin_model` of
    ``params``, made once and passed to many runs; with ``tanh_coulomb``
    built with ``coulomb=False``) or, when None, compiled here from ``foot``
    and ``model_options`` (:func:`twin_mjcf`; ``floor=False``: the pinned
    twin, no foot, no CoP).  ``data`` (an ``MjData`` of ``model``) is reset
    and reused when given.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants of the twin.
    controller : Controller or Policy
        The law.
    x0 : array_like, shape (4,)
        Initial state, rad and rad/s.
    duration : float, keyword-only
        Simulated time, s.
    period : float, keyword-only
        Controller period, s (a whole number of physics steps).
    push : Push, optional, keyword-only
        The push.
    pulse : float, keyword-only
        Duration of an impulse's force pulse, s.
    delay : int, keyword-only
        Measurement delay, periods.
    foot : Foot, keyword-only
        The foot of a model compiled here.
    fall_angle, foot_tilt : float, keyword-only
        Fall thresholds, rad.
    tanh_coulomb : bool, keyword-only
        The toolkit's ``c tanh(alpha dq)`` friction instead of ``frictionloss``.
    model_options : dict, optional, keyword-only
        Options of :func:`twin_mjcf` for a model compiled here.
    model : mujoco.MjModel, optional, keyword-only
        A compiled :func:`twin_model` of ``params``.
    data : mujoco.MjData, optional, keyword-only
        An ``MjData`` of ``model``, reset and reused.

    Returns
    -------
    TwinRun
        The run sampled once per period and its event.
    """
    mujoco = load_mujoco()
    law = one_robot_law(controller)
    model = _model_for(params, model, foot=foot, model_options=model_options, tanh_coulomb=tanh_coulomb)
    data = new_data(model, data)
    twin = _TwinJoints(model)
    twin.place(data, np.asarray(x0, dtype=np.float64))
    mujoco.mj_forward(model, data)
    steps_per = max(round(period / model.opt.timestep), 1)
    coulomb = np.array([params.c1, params.c2]) if tanh_coulomb else None
    settings = _settings(twin, controller, push, duration, period, delay, pulse, tanh_coulomb, fall_angle, foot_tilt)
    ts, xs, us, cops = [], [], [], []
    queue: list[FloatArray] = []
    event, event_time = Event.NONE, None
    for k in range(round(duration / period) + 1):
        t = k * period
        pitch, sensed = twin.sense(data)
        queue.append(sensed)
        # delayed measurement; the t = 0 state for the first `delay` periods (as the kernel)
        command = law.torque(queue.pop(0) if len(queue) > int(delay) else queue[0])
        ts.append(t)
        xs.append(sensed)
        cops.append(contact_cop(model, data, twin.soles) if twin.has_foot else math.nan)
        event = _fall(sensed, pitch, fall_angle=fall_angle, foot_tilt=foot_tilt)
        if event.failed:
            event_time = t
            us.append(command)
            break
        data.ctrl[:] = command
        us.append(np.clip(command, model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]))
        twin.advance(data, steps_per, params, coulomb=coulomb, push=push, pulse=pulse)
    return TwinRun(
        t=np.array(ts),
        x=np.array(xs),
        u=np.array(us),
        event=event,
        event_time=event_time,
        settings=settings,
        cop=np.array(cops),
    )


def _settings(
    twin: _TwinJoints,
    controller: Controller | Policy,
    push: Push | None,
    duration: float,
    period: float,
    delay: int,
    pulse: float,
    tanh_coulomb: bool,
    fall_angle: float,
    foot_tilt: float,
) -> dict[str, Any]:
    """The run's settings as :class:`TwinRun` records them (:func:`run_twin`'s options and the model's)."""
    return {
        "engine": "mujoco-twin",
        "floor": twin.has_foot,
        "timestep": float(twin.model.opt.timestep),
        "duration": duration,
        "period": period,
        "delay": int(delay),
        "pulse": pulse,
        "push": None if push is None else push.__dict__,
        "tanh_coulomb": tanh_coulomb,
        "fall_angle": fall_angle,
        "foot_tilt": foot_tilt,
        "controller": controller.name,
    }


def _fall(sensed: FloatArray, pitch: float, *, fall_angle: float, foot_tilt: float) -> Event:
    """:attr:`Event.DIVERGED` past ``fall_angle`` (|q1| or |q2|), :attr:`Event.FOOT_TILT` past ``foot_tilt``, rad."""
    if abs(sensed[0]) > fall_angle or abs(sensed[1]) > fall_angle:
        return Event.DIVERGED
    if abs(pitch) > foot_tilt:
        return Event.FOOT_TILT
    return Event.NONE


class _TwinJoints:
    """The twin's joint, body and sole addresses in a compiled model, and what a run does with them."""

    def __init__(self, model: Any) -> None:
        mujoco = load_mujoco()
        self.mujoco, self.model = mujoco, model
        self.qpos = (int(model.jnt_qposadr[model.joint("ankle").id]), int(model.jnt_qposadr[model.joint("hip").id]))
        self.dof = (int(model.jnt_dofadr[model.joint("ankle").id]), int(model.jnt_dofadr[model.joint("hip").id]))
        self.has_foot = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "foot") >= 0
        self.foot_id = model.body("foot").id if self.has_foot else -1
        self.soles = {model.geom("sole").id} if self.has_foot else set()
        self.body_of = {"leg": model.body("leg").id, "trunk": model.body("trunk").id}

    def place(self, data: Any, x0: FloatArray) -> None:
        """Set the ankle and hip angles and rates to ``x0`` = [q1, q2, dq1, dq2] (the foot as the model has it)."""
        data.qpos[self.qpos[0]], data.qpos[self.qpos[1]] = x0[0], x0[1]
        data.qvel[self.dof[0]], data.qvel[self.dof[1]] = x0[2], x0[3]

    def sense(self, data: Any) -> tuple[float, FloatArray]:
        """The foot's pitch (rad) and the sensed [q1, q2, dq1, dq2]: the leg from the vertical, as an IMU gives it."""
        pitch = _foot_pitch(data.qpos[3:7]) if self.has_foot else 0.0  # the free joint's own attitude (current)
        foot_rate = data.qvel[4] if self.has_foot else 0.0  # free joint angular velocity about y
        ankle, hip = self.qpos
        dof_a, dof_h = self.dof
        return pitch, np.array(
            [pitch + data.qpos[ankle], data.qpos[hip], foot_rate + data.qvel[dof_a], data.qvel[dof_h]]
        )

    def advance(
        self,
        data: Any,
        steps: int,
        params: TwoLinkParams,
        *,
        coulomb: FloatArray | None,
        push: Push | None,
        pulse: float,
    ) -> None:
        """``steps`` physics steps under the held control: the smoothed Coulomb torque (if given) and the push."""
        model, dofs = self.model, list(self.dof)
        for _ in range(steps):
            data.qfrc_applied[:] = 0.0
            if coulomb is not None:
                rates = params.alpha * np.array([data.qvel[self.dof[0]], data.qvel[self.dof[1]]])
                data.qfrc_applied[dofs] = -coulomb * smooth_sign(rates)
            if push is not None:
                _apply_push(model, data, push, pulse, params, self.qpos, self.foot_id, self.body_of)
            self.mujoco.mj_step(model, data)

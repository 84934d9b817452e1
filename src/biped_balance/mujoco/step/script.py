"""A scripted recovery step on the multi-body MuJoCo NAO: the push, the swing, the landing.

The pendulum of :mod:`biped_balance.model.lip` predicts the largest
push that one step recovers.  Here the NAO model of
:mod:`biped_balance.mujoco.nao` takes the push (a force pulse with the
impulse, at the push height, as :func:`~biped_balance.mujoco.nao.run_nao`
applies it) and at once steps with its right leg, as the pendulum assumes:

* **swing** (``0 <= t < T``, ``T`` the step time): the right ankle follows a
  minimum-jerk path from where it stands to the predicted step location
  (the capture point at touchdown, clipped to the step length), lifted by
  ``lift`` in the middle; its HipPitch, KneePitch and AnklePitch targets come
  from the planar leg kinematics (:func:`~.planar.leg_angles`) at every
  control period, from the hip's current place and the torso's pitch, the
  foot kept flat.  The stance
  (left) ankle pushes its CoP to its reach (the motor at its torque limit,
  toward the fall), its hip holds the torso upright;
* **landed** (``t >= T``): both legs hold their touchdown angles (stiff,
  torque-limited joint servos), the torso kept upright by the hips.

Hip and ankle motors are driven by PD laws on the joint angles saturated at
the motor limit (3.023 N·m); the knees by the model's own position servos.
The run *recovers* when the torso stays up (above ``drop`` of its standing
height, pitch within ``fall_angle``), the stance foot (after touchdown both
feet) stays flat within ``foot_tilt`` and the CoM is at rest (below
``rest_speed``) at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_balance.model.dynamics import FloatArray
from biped_balance.model.events import Event
from biped_balance.model.nao import JOINT_TORQUE
from biped_balance.model.params import ParameterError
from biped_balance.model.pushes import Push
from biped_balance.mujoco.engine import load_mujoco, new_data, quat_pitch
from biped_balance.mujoco.nao_robot import NaoRobot
from biped_balance.mujoco.step.planar import leg_angles, planar_nao_model

__all__ = ["LIFT_FIRST", "SERVO", "TORSO_PD", "StepPlan", "StepRun", "run_step"]

SERVO = {"hip": (100.0, 3.0), "ankle": (40.0, 1.0)}
"""Joint PD per joint, N·m/rad and N·m·s/rad (our choice: the swing leg, about 0.02 kg·m² about
the hip, follows at about 70 rad/s, the foot, about 4e-4 kg·m² about the ankle, at about 200 rad/s,
both damped and stable at the 1 ms physics step; the torque saturates at the motor limit)."""
LIFT_FIRST = 0.3
"""Fraction of the swing in which the foot only lifts (our choice)."""
TORSO_PD = (20.0, 2.0)
"""Torso-upright PD through the hips, N·m/rad and N·m·s/rad (our choice)."""


@dataclass(frozen=True)
class StepPlan:
    """The scripted step.

    Attributes
    ----------
    step_time : float
        Touchdown time after the push, s (> 0).
    step_length : float
        Signed x of the new (right) ankle from the stance (left) ankle at
        touchdown, m (+ forward).
    stance_cop : float
        Where the stance ankle puts the CoP during the swing, m from the ankle
        toward the fall (> 0): its torque is this times the stance sole's
        normal force (NAO's FSRs measure it), at most the motor's 3.023 N·m.
    lift : float
        Swing-foot clearance at mid-swing, m (>= 0).
    duration : float
        Length of the run, s (> step_time).
    """

    step_time: float
    step_length: float
    stance_cop: float = 0.05
    lift: float = 0.02
    duration: float = 3.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.step_time) and self.step_time > 0):
            raise ParameterError(f"step_time must be finite and > 0 s (got {self.step_time})")
        if not math.isfinite(self.step_length) or not (math.isfinite(self.lift) and self.lift >= 0):
            raise ParameterError("step_length must be finite and lift finite and >= 0 m")
        if not (math.isfinite(self.stance_cop) and self.stance_cop > 0):
            raise ParameterError(f"stance_cop must be finite and > 0 m (got {self.stance_cop})")
        if not self.duration > self.step_time:
            raise ParameterError(f"duration must exceed step_time (got {self.duration} <= {self.step_time})")


@dataclass(frozen=True, eq=False)
class StepRun:
    """A push and a scripted step on the NAO multi-body model.

    Attributes
    ----------
    push : Push
    plan : StepPlan
    recovered : bool
        No fall and the CoM at rest at the end.
    event : Event
        The fall, :attr:`Event.NONE` if none (``DIVERGED``: the torso
        pitched beyond ``fall_angle``; ``FOOT_TILT``; ``TORSO_DROP``).
    event_time : float or None
        s.
    final_speed : float
        Horizontal CoM speed at the end of the run (or at the fall), m/s.
    landed_at : float
        x of the right ankle from the left one at touchdown, m.
    touchdown_icp : float
        The whole robot's instantaneous capture point at touchdown,
        ``x + v / sqrt(g / z)`` from its CoM (height ``z`` above the floor), m
        from the initial left ankle (NaN if it fell before).
    t : ndarray (n,)
        Control sample times, s.
    com : ndarray (n, 2)
        (x, z) of the whole-body CoM from the initial left ankle, m.
    swing_ankle : ndarray (n, 2)
        (x, z) of the right ankle from the initial left ankle, m.
    """

    push: Push
    plan: StepPlan
    recovered: bool
    event: Event
    event_time: float | None
    final_speed: float
    landed_at: float
    touchdown_icp: float
    t: FloatArray
    com: FloatArray
    swing_ankle: FloatArray


class _Stepper:
    """Addresses and the PD laws of the scripted step on a compiled NAO model."""

    def __init__(self, mujoco: Any, model: Any, data: Any) -> None:
        self.mujoco, self.model, self.data = mujoco, model, data
        self.nao = NaoRobot(mujoco, model)
        self.hip_joint = {s: model.joint(f"{s}_hip_pitch").id for s in "lr"}
        self.ankle_joint = {s: model.joint(f"{s}_ankle_pitch").id for s in "lr"}
        root = model.joint("root_pitch").id
        self.pitch_adr = (int(model.jnt_qposadr[root]), int(model.jnt_dofadr[root]))
        self.z_adr = int(model.jnt_qposadr[model.joint("root_z").id])

    def torso(self) -> tuple[float, float]:
        """Torso pitch and pitch rate, rad, rad/s (positive: leaning forward)."""
        return float(self.data.qpos[self.pitch_adr[0]]), float(self.data.qvel[self.pitch_adr[1]])

    def angle(self, side: str, joint: str) -> tuple[float, float]:
        """Angle and rate of one side's hip, knee or ankle pitch joint, rad, rad/s."""
        return self.nao.angle(self.data, f"{side}_{joint}")

    def servo(self, side: str, joint: str, target: float, rate: float = 0.0) -> None:
        """PD of one hip or ankle motor toward ``target`` (rad) moving at ``rate`` (rad/s)."""
        q, dq = self.angle(side, joint)
        kp, kd = SERVO[joint]
        torque = -kp * (q - target) - kd * (dq - rate)
        self.data.ctrl[self.nao.act[f"{side}_{joint}_pitch"]] = max(-JOINT_TORQUE, min(JOINT_TORQUE, torque))

    def torso_hold(self, sides: str) -> None:
        """The hips of ``sides`` keep the torso upright (a positive hip torque pitches the torso back)."""
        pitch, rate = self.torso()
        torque = (TORSO_PD[0] * pitch + TORSO_PD[1] * rate) / len(sides)
        for s in sides:
            self.data.ctrl[self.nao.act[f"{s}_hip_pitch"]] = max(-JOINT_TORQUE, min(JOINT_TORQUE, torque))

    def knee(self, side: str, target: float) -> None:
        """The knee's position servo toward ``target``, rad (a locked knee has none)."""
        if self.nao.has_knee:
            self.data.ctrl[self.nao.act[f"{side}_knee_pitch"]] = target

    def sole_load(self, side: str) -> float:
        """Normal force of the floor on one sole, N."""
        sole = self.model.geom(f"{side}_sole").id
        wrench, total = np.zeros(6), 0.0
        for i in range(self.data.ncon):
            contact = self.data.contact[i]
            if sole in (contact.geom1, contact.geom2):
                self.mujoco.mj_contactForce(self.model, self.data, i, wrench)
                total += float(wrench[0])
        return total

    def ankle_x(self, side: str) -> FloatArray:
        """World (x, z) of one ankle axis, m."""
        return np.asarray(self.data.xanchor[self.ankle_joint[side]][[0, 2]], dtype=np.float64)

    def hip_x(self, side: str) -> FloatArray:
        """World (x, z) of one hip axis, m."""
        return np.asarray(self.data.xanchor[self.hip_joint[side]][[0, 2]], dtype=np.float64)


def _min_jerk(s: float) -> float:
    """The minimum-jerk profile 10 s³ - 15 s⁴ + 6 s⁵ from 0 to 1, ``s`` clipped to [0, 1]."""
    s = max(0.0, min(1.0, s))
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def _swing_path(t: float, plan: StepPlan, start: FloatArray, target_x: float) -> FloatArray:
    """World (x, z) of the swing ankle at time ``t``.

    A sine arch of ``lift`` in z over the whole swing; in x a minimum-jerk
    move over its last ``1 - LIFT_FIRST`` (the foot leaves the floor before it
    travels, as a stepping foot does, which also keeps the swing leg's mass
    back while the stance foot brakes).
    """
    phase = min(1.0, t / plan.step_time)
    s = _min_jerk((phase - LIFT_FIRST) / (1.0 - LIFT_FIRST))
    # aim 3 mm below the floor at the end: the sole lands and presses
    z = start[1] + plan.lift * math.sin(math.pi * phase) - 0.003 * phase
    return np.array([start[0] + s * (target_x - start[0]), z])


def run_step(
    push: Push,
    plan: StepPlan,
    *,
    period: float = 0.01,
    pulse: float = 0.01,
    fall_angle: float = 1.0,
    foot_tilt: float = 0.5,
    drop: float = 0.8,
    rest_speed: float = 0.05,
    model: Any | None = None,
    data: Any | None = None,
) -> StepRun:
    """Push the NAO model and step (see the module docstring).

    Parameters
    ----------
    push : Push
        An impulse (applied as a force pulse of ``pulse`` s) at ``push.height``
        above the ankle, its sign the direction; its start must be 0.
    plan : StepPlan
        Where and when the swing foot lands and the stance CoP.
    period : float, keyword-only
        Control period (NAO's DCM: 10 ms), s; a whole number of physics steps.
    pulse : float, keyword-only
        Duration of the force pulse, s.
    fall_angle, foot_tilt : float, keyword-only
        Fall thresholds, rad.
    drop : float, keyword-only
        Fraction of the standing torso height.
    rest_speed : float, keyword-only
        CoM speed below which the robot is at rest, m/s.
    model, data : mujoco.MjModel and mujoco.MjData, optional, keyword-only
        A compiled :func:`planar_nao_model` and its data (default: made here).

    Returns
    -------
    StepRun
        The run and its outcome.
    """
    if push.kind != "impulse" or push.start != 0.0:
        raise ParameterError("the scripted step takes an impulse at t = 0")
    mujoco = load_mujoco()
    model = planar_nao_model() if model is None else model
    data = new_data(model, data)
    steps_per = round(period / model.opt.timestep)
    if steps_per < 1 or abs(steps_per * model.opt.timestep - period) > 1e-9:
        raise ParameterError(f"period must be a whole multiple of the timestep {model.opt.timestep} s")
    st = _Stepper(mujoco, model, data)
    mujoco.mj_forward(model, data)  # all joints at 0: standing, both soles on the floor
    script = _Script(st, plan, push, period)
    event, event_time = Event.NONE, None
    for k in range(round(plan.duration / period) + 1):
        t = k * period
        swinging = t < plan.step_time
        # Every period (NAO's DCM) new joint targets; the joint servos run at every physics
        # step, as NAO's motor boards close their position loops faster than the DCM.
        targets, upright = script.swing_targets(k, t) if swinging else script.landed_targets()
        script.record(t, swinging)
        event = script.fall(swinging, fall_angle=fall_angle, foot_tilt=foot_tilt, drop=drop)
        if event.failed:
            event_time = t
            break
        _physics(st, targets, upright, t, steps_per, push, pulse)
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)  # the whole robot's CoM velocity (the root's subtree)
    speed = float(abs(data.subtree_linvel[st.nao.torso][0]))
    return StepRun(
        push=push,
        plan=plan,
        recovered=not event.failed and speed < rest_speed,
        event=event,
        event_time=event_time,
        final_speed=speed,
        landed_at=script.landed_at,
        touchdown_icp=script.icp,
        t=np.array(script.t),
        com=np.array(script.com),
        swing_ankle=np.array(script.swing),
    )


_Targets = dict[str, tuple[float, float]]
"""Joint targets of one control period: ``"r_hip"`` ... to (angle rad, rate rad/s)."""


class _Script:
    """The scripted step over one run: where the feet started, the touchdown hold, the records."""

    def __init__(self, st: _Stepper, plan: StepPlan, push: Push, period: float) -> None:
        self.st, self.plan, self.period = st, plan, period
        self.height0 = float(st.data.xpos[st.nao.torso][2])
        self.origin = st.ankle_x("l").copy()
        self.start = st.ankle_x("r").copy()
        self.target_x = self.origin[0] + plan.step_length
        self.direction = 1.0 if push.magnitude >= 0 else -1.0
        self.hold: dict[str, float] = {}
        self.hip_before = st.hip_x("r")
        self.landed_at, self.icp = math.nan, math.nan
        self.t: list[float] = []
        self.com: list[FloatArray] = []
        self.swing: list[FloatArray] = []

    def swing_targets(self, k: int, t: float) -> tuple[_Targets, str]:
        """Swing: the right leg's IK targets and rates, the stance CoP at its reach; the hips that hold the torso.

        IK now and one period ahead (the hip and torso moved on at their current
        rates): the targets move linearly in between, their rate fed forward to
        the servos.
        """
        st, plan, period = self.st, self.plan, self.period
        hip, torso = st.hip_x("r"), st.torso()
        hip_rate = (hip - self.hip_before) / period if k else np.zeros(2)
        self.hip_before = hip
        rel = _swing_path(t, plan, self.start, self.target_x) - hip
        now = leg_angles(float(rel[0]), float(rel[1]), torso[0])
        rel = _swing_path(t + period, plan, self.start, self.target_x) - hip - hip_rate * period
        ahead = leg_angles(float(rel[0]), float(rel[1]), torso[0] + torso[1] * period)
        rates = [(b - a) / period for a, b in zip(now, ahead, strict=True)]
        st.knee("r", now[1])
        stance = min(JOINT_TORQUE, plan.stance_cop * st.sole_load("l"))
        st.data.ctrl[st.nao.act["l_ankle_pitch"]] = self.direction * stance  # the stance CoP to its reach
        return {"r_hip": (now[0], rates[0]), "r_ankle": (now[2], rates[2])}, "l"

    def landed_targets(self) -> tuple[_Targets, str]:
        """Landed: every hip, knee and ankle held at its touchdown angle (noted, with the landing, at touchdown)."""
        st = self.st
        if not self.hold:
            self.landed_at = float(st.ankle_x("r")[0] - self.origin[0])
            self.hold = {f"{s}_{j}": st.angle(s, j)[0] for s in "lr" for j in ("hip", "knee", "ankle")}
            for side in "lr":
                st.knee(side, self.hold[f"{side}_knee"])
        return {n: (self.hold[n], 0.0) for n in ("l_hip", "l_ankle", "r_hip", "r_ankle")}, ""

    def record(self, t: float, swinging: bool) -> None:
        """Sample the CoM and the swing ankle (from the initial left ankle); at touchdown the robot's ICP."""
        st, model, data = self.st, self.st.model, self.st.data
        st.mujoco.mj_forward(model, data)
        com = data.subtree_com[st.nao.torso][[0, 2]] - np.array([self.origin[0], 0.0])
        if not swinging and math.isnan(self.icp):
            st.mujoco.mj_subtreeVel(model, data)
            self.icp = float(com[0] + data.subtree_linvel[st.nao.torso][0] / math.sqrt(-model.opt.gravity[2] / com[1]))
        self.t.append(t)
        self.com.append(com.copy())
        self.swing.append(st.ankle_x("r") - np.array([self.origin[0], 0.0]))

    def fall(self, swinging: bool, *, fall_angle: float, foot_tilt: float, drop: float) -> Event:
        """The fall now, :attr:`Event.NONE` if none (the stance foot's tilt; after touchdown both feet's)."""
        st, data = self.st, self.st.data
        feet = [abs(quat_pitch(data.xquat[b])) for b in st.nao.feet]
        if abs(st.torso()[0]) > fall_angle:
            return Event.DIVERGED
        if (feet[0] if swinging else max(feet)) > foot_tilt:
            return Event.FOOT_TILT
        if data.xpos[st.nao.torso][2] < drop * self.height0:
            return Event.TORSO_DROP
        return Event.NONE


def _physics(st: _Stepper, targets: _Targets, upright: str, t: float, steps_per: int, push: Push, pulse: float) -> None:
    """One control period of physics steps: the joint servos, the torso hold, the push's force pulse."""
    mujoco, model, data = st.mujoco, st.model, st.data
    force, zero = np.zeros(3), np.zeros(3)
    for _ in range(steps_per):
        for name, (angle, rate) in targets.items():
            st.servo(name[0], name[2:], angle + rate * (data.time - t), rate)
        if upright:
            st.torso_hold(upright)
        data.qfrc_applied[:] = 0.0
        if data.time < pulse:
            for body, point, share in st.nao.push_targets(data, push.height):
                force[:] = (share * push.magnitude / pulse, 0.0, 0.0)
                mujoco.mj_applyFT(model, data, force, zero, point, body, data.qfrc_applied)
        mujoco.mj_step(model, data)

"""Which robot walks: :class:`WalkRobot`, NAO's (:data:`NAO_WALK`) and any imported robot's (:func:`robot_walk`).

The MuJoCo walk (:mod:`biped_balance.mujoco.walk`) reads everything robot-specific from a
:class:`WalkRobot`: the leg joints in the IK's order, the feet, soles, torso and floor of its
model, the IK's start pose, the servos, the control period and the walk's ranges and defaults.
NAO's (:data:`NAO_WALK`) holds the numbers the walk always had (its walk unchanged, to the bit).

Another robot's comes from its robot file (``biped-balance robot import ... --hip-roll-joints
--ankle-roll-joints``: a ``[frontal]`` table) and the MJCF/URDF file it was imported from:
:func:`robot_walk` builds its 3D model (:func:`~biped_balance.mujoco.robot.robot_model` with
``roll=True``: the hip, knee and ankle pitch joints and the hip-roll and ankle-roll joints free,
with ``hip_yaw=True`` the hip yaw joints too, everything else welded at the robot file's pose)
with every one of those ten (twelve) joints a position
servo saturated at its own torque limit, and derives the gait from NAO's by these rules
(``lam = l / l_NAO``, ``l`` the robot file's leg length ``params.l1``, ankle to hip, and
``l_NAO = THIGH + TIBIA = 0.2029`` m; ``h0`` the standing CoM height above the sole,
``offsets.com_height``; NAO's standing CoM is ``NAO_STANDING_COM`` = 0.2763 m):

* lengths scale by ``lam`` (Froude scaling): the default step 0.04 ``lam`` m within
  ±0.08 ``lam`` (NAO's ``MaxStepX``), the swing lift 0.03 ``lam`` within (0, 0.05 ``lam``];
* times scale by ``sqrt(lam)`` (equal Froude number ``v^2 / (g l)``): the step 0.5 ``sqrt(lam)`` s
  (shortest 0.25 ``sqrt(lam)``), its double support 0.1 ``sqrt(lam)`` s;
* the stance: the default width is the robot's standing ankle separation ``w0``, its range NAO's
  [0.088, 0.16] m times ``w0 / 0.1`` (NAO stands with its ankles 0.1 m apart); the turn bound is
  NAO's 0.5 rad, and the leg-collision margin of its own feet
  (:func:`~biped_balance.mujoco.walk_spec.turn_limit`);
* the hip yaw joints: the robot file's ``[joints] hip_yaw`` (``robot import --hip-yaw-joints``),
  else per leg the one hinge above the knee (not above both legs: a waist) within 20° of vertical
  (:func:`~biped_balance.mujoco.humanoid.hip_yaw_joints`: the OP3's, the T1's and the G1's are
  found); with them the robot walks every way, each freed as a position servo by the rule below,
  one per leg, uncoupled (``robot_walk(hip_yaw=True)``, on every walk by default:
  :attr:`~biped_balance.mujoco.walk_spec.WalkSpec.steered`); without them it walks straight forward only;
* the CoM height: below the standing one by NAO's margins times ``lam``: ``h0 - 0.0163 lam``
  (NAO: 0.26 m) within ``[h0 - 0.0463 lam, h0 - 0.0063 lam]`` (NAO: [0.23, 0.27] m);
* the servos: NAO's (100 N·m/rad, 0.5 N·m·s/rad at its 3.023 N·m) per N·m of each joint's own
  torque limit (:data:`~biped_balance.mujoco.robot.KNEE_SERVO`, as the imported robots' knees:
  every servo saturates at the same 0.03 rad of error), each torque clipped at that limit (the
  model file's, else the robot file's).  On the OP3 (5 N·m: 165 N·m/rad) the touch-downs land
  within 22 mm of the plan with its hip yaw welded (7 mm steered); NAO's gains scaled by the
  weight moment ``m g h / (m g h)_NAO`` instead (59 N·m/rad) also walked, 41 mm off;
* the control period is the robot file's ``dcm_period``; the IK's start is NAO's crouch
  (hip -0.4, knee 0.8, ankle -0.4 rad of pitch about +y, the foot flat), each joint's angle
  signed by its axis at the standing pose;
* the feet: the foot body is the lower of the ankle pitch and ankle roll joints' bodies (the
  one with the soles); the tracked point, the "ankle" of the footsteps, is the ankle pitch
  joint's anchor (the robot file's sole is measured from it), its height above the floor at the
  standing pose the feet's height; the feet's and the torso's target orientations are their
  standing ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biped_balance.control.gait.footsteps import NAO_GAIT, GaitLimits
from biped_balance.io.robot_file import RobotFile
from biped_balance.model.foot import Foot
from biped_balance.model.nao import DCM_PERIOD, FOOT_HEIGHT, NAO_FOOT, NAO_V5_MASS, THIGH, TIBIA

__all__ = ["NAO_LEG", "NAO_STANDING_COM", "NAO_WALK", "WalkRobot", "robot_walk"]

NAO_LEG = THIGH + TIBIA
"""NAO's leg, hip to ankle, m (0.2029): the length the gait of another robot is scaled by."""
NAO_STANDING_COM = 0.2763
"""NAO's whole-body CoM above the floor standing upright in the walking model, m (0.27634)."""
_NAO_LEGS = tuple(
    f"{s}_{j}" for s in "lr" for j in ("hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll")
)
_CROUCH = (-0.4, 0.8, -0.4)  # hip, knee, ankle pitch about +y, rad: the foot flat


@dataclass(frozen=True)
class WalkRobot:
    """What the MuJoCo walk needs of a robot beyond its model (module docstring).

    Attributes
    ----------
    name : str
        The robot (named in messages and reports).
    legs : tuple of str
        The ten leg hinges in the IK's order: left hip roll, hip pitch, knee, ankle pitch, ankle
        roll, then the right ones.
    feet : (str, str)
        Left, right foot bodies (the soles' bodies).
    soles : (tuple of str, tuple of str)
        Each foot's sole geoms.
    torso : str
        The body with the free joint (its subtree is the whole robot).
    floor : str
        The floor geom.
    crouch : tuple of (str, float)
        The IK's start: (joint, angle rad) of the bent legs (straight knees are singular).
    foot_height : float
        The feet's tracked point (the ankle) above the floor at the standing pose, m.
    ankle : ((float, float, float), (float, float, float)) or None
        Left, right: the tracked point in the foot body's frame, m; None: the bodies' origins (NAO's feet).
    foot_quat, torso_quat : (float, float, float, float) or None
        Standing orientations (w, x, y, z) of the feet and the torso, the IK's targets; None: level.
    servo : (float, float)
        Servo stiffness N·m/rad and damping N·m·s/rad, every joint alike (NAO's); with
        ``servo_per_limit``, per N·m of each joint's torque limit (1/rad, s/rad).
    period : float
        Control period, s.
    gait : GaitLimits
        Step bounds.
    com_range : (float, float)
        Allowed CoM height above the floor, m.
    lift_range : (float, float)
        Allowed swing lift, m (the low end excluded).
    step_length, step_time, double_support, com_height, lift_height, width : float
        The default walk (as in :class:`~biped_balance.mujoco.walk_spec.WalkSpec`).
    foot : Foot
        Sole geometry about the ankle (reports' footprints).
    hip_yaw : (str, str) or None
        Left, right hip-yaw hinges the walk frees to steer the feet on its steered walks (NAO's
        HipYawPitch; an imported robot's hip yaw joints); None: none, and the robot walks straight
        forward only.
    mass : float
        The robot's mass, kg.
    servo_per_limit : bool
        Whether ``servo`` is per N·m of each joint's limit (imported robots).
    yaw_coupled : bool
        Whether the two ``hip_yaw`` hinges are one degree of freedom (NAO's one HipYawPitch motor:
        the IK moves them together); False: independent, one per leg (imported robots).
    """

    name: str
    legs: tuple[str, ...]
    feet: tuple[str, str]
    soles: tuple[tuple[str, ...], tuple[str, ...]]
    torso: str
    floor: str
    crouch: tuple[tuple[str, float], ...]
    foot_height: float
    ankle: tuple[tuple[float, ...], tuple[float, ...]] | None
    foot_quat: tuple[tuple[float, ...], tuple[float, ...]] | None
    torso_quat: tuple[float, ...] | None
    servo: tuple[float, float]
    period: float
    gait: GaitLimits
    com_range: tuple[float, float]
    lift_range: tuple[float, float]
    step_length: float
    step_time: float
    double_support: float
    com_height: float
    lift_height: float
    width: float
    foot: Foot
    hip_yaw: tuple[str, str] | None
    mass: float
    servo_per_limit: bool = False
    yaw_coupled: bool = False

    @property
    def label(self) -> str:
        """How messages name the robot: ``"NAO"`` for NAO, else its name."""
        return "NAO" if self.name == "nao" else repr(self.name)


NAO_WALK = WalkRobot(
    name="nao",
    legs=_NAO_LEGS,
    feet=("l_foot", "r_foot"),
    soles=(("l_sole",), ("r_sole",)),
    torso="torso",
    floor="floor",
    crouch=tuple(
        (f"{s}_{j}", a) for s in "lr" for j, a in (("hip_pitch", -0.4), ("knee_pitch", 0.8), ("ankle_pitch", -0.4))
    ),
    foot_height=FOOT_HEIGHT,
    ankle=None,
    foot_quat=None,
    torso_quat=None,
    servo=(100.0, 0.5),
    period=DCM_PERIOD,
    gait=NAO_GAIT,
    com_range=(0.23, 0.27),
    lift_range=(0.0, 0.05),
    step_length=0.04,
    step_time=0.5,
    double_support=0.1,
    com_height=0.26,
    lift_height=0.03,
    width=0.1,
    foot=NAO_FOOT,
    hip_yaw=("l_hip_yaw_pitch", "r_hip_yaw_pitch"),
    mass=NAO_V5_MASS,
    yaw_coupled=True,
)
"""NAO's walk: the ten leg hinges of :func:`~biped_balance.mujoco.nao.nao_mjcf` (``roll=True``), 100 N·m/rad
servos, its 10 ms DCM period, :data:`~biped_balance.control.gait.footsteps.NAO_GAIT`, CoM 0.23 to 0.27 m (below
0.23 m the bent knees need more than their 3.023 N·m and NAO falls within a few steps; above 0.27 m the legs are
almost straight and the IK nears its singularity)."""


def _level(quat: Any) -> bool:
    return bool(np.allclose(np.asarray(quat, dtype=float), (1.0, 0.0, 0.0, 0.0), atol=1e-12))


def robot_walk(
    path: str | Path,
    robot: RobotFile,
    *,
    mu: float = 0.7,
    servo: tuple[float, float] | None = None,
    hip_yaw: bool = False,
) -> tuple[Any, WalkRobot]:
    """An imported robot's walking model and its :class:`WalkRobot` (the rules of the module docstring).

    Parameters
    ----------
    path : path-like
        The URDF or MJCF file ``robot`` was imported from.
    robot : RobotFile
        Its robot file, with a ``[frontal]`` table (the roll joints) and knee joints.
    mu : float, keyword-only
        Sole-floor friction.
    servo : (float, float) or None, keyword-only
        Servo gains per N·m of each joint's torque limit, 1/rad and s/rad, instead of the rule's
        (:data:`~biped_balance.mujoco.robot.KNEE_SERVO`).
    hip_yaw : bool, keyword-only
        Free the hip yaw joints too (``WalkRobot.hip_yaw``), position servos by the same rule: the
        model of the steered walks (:attr:`~biped_balance.mujoco.walk_spec.WalkSpec.steered`:
        backward, sideways, turning); False (default): welded, the model of the straight walk
        forward.  The :class:`WalkRobot` is the same either way.

    Returns
    -------
    model : mujoco.MjModel
        The robot standing (``qpos0``), its ten leg joints (twelve with ``hip_yaw``) position
        servos (physics step 1 ms).
    walker : WalkRobot
        Its walk.

    Raises
    ------
    RobotImportError
        One line: no ``[frontal]`` table or roll joints, no knee joints, joints the file lacks (the
        robot file's hip yaw joints included, or not hinges), or ``hip_yaw`` for a robot without
        hip yaw joints.
    """
    from biped_balance.mujoco.engine import load_mujoco
    from biped_balance.mujoco.humanoid import RobotImportError, subtree
    from biped_balance.mujoco.robot import KNEE_SERVO, robot_model
    from biped_balance.mujoco.robot3d import foot_bodies

    j = robot.joints
    if j.knee is None:
        raise RobotImportError(
            f"robot {robot.name!r} names no knee joints: its walk needs them; "
            "re-import it with '--knee-joints LEFT,RIGHT'"
        )
    lam = robot.params.l1 / NAO_LEG
    time = math.sqrt(lam)
    h0 = float(robot.offsets.com_height)
    com_height = h0 - (NAO_STANDING_COM - NAO_WALK.com_height) * lam
    mass = float(robot.offsets.total_mass)
    servo = KNEE_SERVO if servo is None else servo
    rm = robot_model(path, robot, mu=mu, roll=True, servo=servo, hip_yaw=hip_yaw)
    mujoco = load_mujoco()
    model = rm.model
    data = mujoco.MjData(model)
    data.qpos[:] = rm.qpos0
    mujoco.mj_kinematics(model, data)
    model.qpos0[:] = rm.qpos0
    assert j.hip_roll is not None and j.ankle_roll is not None  # robot_model(roll=True) checked them
    legs = tuple(names[s] for s in range(2) for names in (j.hip_roll, j.hip, j.knee, j.ankle, j.ankle_roll))
    crouch = []
    for s in range(2):
        for name, angle in zip((j.hip[s], j.knee[s], j.ankle[s]), _CROUCH, strict=True):
            axis_y = float(data.xaxis[model.joint(name).id][1])
            crouch.append((name, angle if axis_y >= 0 else -angle))
    feet = foot_bodies(rm)
    ankles = [np.array(data.xanchor[rm.joints["ankle"][s]]) for s in range(2)]
    R = [data.xmat[b].reshape(3, 3) for b in feet]
    offsets = [R[s].T @ (ankles[s] - data.xpos[feet[s]]) for s in range(2)]
    soles = tuple(
        tuple(sorted(model.geom(g).name for g in rm.soles if int(model.geom_bodyid[g]) in subtree(model, rm.feet[s])))
        for s in range(2)
    )
    foot_quat = tuple(tuple(float(v) for v in data.xquat[b]) for b in feet)
    torso_quat = tuple(float(v) for v in data.xquat[rm.root])
    w0 = float(abs(ankles[0][1] - ankles[1][1]))
    ratio = w0 / NAO_WALK.width
    gait = GaitLimits(
        step_length=NAO_GAIT.step_length * lam,
        step_length_back=NAO_GAIT.step_length_back * lam,
        min_width=NAO_GAIT.min_width * ratio,
        max_width=NAO_GAIT.max_width * ratio,
        max_turn=NAO_GAIT.max_turn,
        step_time=NAO_GAIT.step_time * time,
        source=f"NAO's (biped_balance.control.gait.footsteps.NAO_GAIT) scaled to {robot.name}: lengths by "
        f"{lam:.4g} (leg length), times by {time:.4g}, widths by {ratio:.4g} (standing ankle separation)",
    )
    lo, hi = NAO_WALK.com_range
    walker = WalkRobot(
        name=robot.name,
        legs=legs,
        feet=(model.body(feet[0]).name, model.body(feet[1]).name),
        soles=(soles[0], soles[1]),
        torso=model.body(rm.root).name,
        floor="_floor",
        crouch=tuple(crouch),
        foot_height=float(0.5 * (ankles[0][2] + ankles[1][2])),
        ankle=None
        if np.allclose(offsets, 0.0, atol=1e-12)
        else (tuple(float(v) for v in offsets[0]), tuple(float(v) for v in offsets[1])),
        foot_quat=None if all(_level(q) for q in foot_quat) else (foot_quat[0], foot_quat[1]),
        torso_quat=None if _level(torso_quat) else torso_quat,
        servo=servo,
        period=float(robot.dcm_period),
        gait=gait,
        com_range=(h0 - (NAO_STANDING_COM - lo) * lam, h0 - (NAO_STANDING_COM - hi) * lam),
        lift_range=(0.0, NAO_WALK.lift_range[1] * lam),
        step_length=NAO_WALK.step_length * lam,
        step_time=NAO_WALK.step_time * time,
        double_support=NAO_WALK.double_support * time,
        com_height=com_height,
        lift_height=NAO_WALK.lift_height * lam,
        width=w0,
        foot=robot.foot,
        hip_yaw=rm.hip_yaw,
        mass=mass,
        servo_per_limit=True,
    )
    return model, walker

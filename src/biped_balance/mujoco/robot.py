"""Any imported humanoid as a multi-body MuJoCo model, with a two-link controller closed on it.

:func:`robot_model` turns a URDF or MJCF file (the one a robot file was
imported from) into a standing model: every joint except the ankle, hip and
knee pitch joints is welded at the standing pose (the child body's frame is
moved to where the joint put it, then the joint is deleted, so the weld is
exact), a free joint carries the root, the feet's collision geoms touch a
floor plane and nothing else collides.  Each ankle and hip pitch joint gets a
motor limited to that joint's own torque limit; each knee a position servo
holding the standing angle.

:func:`run_robot` is :func:`biped_balance.mujoco.nao.run_nao` for any such
model: the controller runs every DCM period with zero-order hold, sees the
lumped state (leg line from the ankle to the hip, trunk relative to it, both
from the kinematics), its torques are split equally over the left and right
joints, pushes are force pulses, and the same fall events end a run.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from biped_balance.control.law import Controller
from biped_balance.io.robot_file import RobotFile
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.nao import JOINT_TORQUE
from biped_balance.model.pushes import Push
from biped_balance.mujoco.engine import keep_foot, load_mujoco
from biped_balance.mujoco.engine import quat_pitch as _pitch
from biped_balance.mujoco.humanoid import (
    RobotImportError,
    collision_geoms,
    geom_box,
    hip_yaw_joints,
    joint_effort,
    joint_pair,
    load_spec,
    standing_model,
    subtree,
)
from biped_balance.mujoco.multibody import FallThresholds, NaoRun, Sample, controller_steps, run_multibody
from biped_balance.mujoco.nao import KNEE_SERVO as NAO_KNEE_SERVO

__all__ = ["KNEE_SERVO", "ROLL_KINDS", "RobotBody", "RobotModel", "robot_model", "run_robot"]

ROLL_KINDS = ("ankle_roll", "hip_roll")
"""The keys of a 3D :class:`RobotModel`'s roll joints and motors (``roll=True``)."""

KNEE_SERVO = (NAO_KNEE_SERVO[0] / JOINT_TORQUE, NAO_KNEE_SERVO[1] / JOINT_TORQUE)
"""Knee servo gains per N·m of the knee's torque limit, 1/rad and s/rad: NAO's
servo (:data:`biped_balance.mujoco.nao.KNEE_SERVO`, 100 N·m/rad and 0.5 N·m·s/rad
at a 3.023 N·m limit) scaled to each robot's knee, so that every knee saturates
at the same 0.03 rad of error."""


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A standing model and the addresses :func:`run_robot` needs.

    Attributes
    ----------
    model : mujoco.MjModel
    qpos0 : ndarray (nq,)
        Standing pose, soles on the floor.
    joints : dict
        ``"ankle"``, ``"hip"``, ``"knee"`` -> (left, right) joint ids.
    signs : dict
        ``"ankle"``, ``"hip"`` -> (left, right) signs s with q = s (θ - θ0).
    theta0 : dict
        Standing joint angles, rad, same keys as ``joints``.
    actuators : dict
        ``"ankle"``, ``"hip"``, ``"knee"`` -> (left, right) actuator ids.
    limits : dict
        ``"ankle"``, ``"hip"`` -> (left, right) torque limits, N·m.
    root : int
        Body id carrying the free joint (part of the trunk).
    feet, soles : tuple of int, set of int
        Foot bodies (the ankle joints' bodies) and their collision geoms.
    leg_bodies : tuple of tuple of int
        Per side, the leg bodies (hip subtree less the foot subtree).
    tilt0 : float
        Leg line from the vertical at the standing pose, rad.
    roll_joints, roll_actuators : dict
        ``"ankle_roll"``, ``"hip_roll"`` -> (left, right) joint and motor ids;
        empty unless built with ``roll=True``.
    roll_signs : dict
        Same keys -> (left, right) ``+1`` where the joint's world axis points
        along +x at the standing pose, ``-1`` along -x: a torque about +x is
        ``sign * motor torque``.
    roll_theta0 : dict
        Same keys -> standing joint angles, rad.
    roll_limits : dict
        Same keys -> (left, right) torque limits, N·m.
    hip_yaw : (str, str) or None
        With ``roll=True``: each leg's hip yaw hinge (the robot file's, else found in the model:
        :func:`~biped_balance.mujoco.humanoid.hip_yaw_joints`), free only when built with
        ``hip_yaw=True``; None: none.
    """

    model: Any
    qpos0: np.ndarray
    joints: dict[str, tuple[int, int]]
    signs: dict[str, tuple[float, float]]
    theta0: dict[str, tuple[float, float]]
    actuators: dict[str, tuple[int, int]]
    limits: dict[str, tuple[float, float]]
    root: int
    feet: tuple[int, int]
    soles: set[int]
    leg_bodies: tuple[tuple[int, ...], tuple[int, ...]]
    tilt0: float
    roll_joints: dict[str, tuple[int, int]] = field(default_factory=dict)
    roll_actuators: dict[str, tuple[int, int]] = field(default_factory=dict)
    roll_signs: dict[str, tuple[float, float]] = field(default_factory=dict)
    roll_theta0: dict[str, tuple[float, float]] = field(default_factory=dict)
    roll_limits: dict[str, tuple[float, float]] = field(default_factory=dict)
    hip_yaw: tuple[str, str] | None = None


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    load_mujoco().mju_mulQuat(out, a, b)
    return out


def _axis_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    out = np.zeros(4)
    load_mujoco().mju_axisAngle2Quat(out, axis, angle)
    return out


def _rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    load_mujoco().mju_rotVecQuat(out, v, quat)
    return out


def _conj(quat: np.ndarray) -> np.ndarray:
    return np.array([quat[0], -quat[1], -quat[2], -quat[3]])


def _weld(spec: Any, model: Any, qpos: np.ndarray, keep: set[str]) -> None:
    """Fix every joint of ``spec`` not in ``keep`` (and not free) at ``qpos``, exactly, by moving body frames."""
    mujoco = load_mujoco()
    if spec.frames:
        raise RobotImportError("files with <frame> elements cannot be simulated yet (the weld moves body frames)")
    for b in spec.bodies[1:]:
        i = model.body(b.name).id
        b.pos, b.quat = model.body_pos[i].copy(), model.body_quat[i].copy()
        b.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    for j in range(model.njnt):
        name = model.joint(j).name
        kind = model.jnt_type[j]
        if kind == mujoco.mjtJoint.mjJNT_FREE or name in keep:
            continue
        body = spec.body(model.body(int(model.jnt_bodyid[j])).name)
        adr = int(model.jnt_qposadr[j])
        anchor, axis = model.jnt_pos[j], model.jnt_axis[j]
        if kind == mujoco.mjtJoint.mjJNT_HINGE:
            turn = _axis_quat(axis, float(qpos[adr] - model.qpos0[adr]))
            # X <- X . T(anchor) R T(-anchor): the anchor stays where it is
            body.pos = body.pos + _rotate(body.quat, anchor - _rotate(turn, anchor))
            body.quat = _quat_mul(body.quat, turn)
        elif kind == mujoco.mjtJoint.mjJNT_SLIDE:
            body.pos = body.pos + _rotate(body.quat, axis * float(qpos[adr] - model.qpos0[adr]))
        else:
            body.quat = _quat_mul(body.quat, qpos[adr : adr + 4] / np.linalg.norm(qpos[adr : adr + 4]))
    for joint in [j for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE and j.name not in keep]:
        spec.delete(joint)


def robot_model(
    path: str | Path,
    robot: RobotFile,
    *,
    mu: float = 0.7,
    timestep: float = 1e-3,
    coulomb: bool = True,
    knee_servo: tuple[float, float] = KNEE_SERVO,
    roll: bool = False,
    servo: tuple[float, float] | None = None,
    hip_yaw: bool = False,
) -> RobotModel:
    """The standing multi-body model of ``robot`` from its source file ``path`` (see module docstring).

    Parameters
    ----------
    path : path-like
        The URDF or MJCF file ``robot`` was imported from.
    robot : RobotFile
        Gives the joint names, the pose, the knee angle and the ankle and hip
        armature (half of each lumped value on each side's joint, replacing the
        file's).
    mu : float, keyword-only
        Sole-floor friction coefficient.
    timestep : float, keyword-only
        Physics step, s.
    coulomb : bool, keyword-only
        Keep the file's joint ``frictionloss`` (else none).
    knee_servo : (float, float), keyword-only
        Knee servo gains per N·m of the knee's torque limit (see :data:`KNEE_SERVO`).
    roll : bool, keyword-only
        Keep the robot file's hip-roll and ankle-roll joints too (``robot.joints.hip_roll``,
        ``ankle_roll``; the file must have a ``[frontal]`` table), each with a motor at its own
        torque limit (the file's; where it gives none, the ``[frontal]`` table's); default
        False: the sagittal model, unchanged.
    servo : (float, float) or None, keyword-only
        Make every kept joint's actuator (the pitch motors, the knee servos and, with ``roll``,
        the roll motors) a position servo, its gains per N·m of that joint's torque limit (1/rad
        and s/rad, as ``knee_servo``: :data:`KNEE_SERVO` makes each joint saturate at 0.03 rad of
        error, as NAO's walking servos do), its force saturated at that limit and its target
        unlimited (the walking model of :func:`~biped_balance.mujoco.walk_robot.robot_walk`);
        None (default): as above.
    hip_yaw : bool, keyword-only
        With ``roll``: keep each leg's hip yaw hinge too (:attr:`RobotModel.hip_yaw`), with a
        motor ``{l,r}_hip_yaw`` at its own torque limit (the file's; where it gives none, the
        ``[frontal]`` table's hip-roll limit), a position servo with ``servo``; default False:
        welded at the pose.

    Returns
    -------
    RobotModel
        The compiled model posed standing, with its joint, actuator and body ids.

    Raises
    ------
    RobotImportError
        No ankle and hip joints named; with ``roll``, no ``[frontal]`` table or roll joints
        (one line naming the import options that add them), or roll joints not in the file;
        ``hip_yaw`` without ``roll`` or without hip yaw joints, or a robot file's hip yaw joints
        not in the file or not hinges.
    """
    mujoco = load_mujoco()
    j = robot.joints
    if not all(j.ankle) or not all(j.hip):
        raise RobotImportError(f"robot {robot.name!r} names no ankle and hip joints: cannot build its model")
    if roll and (robot.frontal is None or j.hip_roll is None or j.ankle_roll is None):
        raise RobotImportError(
            f"robot {robot.name!r} has no [frontal] table and roll joints: its 3D model needs them; re-import it with "
            "'biped-balance robot import FILE ... --hip-roll-joints LEFT,RIGHT --ankle-roll-joints LEFT,RIGHT'"
        )
    spec, _ = load_spec(path)
    for i, geom in enumerate(spec.geoms):  # names, so that the soles can be found after the welds
        geom.name = geom.name or f"_geom{i}"
    sm = standing_model(spec, j, name=Path(path).name)
    model0, data0 = sm.model, sm.data
    kinds = ("ankle", "hip", "knee") if j.knee is not None else ("ankle", "hip")
    names = {k: tuple(model0.joint(i).name for i in sm.joints[k]) for k in kinds}
    theta0 = {k: tuple(float(sm.qpos[model0.jnt_qposadr[i]]) for i in sm.joints[k]) for k in kinds}
    signs = {k: tuple(-float(np.sign(data0.xaxis[i][1])) for i in sm.joints[k]) for k in ("ankle", "hip")}
    limits = {k: tuple(joint_effort(mujoco, model0, i) for i in sm.joints[k]) for k in kinds}
    for k, pair in limits.items():
        if any(math.isnan(v) for v in pair):
            half = {"ankle": robot.torque_limit[0], "hip": robot.torque_limit[1]}.get(k, robot.torque_limit[0]) / 2
            limits[k] = (half, half)
    feet_ids = {b for i in sm.joints["ankle"] for b in subtree(model0, int(model0.jnt_bodyid[i]))}
    sole_names = [model0.geom(g).name for g in collision_geoms(model0, feet_ids)]
    keep = {n for pair in names.values() for n in pair}
    rolls = _roll_joints(mujoco, model0, data0, sm.qpos, robot) if roll else {}
    keep |= {n for value in rolls.values() for n in value[0]}
    yaw_names = hip_yaw_joints(mujoco, model0, data0, j) if roll else None
    yaw_limits: tuple[float, ...] = ()
    if hip_yaw:
        if yaw_names is None or robot.frontal is None:
            raise RobotImportError(
                f"robot {robot.name!r} has no hip yaw joints to free (none recorded, none found): name them with "
                "'biped-balance robot import FILE ... --hip-yaw-joints LEFT,RIGHT'"
            )
        keep |= set(yaw_names)
        fallback = robot.frontal.hip_torque
        yaw_limits = tuple(
            fallback if math.isnan(v := joint_effort(mujoco, model0, model0.joint(n).id)) else v for n in yaw_names
        )
    _weld(spec, model0, sm.qpos, keep)
    for element in [*spec.actuators, *spec.sensors, *spec.tendons, *spec.equalities, *spec.keys]:
        spec.delete(element)
    root_body = spec.bodies[1] if len(spec.worldbody.bodies) == 1 else None
    if root_body is None:
        raise RobotImportError("the model must have a single root body under the world")
    if not any(jt.type == mujoco.mjtJoint.mjJNT_FREE for jt in root_body.joints):
        root_body.add_freejoint(name="root")
    for geom in spec.geoms:
        foot = geom.name in sole_names
        geom.contype, geom.conaffinity = (2, 1) if foot else (0, 0)
        if foot:
            geom.friction = [mu, geom.friction[1], geom.friction[2]]
    for jt in spec.joints:
        if not coulomb:
            jt.frictionloss = 0.0
    # the robot file's armature (lumped, both legs) is the model's: half on each side's joint
    for k, lumped in (("ankle", robot.armature[0]), ("hip", robot.armature[1])):
        for n in names[k]:
            spec.joint(n).armature = lumped / 2
    _floor_and_motors(mujoco, spec, mu=mu, names=names, limits=limits, knee_servo=knee_servo)
    for k, (roll_names, _, _, roll_limits) in rolls.items():
        for side, n, lim in zip("lr", roll_names, roll_limits, strict=True):
            act = spec.add_actuator(name=f"{side}_{k}", target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_motor()
            act.ctrlrange = [-lim, lim]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if hip_yaw and yaw_names is not None:
        for side, n, lim in zip("lr", yaw_names, yaw_limits, strict=True):
            act = spec.add_actuator(name=f"{side}_hip_yaw", target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_motor()
            act.ctrlrange = [-lim, lim]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if servo is not None:
        for act in spec.actuators:  # each limit: a motor's control range, a knee servo's force range
            lim = float(act.ctrlrange[1] if act.ctrllimited == mujoco.mjtLimited.mjLIMITED_TRUE else act.forcerange[1])
            act.set_to_position(kp=servo[0] * lim, kv=servo[1] * lim)
            act.forcerange = [-lim, lim]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    try:
        model = spec.compile()
    except Exception as exc:
        raise RobotImportError(f"cannot compile the standing model of {Path(path).name}: {exc}") from None
    yaw_angles = {n: float(sm.qpos[model0.jnt_qposadr[model0.joint(n).id]]) for n in yaw_names or ()} if hip_yaw else {}
    rm = _addresses(mujoco, model, robot, names, theta0, signs, limits, sole_names, rolls, yaw_angles)
    if not rolls:
        return rm
    ids = {k: (model.joint(v[0][0]).id, model.joint(v[0][1]).id) for k, v in rolls.items()}
    return dataclasses.replace(
        rm,
        roll_joints={k: (int(a), int(b)) for k, (a, b) in ids.items()},
        roll_actuators={k: (model.actuator(f"l_{k}").id, model.actuator(f"r_{k}").id) for k in rolls},
        roll_signs={k: v[1] for k, v in rolls.items()},
        roll_theta0={k: v[2] for k, v in rolls.items()},
        roll_limits={k: v[3] for k, v in rolls.items()},
        hip_yaw=yaw_names,
    )


_RollJoints = tuple[tuple[str, str], tuple[float, float], tuple[float, float], tuple[float, float]]
"""A roll joint pair: (left, right) names, axis signs, standing angles (rad) and torque limits (N·m)."""


def _roll_joints(mujoco: Any, model: Any, data: Any, qpos: np.ndarray, robot: RobotFile) -> dict[str, _RollJoints]:
    """The robot file's roll joints in the posed source ``model`` (``data``: its kinematics at ``qpos``)."""
    fp = robot.frontal
    assert fp is not None and robot.joints.hip_roll is not None and robot.joints.ankle_roll is not None
    out: dict[str, _RollJoints] = {}
    for k, option, pair, fallback in (
        ("ankle_roll", "ankle-roll-joints", robot.joints.ankle_roll, fp.ankle_torque),
        ("hip_roll", "hip-roll-joints", robot.joints.hip_roll, fp.hip_torque),
    ):
        ids = joint_pair(mujoco, model, option, pair)
        signs = tuple(1.0 if float(data.xaxis[i][0]) >= 0 else -1.0 for i in ids)
        theta0 = tuple(float(qpos[model.jnt_qposadr[i]]) for i in ids)
        lims = tuple(fallback if math.isnan(v := joint_effort(mujoco, model, i)) else v for i in ids)
        out[k] = (pair, (signs[0], signs[1]), (theta0[0], theta0[1]), (lims[0], lims[1]))
    return out


def _floor_and_motors(
    mujoco: Any,
    spec: Any,
    *,
    mu: float,
    names: dict[str, tuple[str, ...]],
    limits: dict[str, tuple[float, ...]],
    knee_servo: tuple[float, float],
) -> None:
    """Our floor plane (the file's own floor geoms removed); a motor on each ankle and hip pitch joint limited to
    its torque ``limits``, N·m; a saturated position servo on each knee (if any) holding its standing angle."""
    for geom in list(spec.worldbody.geoms):  # the file's own floor, if any, gives way to ours
        spec.delete(geom)
    spec.worldbody.add_geom(
        name="_floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[5, 5, 0.1],
        friction=[mu, 0.005, 0.0001],
        contype=1,
        conaffinity=1,
    )
    for k in ("ankle", "hip"):
        for side, n, lim in zip("lr", names[k], limits[k], strict=True):
            act = spec.add_actuator(name=f"{side}_{k}", target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_motor()
            act.ctrlrange = [-lim, lim]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if "knee" in names:
        for side, n, lim in zip("lr", names["knee"], limits["knee"], strict=True):
            act = spec.add_actuator(name=f"{side}_knee", target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=knee_servo[0] * lim, kv=knee_servo[1] * lim)
            act.forcerange = [-lim, lim]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE


def _addresses(
    mujoco: Any,
    model: Any,
    robot: RobotFile,
    names: dict[str, tuple[str, ...]],
    theta0: dict[str, tuple[float, ...]],
    signs: dict[str, tuple[float, ...]],
    limits: dict[str, tuple[float, ...]],
    sole_names: list[str],
    rolls: dict[str, _RollJoints],
    free: dict[str, float],
) -> RobotModel:
    joints = {k: (model.joint(n[0]).id, model.joint(n[1]).id) for k, n in names.items()}
    acts = {k: (model.actuator(f"l_{k}").id, model.actuator(f"r_{k}").id) for k in names}
    data = mujoco.MjData(model)
    for k, ids in joints.items():
        for i, t in zip(ids, theta0[k], strict=True):
            data.qpos[model.jnt_qposadr[i]] = t
    for pair, _, angles, _ in rolls.values():  # the roll joints at their standing angles
        for n, t in zip(pair, angles, strict=True):
            data.qpos[model.jnt_qposadr[model.joint(n).id]] = t
    for n, t in free.items():  # other kept joints (the hip yaw ones) at their standing angles
        data.qpos[model.jnt_qposadr[model.joint(n).id]] = t
    mujoco.mj_kinematics(model, data)
    soles = {model.geom(n).id for n in sole_names}
    lowest = min(float(np.min(geom_box(data, model, g)[:, 2])) for g in soles)
    root = int(model.jnt_bodyid[0])
    data.qpos[2] -= lowest  # soles on the floor
    mujoco.mj_kinematics(model, data)
    feet = (int(model.jnt_bodyid[joints["ankle"][0]]), int(model.jnt_bodyid[joints["ankle"][1]]))
    leg = []
    for s in range(2):
        hip = subtree(model, int(model.jnt_bodyid[joints["hip"][s]]))
        leg.append(tuple(sorted(hip - subtree(model, feet[s]))))
    ankle = 0.5 * (data.xanchor[joints["ankle"][0]] + data.xanchor[joints["ankle"][1]])
    hip = 0.5 * (data.xanchor[joints["hip"][0]] + data.xanchor[joints["hip"][1]])
    tilt0 = math.atan2(hip[0] - ankle[0], hip[2] - ankle[2])
    return RobotModel(
        model=model,
        qpos0=data.qpos.copy(),
        joints=joints,
        signs={k: (float(v[0]), float(v[1])) for k, v in signs.items()},
        theta0={k: (float(v[0]), float(v[1])) for k, v in theta0.items()},
        actuators=acts,
        limits={k: (float(v[0]), float(v[1])) for k, v in limits.items()},
        root=root,
        feet=feet,
        soles=soles,
        leg_bodies=(leg[0], leg[1]),
        tilt0=tilt0,
    )


class RobotBody:
    """Sensing, actuation, placement and pushes of a :class:`RobotModel` (see :func:`run_robot`)."""

    def __init__(self, mujoco: Any, rm: RobotModel) -> None:
        self.mujoco, self.rm, self.model = mujoco, rm, rm.model
        self.data = mujoco.MjData(rm.model)
        self.data.qpos[:] = rm.qpos0
        mujoco.mj_kinematics(rm.model, self.data)
        self.root_quat0 = self.data.xquat[rm.root].copy()
        self.foot_pitch0 = [_pitch(self.data.xquat[b]) for b in rm.feet]
        self.knee0 = rm.theta0.get("knee", (0.0, 0.0))
        self._jacp, self._jacr = np.zeros((3, rm.model.nv)), np.zeros((3, rm.model.nv))

    def _point_velocity(self, point: np.ndarray, body: int) -> np.ndarray:
        self.mujoco.mj_jac(self.model, self.data, self._jacp, self._jacr, point, body)
        return self._jacp @ self.data.qvel

    def sense(self) -> FloatArray:
        """Lumped [q1, q2, dq1, dq2] from the kinematics (mean of both legs); needs current kinematics."""
        rm, data = self.rm, self.data
        trunk = _pitch(data.xquat[rm.root]) - _pitch(self.root_quat0)
        rate = float(data.cvel[rm.root][1])  # world angular velocity about y
        out = np.zeros(4)
        for s in range(2):
            ja, jh = rm.joints["ankle"][s], rm.joints["hip"][s]
            a, h = data.xanchor[ja], data.xanchor[jh]
            va = self._point_velocity(a, int(self.model.jnt_bodyid[ja]))
            vh = self._point_velocity(h, int(self.model.jnt_bodyid[jh]))
            dx, dz = h[0] - a[0], h[2] - a[2]
            vx, vz = vh[0] - va[0], vh[2] - va[2]
            q1 = math.atan2(dx, dz) - rm.tilt0
            dq1 = (vx * dz - vz * dx) / (dx * dx + dz * dz)
            out += 0.5 * np.array([q1, trunk - q1, dq1, rate - dq1])
        return out

    def apply(self, u: FloatArray) -> None:
        """Lumped torques [ankle, hip], half to each side's joint, in the joint's sign.

        Parameters
        ----------
        u : ndarray, shape (2,)
            Lumped torques [ankle, hip], N·m.
        """
        rm = self.rm
        for k, value in (("ankle", u[0]), ("hip", u[1])):
            for s in range(2):
                self.data.ctrl[rm.actuators[k][s]] = rm.signs[k][s] * 0.5 * value
        if "knee" in rm.actuators:
            for s in range(2):
                self.data.ctrl[rm.actuators["knee"][s]] = self.knee0[s]

    def lumped_torque(self) -> FloatArray:
        """Applied lumped [ankle, hip], N·m (after saturation)."""
        rm, f = self.rm, self.data.actuator_force
        return np.array(
            [sum(rm.signs[k][s] * float(f[rm.actuators[k][s]]) for s in range(2)) for k in ("ankle", "hip")]
        )

    def place(self, x0: FloatArray) -> None:
        """Pose at the lumped state ``x0``, both soles flat where they stand.

        Parameters
        ----------
        x0 : ndarray, shape (4,)
            Lumped state, rad and rad/s.
        """
        mujoco, model, data, rm = self.mujoco, self.model, self.data, self.rm
        mujoco.mj_resetData(model, data)
        data.qpos[:] = rm.qpos0
        for k, (q, dq) in (("ankle", (x0[0], x0[2])), ("hip", (x0[1], x0[3]))):
            for s in range(2):
                j = rm.joints[k][s]
                data.qpos[model.jnt_qposadr[j]] = rm.theta0[k][s] + rm.signs[k][s] * q
                data.qvel[model.jnt_dofadr[j]] = rm.signs[k][s] * dq
        mujoco.mj_kinematics(model, data)
        foot0 = data.xpos[rm.feet[0]].copy()
        pitch = float(x0[0] + x0[1])  # the trunk pitch that keeps the feet flat
        turn = _axis_quat(np.array([0.0, 1.0, 0.0]), pitch)
        data.qpos[3:7] = _quat_mul(turn, rm.qpos0[3:7])
        # the free joint's angular velocity is in the root's own frame
        data.qvel[3:6] = _rotate(_conj(data.qpos[3:7]), np.array([0.0, x0[2] + x0[3], 0.0]))
        keep_foot(model, data, rm.feet[0], foot0)

    def push_targets(self, height: float, l1: float) -> list[tuple[int, np.ndarray, float]]:
        """(body, world point, share): ``height`` above the ankle on each leg line, or on the trunk above the hip.

        Parameters
        ----------
        height : float
            Height above the ankle axis, m.
        l1 : float
            The two-link leg length, m (legs below, trunk above).

        Returns
        -------
        list of (int, ndarray, float)
            Body id, world point (3,) in m, and the share (0.5 per side).
        """
        rm, data = self.rm, self.data
        targets = []
        for s in range(2):
            a = data.xanchor[rm.joints["ankle"][s]]
            h = data.xanchor[rm.joints["hip"][s]]
            if height <= l1:
                point = a + (h - a) * height / l1
                body = min(rm.leg_bodies[s], key=lambda b: float(np.sum((data.xipos[b] - point) ** 2)))
                targets.append((body, point, 0.5))
            else:
                turn = _quat_mul(data.xquat[rm.root], _conj(self.root_quat0))  # the trunk's rotation since standing
                targets.append((rm.root, h + _rotate(turn, _standing_axis(rm)) * (height - l1), 0.5))
        return targets


def _standing_axis(rm: RobotModel) -> np.ndarray:
    return np.array([math.sin(rm.tilt0), 0.0, math.cos(rm.tilt0)])


def run_robot(
    controller: Controller,
    rm: RobotModel,
    robot: RobotFile,
    *,
    x0: ArrayLike | None = None,
    push: Push | None = None,
    duration: float = 3.0,
    period: float | None = None,
    delay: int = 0,
    pulse: float = 0.01,
    fall_angle: float = math.pi / 2,
    foot_tilt: float = 0.5,
    knee_bend: float = 0.5,
    drop: float = 0.8,
) -> NaoRun:
    """Run a two-link ``controller`` on the multi-body robot ``rm``, as :func:`~biped_balance.mujoco.nao.run_nao` does.

    ``period`` defaults to the robot's DCM period; it must be a whole number
    of the model's timestep.  Pushes act horizontally ``push.height`` above
    the ankle axis, half on each leg below the hip, on the trunk above; an
    impulse becomes a pulse of ``pulse`` s.  Returns a :class:`NaoRun`
    (``joint_torque``: l/r hip, l/r ankle, l/r knee actuator forces).

    Parameters
    ----------
    controller : Controller
        The two-link law.
    rm : RobotModel
        From :func:`robot_model`.
    robot : RobotFile
        The robot file ``rm`` was made from (DCM period, limits).
    x0 : array_like, shape (4,), optional, keyword-only
        Initial lumped state, rad and rad/s (default upright at rest).
    push : Push, optional, keyword-only
        The push.
    duration : float, keyword-only
        Simulated time, s.
    period : float, optional, keyword-only
        Controller period, s (default the robot's DCM period).
    delay : int, keyword-only
        Measurement delay, periods.
    pulse : float, keyword-only
        Duration of an impulse's force pulse, s.
    fall_angle, foot_tilt, knee_bend : float, keyword-only
        Fall thresholds, rad.
    drop : float, keyword-only
        Fall when the trunk is below this fraction of its standing height.

    Returns
    -------
    NaoRun
        The run sampled once per period and its event.
    """
    period = robot.dcm_period if period is None else period
    controller_steps(period, float(rm.model.opt.timestep), delay)
    bot = RobotBody(load_mujoco(), rm)
    bot.place(np.zeros(4) if x0 is None else np.asarray(x0, dtype=np.float64))
    return run_multibody(
        controller,
        _RobotLoop(bot, robot.params.l1),
        duration=duration,
        period=period,
        delay=delay,
        push=push,
        pulse=pulse,
        falls=FallThresholds(fall_angle=fall_angle, foot_tilt=foot_tilt, knee_bend=knee_bend, drop=drop),
        settings={"engine": "mujoco-robot", "period": period, "duration": duration, "delay": int(delay)},
    )


class _RobotLoop:
    """:class:`RobotBody` as :func:`~biped_balance.mujoco.multibody.run_multibody` drives it; ``l1`` the leg, m."""

    def __init__(self, bot: RobotBody, l1: float) -> None:
        rm = bot.rm
        self.bot, self.model, self.data, self.l1 = bot, rm.model, bot.data, l1
        self.soles, self.torso, self.ankle_joint = rm.soles, rm.root, rm.joints["ankle"][0]
        self._order = [rm.actuators[k][s] for k in ("hip", "ankle", "knee") if k in rm.actuators for s in range(2)]

    def measure(self) -> FloatArray:
        mujoco, model, data = self.bot.mujoco, self.model, self.data
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_comVel(model, data)
        return self.bot.sense()

    def actuate(self, u: FloatArray) -> None:
        self.bot.apply(u)

    def sample(self) -> Sample:
        bot, rm, model, data = self.bot, self.bot.rm, self.model, self.data
        knees = (
            [float(data.qpos[model.jnt_qposadr[j]]) - k0 for j, k0 in zip(rm.joints["knee"], bot.knee0, strict=True)]
            if "knee" in rm.joints
            else [0.0, 0.0]
        )
        forces = [float(data.actuator_force[a]) for a in self._order]
        return Sample(
            feet=[_pitch(data.xquat[b]) - p0 for b, p0 in zip(rm.feet, bot.foot_pitch0, strict=True)],
            knees=knees,
            joint_torque=np.array(forces + [0.0] * (6 - len(forces))),
            torque=bot.lumped_torque(),
            torso_height=float(data.xpos[rm.root][2]),
        )

    def push_targets(self, height: float) -> list[tuple[int, FloatArray, float]]:
        return self.bot.push_targets(height, self.l1)

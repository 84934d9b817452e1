"""The two-link equivalent of any humanoid, from its URDF or MJCF file.

MuJoCo's own parser reads the file (``mujoco.MjSpec.from_file``, URDF or
MJCF) and its compiler builds the body tree; nothing here reads XML except the
URDF joint velocity limits, which MuJoCo's URDF parser drops.  Mesh geoms
whose files are absent are removed from the spec before compiling (a
warning): the mass properties come from the file's inertial elements, never
from geometry, and a file without any is refused.

At the standing pose (the file's keyframe or its zero pose, knees at the
given angle) the bodies fall into three groups by the tree: the feet (the
subtree of each ankle pitch joint's body), the legs (the subtree of each hip
pitch joint's body, less the feet) and the trunk (everything else).  With the
ankle point A and the hip point H the means of the left and right joint
anchors in the sagittal (x, z) plane and e the unit vector from A to H:

* ``l1 = |H - A|``, ``lc1 = (c_legs - A)·e``, ``lc2 = (c_trunk - H)·e``;
* ``J1``, ``J2``: pitch inertia (about world y through the group's CoM) of the
  composite rigid body of each group, each body's rotated inertia plus its
  parallel-axis term;
* friction, limits and armature: the left and right joints act in parallel,
  so torque limits, friction, damping and armature add and velocity and
  position ranges are the tighter of the two;
* the CoM offsets normal to e, which the two-link model ignores, are reported.

With the hip-roll and ankle-roll joints named, the frontal model is lumped too
(:mod:`biped_balance.mujoco.frontal_lumping`) and written as the robot file's
``[frontal]`` table, the joint names in ``[joints]``.

Sign convention: x forward, z up, the pitch axes along ±y; ``q1 = -a_y θ_ankle``
and ``q2 = -a_y θ_hip`` for a joint axis ``a`` (world) whose child is on the
foot side, so that q1 > 0 leans the legs forward.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biped_balance.io.robot_file import JointNames, Offsets, Provenance, RobotFile
from biped_balance.model.foot import Foot
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.mujoco.engine import load_mujoco
from biped_balance.mujoco.frontal_lumping import frontal_params
from biped_balance.mujoco.humanoid import (
    RobotImportError,
    StandingModel,
    collision_geoms,
    geom_box,
    joint_effort,
    joint_pair,
    load_spec,
    standing_model,
)
from biped_balance.mujoco.lumping import BodyGroups, LumpedGroup, body_groups, check_symmetric

__all__ = ["ImportedRobot", "RobotImportError", "import_robot"]

PITCH_TOLERANCE = 1e-3
"""A pitch joint's world axis may be this far (|a x y|, rad) from the lateral axis."""


@dataclass(frozen=True)
class ImportedRobot:
    """What :func:`import_robot` found.

    Attributes
    ----------
    robot : RobotFile
    legs, trunk, feet : LumpedGroup
    total_mass : float
        Sum of the compiled model's body masses, kg.
    com : ndarray (3,)
        Whole-body CoM from the groups, m (world; the floor-free standing pose).
    ankle_point : ndarray (3,)
        Mid-point of the ankle anchors, m.
    warnings : tuple of str
    """

    robot: RobotFile
    legs: LumpedGroup
    trunk: LumpedGroup
    feet: LumpedGroup
    total_mass: float
    com: np.ndarray
    ankle_point: np.ndarray
    warnings: tuple[str, ...]


def _axis_sign(model: Any, data: Any, j: int, option: str) -> float:
    axis = data.xaxis[j]
    if np.linalg.norm(np.cross(axis, [0.0, 1.0, 0.0])) > PITCH_TOLERANCE:
        raise RobotImportError(
            f"--{option}: joint {model.joint(j).name!r} is not a pitch joint: its axis at the standing pose is "
            f"({axis[0]:.3g}, {axis[1]:.3g}, {axis[2]:.3g}), not along the lateral y axis"
        )
    return float(np.sign(axis[1]))


def _urdf_velocity(path: Path, names: tuple[str, ...]) -> dict[str, float]:
    """``<limit velocity>`` of the named URDF joints (MuJoCo's URDF parser has no such field)."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        return {}
    if root.tag != "robot":
        return {}
    out = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if joint.get("name") in names and limit is not None and limit.get("velocity") is not None:
            out[joint.get("name", "")] = float(limit.get("velocity", "inf"))
    return out


def _range(model: Any, j: int, theta0: float, sign: float) -> tuple[float, float]:
    """The joint's range in the toolkit's coordinate (q = -a_y (θ - θ0)), rad; ±inf if unlimited."""
    if not model.jnt_limited[j]:
        return -math.inf, math.inf
    lo, hi = (float(v) - theta0 for v in model.jnt_range[j])
    a, b = -sign * lo, -sign * hi
    return min(a, b), max(a, b)


def import_robot(
    path: str | os.PathLike[str],
    *,
    ankle_joints: tuple[str, str],
    hip_joints: tuple[str, str],
    knee_joints: tuple[str, str] | None = None,
    knee_angle: float | None = 0.0,
    pose: str = "keyframe",
    foot_bodies: tuple[str, str] | None = None,
    sole: tuple[float, float, float] | None = None,
    l2: float | None = None,
    torque_limit: tuple[float, float] | None = None,
    velocity_limit: tuple[float, float] | None = None,
    dcm_period: float = 0.01,
    name: str | None = None,
    symmetry_tolerance: float = 1e-3,
    provenance: Provenance | None = None,
    hip_roll_joints: tuple[str, str] | None = None,
    ankle_roll_joints: tuple[str, str] | None = None,
    roll_velocity_limit: tuple[float, float] | None = None,
    hip_yaw_joints: tuple[str, str] | None = None,
) -> ImportedRobot:
    """The two-link equivalent of the humanoid in ``path`` (URDF or MJCF; see the module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        The robot's URDF or MJCF file.
    ankle_joints, hip_joints : (str, str), keyword-only
        Left and right pitch joints.
    knee_joints : (str, str), optional, keyword-only
        Left and right knee joints, held at ``knee_angle``.
    knee_angle : float or None, keyword-only
        rad; None keeps the pose's knee angle.  Without ``knee_joints`` the
        knees stay as posed.
    pose : str, keyword-only
        ``"keyframe"`` (the file's first keyframe, or zero if it has none),
        ``"zero"`` (every joint at its reference) or a keyframe's name.
    foot_bodies : (str, str), optional, keyword-only
        Bodies whose collision geometry is the sole (default: every collision
        geom below each ankle).
    sole : (toe, heel, sole_height), optional, keyword-only
        m, instead of the collision geometry.
    l2 : float, optional, keyword-only
        Hip to the top of the trunk, m (geometry only; default the highest
        trunk body origin, CoM or collision geom above the hip).
    torque_limit, velocity_limit : (ankle, hip), optional, keyword-only
        Lumped limits, overriding the file's (N·m summed over both legs; rad/s).
    dcm_period : float, keyword-only
        Joint control period, s.
    name : str, optional, keyword-only
        Default: the file's model name.
    symmetry_tolerance : float, keyword-only
        Largest left/right difference allowed, m for positions and kg for masses.
    provenance : Provenance, optional, keyword-only
        Repository, commit, licence to record (file, sha256 and date are filled in).
    hip_roll_joints, ankle_roll_joints : (str, str), optional, keyword-only
        Left and right roll joints, both or neither: with them the robot gets
        its frontal model (``RobotFile.frontal``; see
        :func:`biped_balance.mujoco.frontal_lumping.frontal_params`).
    roll_velocity_limit : (ankle, hip), optional, keyword-only
        Velocity limit of one roll joint, rad/s, overriding the file's (a URDF's; MJCF has none).
    hip_yaw_joints : (str, str), optional, keyword-only
        Left and right hip yaw hinges, recorded for the MuJoCo walk's steering
        (``JointNames.hip_yaw``; :func:`~biped_balance.mujoco.walk_robot.robot_walk`, which
        otherwise looks for them); the lumping does not use them.

    Returns
    -------
    ImportedRobot
        The robot file and the lumping's details.
    """
    source = Path(path)
    if (hip_roll_joints is None) != (ankle_roll_joints is None):
        raise RobotImportError("give --hip-roll-joints and --ankle-roll-joints together (or neither)")
    spec, warnings = load_spec(source)
    joints = _joint_names(ankle_joints, hip_joints, knee_joints, knee_angle, foot_bodies, pose)
    joints = dataclasses.replace(joints, hip_roll=hip_roll_joints, ankle_roll=ankle_roll_joints)
    sm = standing_model(spec, joints, name=source.name, warnings=warnings)
    if hip_yaw_joints is not None:
        named = {
            n
            for pair in (ankle_joints, hip_joints, knee_joints, hip_roll_joints, ankle_roll_joints)
            if pair
            for n in pair
        }
        joint_pair(load_mujoco(), sm.model, "hip-yaw-joints", hip_yaw_joints)  # hinges of the file
        if named & set(hip_yaw_joints):
            raise RobotImportError(
                f"--hip-yaw-joints: {', '.join(sorted(named & set(hip_yaw_joints)))} is named by another option"
            )
        joints = dataclasses.replace(joints, hip_yaw=hip_yaw_joints)
    g = _gravity(sm.model, source.name)
    signs, A, H = _pitch_joints(sm, symmetry_tolerance)
    parts = body_groups(sm, symmetry_tolerance)
    leg = _leg_line(sm, parts, A, H, l2)
    foot = _foot(sm.model, sm.data, parts.feet, A, parts.feet_sets, foot_bodies, sole, source.name)
    params = _two_link(sm, parts, leg, g, source.name)
    limits = _limits(load_mujoco(), sm.model, sm, signs, source, torque_limit, velocity_limit)
    offsets, com = _offsets(sm, parts, leg, g, A, foot)
    frontal = None
    if hip_roll_joints is not None and ankle_roll_joints is not None:
        roll_names = (*hip_roll_joints, *ankle_roll_joints)
        frontal, more = frontal_params(
            sm,
            hip_roll_joints,
            ankle_roll_joints,
            source=source,
            velocities=_urdf_velocity(source, roll_names),
            velocity_limit=roll_velocity_limit,
            g=g,
            tol=symmetry_tolerance,
        )
        sm = dataclasses.replace(sm, warnings=sm.warnings + more)
    robot = RobotFile(
        name=name or spec.modelname or source.stem,
        params=params,
        foot=foot,
        torque_limit=limits[0],
        velocity_limit=limits[1],
        joint_range=limits[2],
        dcm_period=dcm_period,
        armature=_armature(sm),
        offsets=offsets,
        joints=joints,
        source=_stamped(source, provenance),
        frontal=frontal,
    )
    return ImportedRobot(robot, parts.legs, parts.trunk, parts.feet, offsets.total_mass, com, A, sm.warnings)


def _joint_names(
    ankle: tuple[str, str],
    hip: tuple[str, str],
    knee: tuple[str, str] | None,
    knee_angle: float | None,
    foot_bodies: tuple[str, str] | None,
    pose: str,
) -> JointNames:
    """The joints and pose :func:`import_robot` was given (a knee angle only with knee joints)."""
    return JointNames(
        ankle=ankle,
        hip=hip,
        knee=knee,
        knee_angle=float(knee_angle) if (knee is not None and knee_angle is not None) else None,
        foot_body=foot_bodies,
        pose=pose,
    )


def _gravity(model: Any, name: str) -> float:
    """g, m/s², once the model is checked to have mass and gravity along -z."""
    if model.body_mass.sum() <= 0:
        raise RobotImportError(f"{name}: every body is massless")
    gravity = np.asarray(model.opt.gravity)
    if not (gravity[2] < 0 and np.allclose(gravity[:2], 0.0)):
        raise RobotImportError(f"{name}: gravity must point along -z (got {gravity.tolist()})")
    return float(-gravity[2])


def _pitch_joints(sm: StandingModel, tol: float) -> tuple[dict[str, tuple[float, float]], np.ndarray, np.ndarray]:
    """Axis signs (left, right) of the ankle and hip pitch joints, and the ankle and hip points A, H, m.

    A and H are the means of the left and right joint anchors, which must mirror each other.
    """
    model, data = sm.model, sm.data
    signs: dict[str, tuple[float, float]] = {}
    for kind, option in (("ankle", "ankle-joints"), ("hip", "hip-joints")):
        signs[kind] = tuple(_axis_sign(model, data, j, option) for j in sm.joints[kind])  # type: ignore[assignment]
    anchors = {k: [data.xanchor[j].copy() for j in sm.joints[k]] for k in ("ankle", "hip")}
    for k in ("ankle", "hip"):
        (lx, _, lz), (rx, _, rz) = anchors[k]
        check_symmetric(f"{k} anchor x (m)", lx, rx, tol)
        check_symmetric(f"{k} anchor z (m)", lz, rz, tol)
    A = 0.5 * (anchors["ankle"][0] + anchors["ankle"][1])
    H = 0.5 * (anchors["hip"][0] + anchors["hip"][1])
    return signs, A, H


@dataclass(frozen=True, eq=False)
class _LegLine:
    """The sagittal frame of the leg line A -> H: lengths and CoMs along it, CoM offsets normal to it.

    ``e`` is the unit vector from A to H (x, z); ``d1``, ``d2`` the leg and trunk CoM offsets forward of the line, m.
    """

    e: np.ndarray
    l1: float
    l2: float
    lc1: float
    lc2: float
    d1: float
    d2: float


def _leg_line(sm: StandingModel, parts: BodyGroups, A: np.ndarray, H: np.ndarray, l2: float | None) -> _LegLine:
    """Lengths and CoM positions along the leg line; ``l2`` (None) from the trunk's highest point over the hip."""
    axis = np.array([H[0] - A[0], H[2] - A[2]])
    l1 = float(np.hypot(*axis))
    e = axis / l1
    normal = np.array([e[1], -e[0]])  # forward of the leg line

    def along(p: np.ndarray, origin: np.ndarray) -> tuple[float, float]:
        d = np.array([p[0] - origin[0], p[2] - origin[2]])
        return float(d @ e), float(d @ normal)

    lc1, d1 = along(parts.legs.com, A)
    lc2, d2 = along(parts.trunk.com, H)
    if l2 is None:
        model, data, ids = sm.model, sm.data, parts.trunk_ids
        points = [data.xpos[b] for b in ids] + [data.xipos[b] for b in ids]
        for g in collision_geoms(model, ids):
            points.extend(geom_box(data, model, g))
        l2 = max(along(p, H)[0] for p in points)
        if not l2 > lc2:
            raise RobotImportError(f"cannot find the trunk's top above its CoM ({lc2:.4g} m over the hip): give --l2")
    return _LegLine(e=e, l1=l1, l2=float(l2), lc1=lc1, lc2=lc2, d1=d1, d2=d2)


def _joint_sums(sm: StandingModel, field: str) -> dict[str, float]:
    """``model.<field>`` (a per-dof array) summed over the left and right ankle, and hip, joints."""
    values = getattr(sm.model, field)
    return {k: float(sum(values[sm.model.jnt_dofadr[j]] for j in sm.joints[k])) for k in ("ankle", "hip")}


def _armature(sm: StandingModel) -> tuple[float, float]:
    """Lumped (ankle, hip) rotor inertia, kg·m²: both legs' armature in parallel."""
    a = _joint_sums(sm, "dof_armature")
    return a["ankle"], a["hip"]


def _two_link(sm: StandingModel, parts: BodyGroups, leg: _LegLine, g: float, name: str) -> TwoLinkParams:
    """The two-link parameters of the lumped groups, with both legs' joint friction and damping."""
    coulomb, viscous = _joint_sums(sm, "dof_frictionloss"), _joint_sums(sm, "dof_damping")
    try:
        return TwoLinkParams(
            m1=parts.legs.mass,
            m2=parts.trunk.mass,
            l1=leg.l1,
            l2=leg.l2,
            lc1=leg.lc1,
            lc2=leg.lc2,
            J1=parts.legs.J,
            J2=parts.trunk.J,
            c1=coulomb["ankle"],
            c2=coulomb["hip"],
            v1=viscous["ankle"],
            v2=viscous["hip"],
            g=g,
        )
    except ParameterError as exc:
        raise RobotImportError(f"{name}: the two-link equivalent is not valid: {exc}") from None


def _offsets(
    sm: StandingModel, parts: BodyGroups, leg: _LegLine, g: float, A: np.ndarray, foot: Foot
) -> tuple[Offsets, np.ndarray]:
    """What the two-link model leaves out (CoM offsets, leg tilt, their gravity torque), and the whole-body CoM."""
    legs, trunk, feet = parts.legs, parts.trunk, parts.feet
    total = float(sm.model.body_mass[1:].sum())
    com = (legs.mass * legs.com + trunk.mass * trunk.com + feet.mass * feet.com) / total
    offsets = Offsets(
        leg_com_forward=leg.d1,
        trunk_com_forward=leg.d2,
        com_lateral=float(com[1] - A[1]),
        leg_tilt=float(math.atan2(leg.e[0], leg.e[1])),
        gravity_torque=float(g * (legs.mass * leg.d1 + trunk.mass * leg.d2)),
        total_mass=total,
        com_height=float(com[2] - (A[2] - foot.sole_height)),
    )
    return offsets, com


def _stamped(source: Path, provenance: Provenance | None) -> Provenance:
    """``provenance`` with the file's name (if not given), sha256 and today's date (if not given)."""
    prov = provenance or Provenance("", "", "")
    return Provenance(
        file=prov.file or source.name,
        sha256=hashlib.sha256(source.read_bytes()).hexdigest(),
        date=prov.date or _dt.date.today().isoformat(),
        repository=prov.repository,
        commit=prov.commit,
        licence=prov.licence,
        url=prov.url,
        notes=prov.notes,
    )


def _foot(
    model: Any,
    data: Any,
    feet: LumpedGroup,
    A: np.ndarray,
    feet_sets: list[set[int]],
    foot_bodies: tuple[str, str] | None,
    sole: tuple[float, float, float] | None,
    name: str,
) -> Foot:
    """The sagittal foot: sole extent from the collision geometry (or ``sole``), mass and CoM of both feet."""
    mujoco = load_mujoco()
    per_side = []
    for i, side in enumerate(("left", "right")):
        bodies = feet_sets[i]
        if foot_bodies is not None:
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, foot_bodies[i])
            if b < 0:
                raise RobotImportError(f"--foot-body: no body named {foot_bodies[i]!r}")
            if b not in feet_sets[i]:
                raise RobotImportError(f"--foot-body: {foot_bodies[i]!r} is not below the {side} ankle joint")
            bodies = {b}
        geoms = collision_geoms(model, bodies)
        if geoms:
            per_side.append(np.vstack([geom_box(data, model, g) for g in geoms]))
    if len(per_side) < 2 and sole is None:
        raise RobotImportError(
            f"{name}: the feet have no collision geometry (meshes dropped?): give --toe, --heel and --sole"
        )
    width = float(per_side[0][:, 1].max() - per_side[0][:, 1].min()) if per_side else 0.0
    if sole is not None:
        toe, heel, height = sole
    else:
        corners = np.vstack(per_side)
        ankle_x = A[0]
        toe = float(corners[:, 0].max() - ankle_x)
        heel = float(ankle_x - corners[:, 0].min())
        height = float(A[2] - corners[:, 2].min())
    if width <= 0:
        width = 0.5 * (toe + heel)  # drawing only
    try:
        return Foot(
            toe=toe,
            heel=heel,
            sole_height=height,
            width=width,
            mass=feet.mass,
            com_x=float(feet.com[0] - A[0]),
            com_z=float(feet.com[2] - A[2]),
        )
    except ParameterError as exc:
        raise RobotImportError(f"{name}: the sole is not around the ankle: {exc}") from None


def _limits(
    mujoco: Any,
    model: Any,
    sm: StandingModel,
    signs: dict[str, tuple[float, float]],
    source: Path,
    torque_limit: tuple[float, float] | None,
    velocity_limit: tuple[float, float] | None,
) -> tuple[tuple[float, float], tuple[float, float], tuple[tuple[float, float], tuple[float, float]] | None]:
    kinds = ("ankle", "hip")
    if torque_limit is None:
        efforts = []
        for k in kinds:
            values = [joint_effort(mujoco, model, j) for j in sm.joints[k]]
            if any(math.isnan(v) for v in values):
                raise RobotImportError(
                    f"{source.name}: no effort limit for the {k} joints (actuatorfrcrange, actuator forcerange or "
                    "motor ctrlrange): give --torque-limit ANKLE,HIP"
                )
            efforts.append(float(sum(values)))
        torque_limit = (efforts[0], efforts[1])
    if velocity_limit is None:
        names = tuple(model.joint(j).name for k in kinds for j in sm.joints[k])
        found = _urdf_velocity(source, names)
        vel = []
        for k in kinds:
            values = [found.get(model.joint(j).name, math.inf) for j in sm.joints[k]]
            vel.append(min(values) if all(v > 0 for v in values) else math.inf)
        velocity_limit = (vel[0], vel[1])
    ranges = []
    for k in kinds:
        lo, hi = -math.inf, math.inf
        for j, s in zip(sm.joints[k], signs[k], strict=True):
            a, b = _range(model, j, float(sm.qpos[model.jnt_qposadr[j]]), s)
            lo, hi = max(lo, a), min(hi, b)
        if not lo < 0 < hi:
            raise RobotImportError(
                f"the standing pose puts the {k} joints outside their range (q from {lo:.4g} to {hi:.4g} rad)"
            )
        ranges.append((lo, hi))
    finite = all(math.isfinite(v) for r in ranges for v in r)
    return torque_limit, velocity_limit, ((ranges[0], ranges[1]) if finite else None)

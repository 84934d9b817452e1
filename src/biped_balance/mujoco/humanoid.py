"""A humanoid's MuJoCo model: the file loaded, the model posed standing, and its body tree read.

:func:`load_spec` parses a URDF or MJCF file with MuJoCo's own parser
(``mujoco.MjSpec.from_file``), dropping mesh geoms whose files are absent;
:func:`standing_model` compiles it and poses it (keyframe or zero pose, knees
at a given angle).  The queries below (a body's subtree, collision geoms and
their boxes, a joint's torque limit) are shared by the importer
(:mod:`biped_balance.mujoco.importer`) and the multi-body simulation
(:mod:`biped_balance.mujoco.robot`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biped_balance.io.robot_file import JointNames
from biped_balance.model.params import ParameterError
from biped_balance.mujoco.engine import load_mujoco

__all__ = [
    "YAW_AXIS_TOLERANCE",
    "RobotImportError",
    "StandingModel",
    "collision_geoms",
    "geom_box",
    "hip_yaw_joints",
    "joint_effort",
    "joint_pair",
    "load_spec",
    "standing_model",
    "subtree",
]


class RobotImportError(ParameterError):
    """The file cannot be read or the options do not fit it (one line, names the problem)."""


@dataclass(frozen=True, eq=False)
class StandingModel:
    """A compiled model posed standing, with the addresses the importer and the simulation use.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        ``data`` holds the standing pose's kinematics.
    qpos : ndarray (nq,)
        The standing pose.
    joints : dict
        ``"ankle"``, ``"hip"``, ``"knee"`` (if any) -> (left id, right id) of the joints.
    warnings : tuple of str
    """

    model: Any
    data: Any
    qpos: np.ndarray
    joints: dict[str, tuple[int, int]]
    warnings: tuple[str, ...]


def _mesh_path(spec: Any, source: Path, mesh: Any) -> Path:
    base = source.parent / (spec.meshdir or "")
    return Path(mesh.file) if os.path.isabs(mesh.file) else base / mesh.file


def load_spec(path: str | os.PathLike[str]) -> tuple[Any, tuple[str, ...]]:
    """Parse ``path`` (URDF or MJCF) into a ``mujoco.MjSpec`` ready to compile, and the warnings.

    Mesh geoms whose files are absent (and the mesh and texture assets
    themselves) are removed; static bodies are not fused (their names stay).
    Raises :class:`RobotImportError` for an unreadable file or one without
    inertial elements.

    Parameters
    ----------
    path : str or os.PathLike
        URDF or MJCF file.

    Returns
    -------
    spec : mujoco.MjSpec
        The parsed model.
    warnings : tuple of str
        What was dropped.
    """
    mujoco = load_mujoco()
    source = Path(path)
    if not source.is_file():  # '' is Path('.'): name what was given, and a folder as a folder
        what = "is a folder" if str(path) and source.is_dir() else "does not exist"
        raise RobotImportError(f"robot file {str(path)!r} {what}; give a URDF or MJCF file")
    try:
        spec = mujoco.MjSpec.from_file(str(source))
    except Exception as exc:  # MuJoCo raises ValueError with a multi-line message
        raise RobotImportError(f"cannot parse {source.name}: {_first_line(exc)}") from None
    warnings: list[str] = []
    missing = {m.name for m in spec.meshes if not _mesh_path(spec, source, m).is_file()}
    if missing:
        dropped = [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH and g.meshname in missing]
        for g in dropped:
            spec.delete(g)
        for m in [m for m in spec.meshes if m.name in missing]:
            spec.delete(m)
        warnings.append(f"{len(missing)} mesh files absent: {len(dropped)} mesh geoms dropped")
        spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    textures = [t for t in spec.textures if t.file and not (source.parent / (spec.texturedir or "") / t.file).is_file()]
    if textures:
        names = {t.name for t in textures}
        for mat in spec.materials:
            mat.textures = ["" if t in names else t for t in mat.textures]
        for t in textures:
            spec.delete(t)
        warnings.append(f"{len(textures)} texture files absent: dropped")
    if not any(b.explicitinertial for b in spec.bodies):
        raise RobotImportError(f"{source.name} has no inertial elements: the mass properties cannot be known")
    spec.compiler.fusestatic = False
    return spec, tuple(warnings)


def _first_line(exc: Exception) -> str:
    text = str(exc).strip().replace("Error: ", "", 1)
    return " ".join(text.split("\n")[:2])


def _compile(spec: Any, name: str) -> Any:
    try:
        return spec.compile()
    except Exception as exc:
        raise RobotImportError(f"cannot compile {name}: {_first_line(exc)}") from None


def joint_pair(mujoco: Any, model: Any, option: str, names: tuple[str, str]) -> tuple[int, int]:
    """Ids of the (left, right) hinge joints ``names``; :class:`RobotImportError` names ``--option``.

    Parameters
    ----------
    mujoco : module
        The ``mujoco`` package.
    model : mujoco.MjModel
        The compiled model.
    option : str
        The option that gave the names, without ``--`` (``"ankle-joints"``, ``"hip-roll-joints"``, ...).
    names : (str, str)
        Left and right joint names.

    Returns
    -------
    (int, int)
        The joint ids.
    """
    ids = []
    for n in names:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
        if j < 0:
            hinges = [
                model.joint(i).name for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE
            ]
            kind = next((w for w in ("roll", "yaw") if w in option), "pitch")
            words = (kind, option.split("-")[0])
            near = [h for h in hinges if any(w in h.lower() for w in words)][:8]
            raise RobotImportError(
                f"--{option}: no joint named {n!r}; hinge joints include {', '.join(near or hinges[:8])}"
            )
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            raise RobotImportError(f"--{option}: joint {n!r} is not a hinge (revolute) joint")
        ids.append(int(j))
    if ids[0] == ids[1]:
        raise RobotImportError(f"--{option}: give the left and the right joint, not {names[0]!r} twice")
    return ids[0], ids[1]


def _pose(mujoco: Any, model: Any, pose: str) -> np.ndarray:
    if pose == "zero":
        return model.qpos0.copy()
    if model.nkey == 0:
        if pose == "keyframe":
            return model.qpos0.copy()
        raise RobotImportError(f"--pose {pose!r}: the file has no keyframes (use 'zero' or 'keyframe')")
    if pose == "keyframe":
        return model.key_qpos[0].copy()
    k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, pose)
    if k < 0:
        names = [model.key(i).name for i in range(model.nkey)]
        raise RobotImportError(f"--pose: no keyframe {pose!r}; choose zero, keyframe or one of {', '.join(names)}")
    return model.key_qpos[k].copy()


def standing_model(spec: Any, joints: JointNames, *, name: str, warnings: tuple[str, ...] = ()) -> StandingModel:
    """Compile ``spec`` and pose it standing: ``joints.pose``, knees at ``joints.knee_angle`` (None: as posed).

    Parameters
    ----------
    spec : mujoco.MjSpec
        From :func:`load_spec`.
    joints : JointNames
        Ankle, hip and knee joint names, the pose and the knee angle.
    name : str, keyword-only
        Name in error messages.
    warnings : tuple of str, keyword-only
        Warnings so far, kept in the result.

    Returns
    -------
    StandingModel
        The compiled, posed model, its data and the joint ids.

    Raises
    ------
    RobotImportError
        A joint not found, shared or out of place, or a pose that does not exist.
    """
    mujoco = load_mujoco()
    model = _compile(spec, name)
    ids = {"ankle": joint_pair(mujoco, model, "ankle-joints", joints.ankle)}
    ids["hip"] = joint_pair(mujoco, model, "hip-joints", joints.hip)
    if joints.knee is not None:
        ids["knee"] = joint_pair(mujoco, model, "knee-joints", joints.knee)
    used = [j for pair in ids.values() for j in pair]
    if len(set(used)) != len(used):
        raise RobotImportError("--ankle-joints, --hip-joints and --knee-joints must name different joints")
    qpos = _pose(mujoco, model, joints.pose)
    if joints.knee_angle is not None:
        if joints.knee is None:
            raise RobotImportError("--knee-angle needs --knee-joints")
        for j in ids["knee"]:
            qpos[model.jnt_qposadr[j]] = joints.knee_angle
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return StandingModel(model=model, data=data, qpos=qpos, joints=ids, warnings=warnings)


YAW_AXIS_TOLERANCE = math.radians(20.0)
"""A hinge counts as a hip yaw joint (:func:`hip_yaw_joints`) when its axis is within this of vertical, rad."""


def hip_yaw_joints(mujoco: Any, model: Any, data: Any, joints: JointNames) -> tuple[str, str] | None:
    """Each leg's hip yaw hinge: the robot file's (``joints.hip_yaw``, checked), else one found in the model.

    Found: per leg, the hinges on the bodies above its knee (its ankle without knee joints) up to
    the root, except those above both legs (a waist) and the joints ``joints`` names, whose axis is
    within :data:`YAW_AXIS_TOLERANCE` of vertical at the posed state ``data``; exactly one per leg,
    else none (name them: ``robot import --hip-yaw-joints``).

    Parameters
    ----------
    mujoco : module
        The ``mujoco`` package.
    model : mujoco.MjModel
        The source file's compiled model (every joint).
    data : mujoco.MjData
        Its kinematics at the standing pose.
    joints : JointNames
        The robot file's joints.

    Returns
    -------
    (str, str) or None
        Left, right joint names; None: not recorded and not found.

    Raises
    ------
    RobotImportError
        One line: a recorded joint the model lacks or that is not a hinge (``--hip-yaw-joints``).
    """
    if joints.hip_yaw is not None:
        ids = joint_pair(mujoco, model, "hip-yaw-joints", joints.hip_yaw)
        return model.joint(ids[0]).name, model.joint(ids[1]).name
    named = {
        n for pair in (joints.ankle, joints.hip, joints.knee, joints.hip_roll, joints.ankle_roll) if pair for n in pair
    }
    lower = joints.knee if joints.knee is not None else joints.ankle
    chains = []
    for name in lower:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            return None
        chain, b = [], int(model.body_parentid[int(model.jnt_bodyid[j])])
        while b > 0:
            chain.append(b)
            b = int(model.body_parentid[b])
        chains.append(chain)
    shared = set(chains[0]) & set(chains[1])
    found = []
    for chain in chains:
        hits = [
            model.joint(i).name
            for i in range(model.njnt)
            if int(model.jnt_bodyid[i]) in set(chain) - shared
            and model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE
            and model.joint(i).name not in named
            and abs(float(data.xaxis[i][2])) >= math.cos(YAW_AXIS_TOLERANCE)
        ]
        if len(hits) != 1:
            return None
        found.append(hits[0])
    return found[0], found[1]


def subtree(model: Any, root: int) -> set[int]:
    """The body ``root`` and every body below it (ids).

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled model.
    root : int
        Body id.

    Returns
    -------
    set of int
        Body ids.
    """
    out = {root}
    for b in range(root + 1, model.nbody):  # MuJoCo numbers a child after its parent
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out


def collision_geoms(model: Any, bodies: set[int]) -> list[int]:
    """Ids of the geoms of ``bodies`` that take part in contacts.

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled model.
    bodies : set of int
        Body ids.

    Returns
    -------
    list of int
        Geom ids.
    """
    return [
        g
        for g in range(model.ngeom)
        if int(model.geom_bodyid[g]) in bodies and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]


def geom_box(data: Any, model: Any, g: int) -> np.ndarray:
    """World corners (8, 3) of a geom's bounding box.

    Parameters
    ----------
    data : mujoco.MjData
        Posed data (kinematics current).
    model : mujoco.MjModel
        The compiled model.
    g : int
        Geom id.

    Returns
    -------
    ndarray, shape (8, 3)
        Corners in the world frame, m.
    """
    centre, half = model.geom_aabb[g][:3], model.geom_aabb[g][3:]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    local = centre + signs * half
    return data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T


def joint_effort(mujoco: Any, model: Any, j: int) -> float:
    """The joint's torque limit, N·m: its actuatorfrcrange, or its actuators' force or control range.

    Parameters
    ----------
    mujoco : module
        The ``mujoco`` package.
    model : mujoco.MjModel
        The compiled model.
    j : int
        Joint id.

    Returns
    -------
    float
        The limit, N·m (NaN if the file gives none).
    """
    limits = []
    if model.jnt_actfrclimited[j]:
        limits.append(float(np.max(np.abs(model.jnt_actfrcrange[j]))))
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_trnid[a, 0] != j:
            continue
        gear = abs(float(model.actuator_gear[a, 0]))
        if model.actuator_forcelimited[a]:
            limits.append(gear * float(np.max(np.abs(model.actuator_forcerange[a]))))
        elif (
            model.actuator_ctrllimited[a]
            and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
            and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
        ):  # a motor: force = gain * ctrl
            limits.append(
                gear * abs(float(model.actuator_gainprm[a, 0])) * float(np.max(np.abs(model.actuator_ctrlrange[a])))
            )
    return min(limits) if limits else math.nan

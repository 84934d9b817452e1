"""The walking model and its differential IK: :func:`walk_model`, :class:`DifferentialIK`.

Damped least squares on MuJoCo's own Jacobians of a kinematic copy of the model (see
:mod:`biped_balance.mujoco.walk` for why not ``mink``); every public name here is importable
from :mod:`biped_balance.mujoco.walk` too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from biped_balance.model.dynamics import FloatArray
from biped_balance.mujoco.engine import load_mujoco
from biped_balance.mujoco.nao import nao_model
from biped_balance.mujoco.walk_robot import NAO_WALK, WalkRobot

__all__ = ["HIP_YAW", "LEGS", "WALK_SERVO", "DifferentialIK", "ankle_point", "walk_model"]

WALK_SERVO = NAO_WALK.servo
"""Leg position servos of the walking model: stiffness N·m/rad, damping N·m·s/rad (our choice: 100, 0.5)."""
LEGS = NAO_WALK.legs
"""NAO's ten leg hinges, in the IK's order."""
HIP_YAW = ("l_hip_yaw_pitch", "r_hip_yaw_pitch")
"""NAO's HipYawPitch hinges (one degree of freedom: the right one follows the left), after :data:`LEGS`."""


def walk_model(*, servo: tuple[float, float] = WALK_SERVO, mu: float = 0.7, hip_yaw: bool = False) -> Any:
    """The walking model: NAO, every leg hinge a position servo (``nao_model(roll=True, servo=..., hip_yaw=...)``).

    Parameters
    ----------
    servo : (float, float), keyword-only
        Servo stiffness N·m/rad and damping N·m·s/rad.
    mu : float, keyword-only
        Sole-floor friction.
    hip_yaw : bool, keyword-only
        NAO's HipYawPitch free (both legs' hinges coupled, one servo:
        :func:`~biped_balance.mujoco.nao.nao_mjcf`), for walks that steer the feet's yaw
        (:attr:`~biped_balance.mujoco.walk_spec.WalkSpec.steered`); False: welded (the model of straight walks).

    Returns
    -------
    mujoco.MjModel
        The compiled model (physics step 1 ms).
    """
    return nao_model(roll=True, servo=servo, mu=mu, **({"hip_yaw": True} if hip_yaw else {}))


@dataclass
class DifferentialIK:
    """Damped least-squares differential IK of the CoM, both feet and the torso on a kinematic copy of ``model``.

    Each iteration stacks the task errors ``e`` (CoM 3, each foot 3 + 3, torso
    orientation 3) and their Jacobians ``J`` (rows weighted by ``weights``)
    and moves ``q`` by ``dq = (J' W J + damping I)^-1 J' W e`` (integrated on
    the free joint by ``mj_integratePos``); the leg joints are then clipped
    to their ranges.  The feet's orientation error is the world-frame
    rotation vector ``0.5 sum_i r_i x t_i`` of the frame axes (small errors).
    On a model with HipYawPitch (:data:`HIP_YAW`) the two hinges share one
    column: ``dq`` is ``T dz`` with ``T`` adding the left hinge's step to the
    right one (NAO's one motor), and the right hinge is set to the left one's
    angle after each step; the feet's yaw targets then steer the legs.  Another
    robot's hip yaw hinges (``robot.hip_yaw`` in the model, ``robot.yaw_coupled``
    False) are two more columns, one per leg, uncoupled.

    Attributes
    ----------
    model : mujoco.MjModel
        The walking model (:func:`walk_model`).
    weights : (float, float, float)
        Row weights of the CoM, the feet and the torso orientation.
    damping : float
        Levenberg-Marquardt damping, in the units of ``J' W J``.
    iterations : int
        Iterations per :meth:`solve`.
    robot : WalkRobot
        The robot's leg joints, feet, torso and their standing orientations (default NAO's,
        :data:`~biped_balance.mujoco.walk_robot.NAO_WALK`); a foot's task point is its
        ``robot.ankle`` (the body's origin for NAO), its orientation target the heading's
        rotation times the standing orientation ``robot.foot_quat`` (the torso's likewise);
        joints without a range are not clipped.
    """

    model: Any
    weights: tuple[float, float, float] = (1.0, 1.0, 0.1)
    damping: float = 1e-6
    iterations: int = 3
    robot: WalkRobot = NAO_WALK
    data: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        mujoco = load_mujoco()
        self.mujoco = mujoco
        self.data = mujoco.MjData(self.model)
        m = self.model
        robot = self.robot
        self.torso = int(m.body(robot.torso).id)
        self.feet = [int(m.body(name).id) for name in robot.feet]
        yaw = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in robot.hip_yaw or ()]
        self.hip_yaw = bool(yaw) and all(j >= 0 for j in yaw)
        self.joints = [int(m.joint(j).id) for j in robot.legs] + ([int(j) for j in yaw] if self.hip_yaw else [])
        self.qadr = np.array([m.jnt_qposadr[j] for j in self.joints])
        self.ranges = m.jnt_range[self.joints]
        unlimited = ~np.asarray(m.jnt_limited[self.joints], dtype=bool)
        if unlimited.any():  # no range: no clip
            self.ranges[unlimited] = (-math.inf, math.inf)
        self._ankles = None if robot.ankle is None else [np.asarray(a, dtype=float) for a in robot.ankle]
        self._standing: list[FloatArray | None] = [None, None, None]
        if robot.foot_quat is not None:
            self._standing[:2] = [_quat_matrix(q) for q in robot.foot_quat]
        if robot.torso_quat is not None:
            self._standing[2] = _quat_matrix(robot.torso_quat)
        self._jp = np.zeros((3, m.nv))
        self._jr = np.zeros((3, m.nv))
        self._coupling: FloatArray | None = None
        if self.hip_yaw and robot.yaw_coupled:
            left, right = (int(m.jnt_dofadr[j]) for j in yaw)
            T = np.delete(np.eye(m.nv), right, axis=1)
            T[right, left - (left > right)] = 1.0
            self._coupling = T
            self._yaw_qadr = (int(m.jnt_qposadr[yaw[0]]), int(m.jnt_qposadr[yaw[1]]))

    def com(self) -> FloatArray:
        """The copy's whole-body CoM, m (after :meth:`solve` or :meth:`set`)."""
        return np.array(self.data.subtree_com[self.torso])

    def set(self, qpos: FloatArray) -> None:
        """Put the copy at ``qpos`` (its kinematics and CoM updated).

        Parameters
        ----------
        qpos : ndarray, shape (nq,)
            Free joint (position m, quaternion) then the hinges, rad.

        Returns
        -------
        None
        """
        self.data.qpos[:] = qpos
        self.mujoco.mj_kinematics(self.model, self.data)
        self.mujoco.mj_comPos(self.model, self.data)

    def joint_angles(self) -> FloatArray:
        """The ten leg angles of the copy, rad, in the order of ``robot.legs`` (then ``robot.hip_yaw``'s if free)."""
        return np.array(self.data.qpos[self.qadr])

    def solve(self, com: FloatArray, feet: FloatArray, yaw: FloatArray | None = None) -> float:
        """Move the copy towards the targets; returns the largest remaining task error (m or rad).

        Parameters
        ----------
        com : ndarray, shape (3,)
            CoM target, m.
        feet : ndarray, shape (2, 3)
            Left, right ankle (foot body origin) targets, m; soles flat.
        yaw : ndarray, shape (2,), optional
            Left, right foot headings, rad; the torso's target heading is their mean.
            None: every heading 0 (+x).

        Returns
        -------
        float
            Largest absolute task error after the last iteration.
        """
        mujoco, m, d = self.mujoco, self.model, self.data
        wc, wf, wt = self.weights
        frames: list[FloatArray | None] = [None, None, None]
        if yaw is not None:
            frames = [_yaw_frame(float(yaw[0])), _yaw_frame(float(yaw[1])), _yaw_frame(0.5 * float(yaw[0] + yaw[1]))]
        for k, standing in enumerate(self._standing):
            if standing is not None:
                turned = frames[k]
                frames[k] = standing if turned is None else turned @ standing
        error = math.inf
        for _ in range(self.iterations + 1):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            rows, errs, w = [], [], []
            mujoco.mj_jacSubtreeCom(m, d, self._jp, self.torso)
            rows.append(self._jp.copy())
            errs.append(com - d.subtree_com[self.torso])
            w += [wc] * 3
            for k, body in enumerate(self.feet):
                if self._ankles is None:
                    mujoco.mj_jacBody(m, d, self._jp, self._jr, body)
                    point = d.xpos[body]
                else:
                    point = ankle_point(d, body, self._ankles[k])
                    mujoco.mj_jac(m, d, self._jp, self._jr, point, body)
                rows += [self._jp.copy(), self._jr.copy()]
                errs += [feet[k] - point, _rotation_error(d.xmat[body], frames[k])]
                w += [wf] * 6
            mujoco.mj_jacBody(m, d, self._jp, self._jr, self.torso)
            rows.append(self._jr.copy())
            errs.append(_rotation_error(d.xmat[self.torso], frames[2]))
            w += [wt] * 3
            e = np.concatenate(errs)
            error = float(np.abs(e).max())
            if _ == self.iterations:
                break
            J = np.vstack(rows)
            W = np.asarray(w)
            if self._coupling is None:
                H = J.T @ (W[:, None] * J) + self.damping * np.eye(m.nv)
                dq = np.linalg.solve(H, J.T @ (W * e))
            else:  # one column for both HipYawPitch hinges
                T = self._coupling
                Jz = J @ T
                H = Jz.T @ (W[:, None] * Jz) + self.damping * np.eye(T.shape[1])
                dq = T @ np.linalg.solve(H, Jz.T @ (W * e))
            mujoco.mj_integratePos(m, d.qpos, dq, 1.0)
            d.qpos[self.qadr] = np.clip(d.qpos[self.qadr], self.ranges[:, 0], self.ranges[:, 1])
            if self._coupling is not None:
                d.qpos[self._yaw_qadr[1]] = d.qpos[self._yaw_qadr[0]]
        return error


def ankle_point(data: Any, body: int, offset: FloatArray | None) -> FloatArray:
    """A foot's tracked point in the world: the body's origin plus its frame times ``offset``, m.

    Parameters
    ----------
    data : mujoco.MjData
        Kinematics current.
    body : int
        The foot body.
    offset : ndarray, shape (3,), or None
        The point in the body's frame, m (``WalkRobot.ankle``);
        None: the origin.

    Returns
    -------
    ndarray, shape (3,)
        World position, m.
    """
    if offset is None:
        return np.array(data.xpos[body])
    return np.asarray(data.xpos[body] + data.xmat[body].reshape(3, 3) @ offset)


def _quat_matrix(quat: tuple[float, ...]) -> FloatArray:
    """The rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rotation_error(xmat: FloatArray, target: FloatArray | None = None) -> FloatArray:
    """Rotation vector (world, small angles) from the frame ``xmat`` to ``target`` (default the identity)."""
    R = np.asarray(xmat).reshape(3, 3)
    goal = np.eye(3) if target is None else target
    return np.asarray(0.5 * np.cross(R.T, goal.T).sum(axis=0))


def _yaw_frame(yaw: float) -> FloatArray:
    """The rotation about z by ``yaw``, rad."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

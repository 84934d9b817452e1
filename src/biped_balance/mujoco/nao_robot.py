"""The NAO multi-body model as a robot: its joint and body addresses, what its sensors read, how its motors act.

:class:`NaoRobot` holds the addresses of a compiled
:func:`~biped_balance.mujoco.nao.nao_model`; its lumped state is read as the
robot would (torso IMU down the encoders, or the foot up them), its lumped
torques are split over the four pitch motors, and it places the model at a
lumped state with both soles flat and finds where a push acts.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from biped_balance.model.dynamics import FloatArray
from biped_balance.model.nao import THIGH, TIBIA
from biped_balance.mujoco.engine import keep_foot, quat_pitch

__all__ = ["NaoRobot"]


class NaoRobot:
    """Addresses into a compiled NAO model, its sensing and its actuation (see :func:`run_nao`)."""

    def __init__(self, mujoco: Any, model: Any) -> None:
        self.mujoco, self.model = mujoco, model
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
        self.has_knee = "l_knee_pitch" in names

        def adr(name: str) -> tuple[int, int]:
            if name not in names:
                return -1, -1
            j = model.joint(name).id
            return int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])

        self.joint = {f"{s}_{j}": adr(f"{s}_{j}_pitch") for s in "lr" for j in ("hip", "knee", "ankle")}
        self.act = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a): a for a in range(model.nu)}
        self.torso = model.body("torso").id
        self.thigh = [model.body(f"{s}_thigh").id for s in "lr"]
        self.tibia = [model.body(f"{s}_tibia").id for s in "lr"]
        self.feet = [model.body(f"{s}_foot").id for s in "lr"]
        self.soles = {model.geom(f"{s}_sole").id for s in "lr"}

    def angle(self, data: Any, name: str) -> tuple[float, float]:
        """Position (rad) and rate (rad/s) of joint ``name`` (e.g. ``l_knee``); zeros if welded.

        Parameters
        ----------
        data : mujoco.MjData
            The model's data.
        name : str
            Joint key, e.g. ``"l_knee"``.

        Returns
        -------
        tuple of float
            Position, rad, and rate, rad/s.
        """
        qa, va = self.joint[name]
        return (float(data.qpos[qa]), float(data.qvel[va])) if qa >= 0 else (0.0, 0.0)

    def sense(self, data: Any, route: str = "imu") -> FloatArray:
        """Lumped [q1, q2, dq1, dq2] as the robot measures them (mean of both legs).

        ``route="imu"``: torso attitude and gyro (NAO's IMU is in the torso)
        down the HipPitch and KneePitch encoders; ``"foot"``: foot attitude up
        the AnklePitch and KneePitch encoders (the foot's kinematics must be
        current).  Both give the leg line (ankle to hip) from the vertical
        and the torso relative to it.

        Parameters
        ----------
        data : mujoco.MjData
            The model's data.
        route : {"imu", "foot"}
            Which sensors.

        Returns
        -------
        ndarray, shape (4,)
            Lumped [q1, q2, dq1, dq2], rad and rad/s.
        """
        imu = quat_pitch(data.qpos[3:7])  # the root's own attitude, not last step's kinematics
        imu_rate = float(data.qvel[4])  # free-joint angular velocity, torso frame, about y
        out = np.zeros(4)
        for i, s in enumerate("lr"):
            (h, dh), (k, dk), (a, da) = (self.angle(data, f"{s}_{j}") for j in ("hip", "knee", "ankle"))
            if route == "imu":
                torso, rate = imu, imu_rate
            else:
                vel = np.zeros(6)
                self.mujoco.mj_objectVelocity(self.model, data, self.mujoco.mjtObj.mjOBJ_BODY, self.feet[i], vel, 0)
                torso, rate = quat_pitch(data.xquat[self.feet[i]]) - a - k - h, float(vel[1]) - da - dk - dh
            thigh, tibia = torso + h, torso + h + k
            dthigh, dtibia = rate + dh, rate + dh + dk
            # the leg line from the ankle to the hip, through the knee
            dx = TIBIA * math.sin(tibia) + THIGH * math.sin(thigh)
            dz = TIBIA * math.cos(tibia) + THIGH * math.cos(thigh)
            vx = TIBIA * math.cos(tibia) * dtibia + THIGH * math.cos(thigh) * dthigh
            vz = -TIBIA * math.sin(tibia) * dtibia - THIGH * math.sin(thigh) * dthigh
            q1 = math.atan2(dx, dz)
            dq1 = (vx * dz - vz * dx) / (dx * dx + dz * dz)
            out += 0.5 * np.array([q1, torso - q1, dq1, rate - dq1])
        return out

    def apply(self, data: Any, u: FloatArray) -> None:
        """Lumped torques [ankle, hip] to the four motors: half each, q = -pitch.

        Parameters
        ----------
        data : mujoco.MjData
            The model's data (its ``ctrl`` is set).
        u : ndarray, shape (2,)
            Lumped torques [ankle, hip], N·m.
        """
        for s in "lr":
            data.ctrl[self.act[f"{s}_ankle_pitch"]] = -0.5 * u[0]
            data.ctrl[self.act[f"{s}_hip_pitch"]] = -0.5 * u[1]

    def motor_torques(self, data: Any) -> FloatArray:
        """Pitch actuator torques (N·m), shape (6,): l/r hip, l/r ankle, l/r knee (0 where absent).

        Parameters
        ----------
        data : mujoco.MjData
            The model's data after a step.

        Returns
        -------
        ndarray, shape (6,)
            Actuator torques, N·m.
        """
        names = [f"{s}_{j}_pitch" for j in ("hip", "ankle", "knee") for s in "lr"]
        return np.array([float(data.actuator_force[self.act[n]]) if n in self.act else 0.0 for n in names])

    def place(self, data: Any, x0: FloatArray) -> None:
        """Pose the robot at the lumped state ``x0`` with both soles flat at their standing place.

        Parameters
        ----------
        data : mujoco.MjData
            The model's data; posed in place.
        x0 : ndarray, shape (4,)
            Lumped state, rad and rad/s.
        """
        mujoco, model = self.mujoco, self.model
        mujoco.mj_resetData(model, data)
        for s in "lr":
            for j, q, dq in (("ankle", -x0[0], -x0[2]), ("hip", -x0[1], -x0[3])):
                qa, va = self.joint[f"{s}_{j}"]
                data.qpos[qa], data.qvel[va] = q, dq
        mujoco.mj_kinematics(model, data)
        foot0 = data.xpos[self.feet[0]].copy()
        pitch = x0[0] + x0[1]  # the torso pitch that keeps the feet flat
        data.qpos[3:7] = (math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0)
        data.qvel[3:6] = (0.0, x0[2] + x0[3], 0.0)
        keep_foot(model, data, self.feet[0], foot0)

    def push_targets(self, data: Any, height: float) -> list[tuple[int, FloatArray, float]]:
        """(body, world point, share) of a push ``height`` above the ankle axis on each side's leg line or the torso.

        Parameters
        ----------
        data : mujoco.MjData
            The model's data (kinematics current).
        height : float
            Height above the ankle axis, m.

        Returns
        -------
        list of (int, ndarray, float)
            Body id, world point (3,) in m, and the share (0.5 per side).
        """
        targets = []
        for i, s in enumerate("lr"):
            ankle = data.xanchor[self.model.joint(f"{s}_ankle_pitch").id]
            hip = data.xpos[self.thigh[i]]
            if height <= THIGH + TIBIA:
                body = self.tibia[i] if height <= TIBIA else self.thigh[i]
                targets.append((body, ankle + (hip - ankle) * height / (THIGH + TIBIA), 0.5))
            else:
                axis = data.xmat[self.torso].reshape(3, 3)[:, 2]
                targets.append((self.torso, hip + axis * (height - THIGH - TIBIA), 0.5))
        return targets

"""The NAO model held in the sagittal plane, and the planar kinematics of its legs.

The scripted step (:mod:`.script`) runs on :func:`planar_nao_model`: the
multi-body NAO of :mod:`biped_balance.mujoco.nao` with its free joint
replaced by a planarising boom; :func:`leg_angles` turns an ankle position
relative to the hip into HipPitch, KneePitch and AnklePitch targets (ThighLength,
TibiaLength of :mod:`biped_balance.model.nao`).
"""

from __future__ import annotations

import math
from typing import Any

from biped_balance.model.nao import THIGH, TIBIA
from biped_balance.mujoco.engine import compile_model
from biped_balance.mujoco.nao import nao_mjcf

__all__ = ["PLANAR_ROOT", "leg_angles", "planar_nao_model"]

PLANAR_ROOT = (
    '<joint name="root_x" type="slide" axis="1 0 0"/><joint name="root_z" type="slide" axis="0 0 1"/>'
    '<joint name="root_pitch" type="hinge" axis="0 1 0"/>'
)
"""The torso's joints in the sagittal plane: x, z, pitch (a planarising boom)."""


def planar_nao_model(*, mu: float = 0.7, timestep: float = 1e-3) -> Any:
    """The NAO model of :func:`~biped_balance.mujoco.nao.nao_mjcf` with its torso held in the sagittal plane.

    The free joint becomes :data:`PLANAR_ROOT` (as a boom holds a planar
    biped): the model's legs have no roll joints, so in single support it
    would tip sideways about the stance sole's inner edge, which is no part
    of the sagittal question.  All joints at 0 is the standing pose.

    Parameters
    ----------
    mu : float, keyword-only
        Sole-floor friction coefficient.
    timestep : float, keyword-only
        Physics step, s.

    Returns
    -------
    mujoco.MjModel
        The compiled planar model.
    """
    mjcf = nao_mjcf(mu=mu, timestep=timestep)
    if '<freejoint name="root"/>' not in mjcf:  # pragma: no cover - guards a change of nao_mjcf
        raise RuntimeError("nao_mjcf no longer has the free joint 'root'")
    return compile_model(mjcf.replace('<freejoint name="root"/>', PLANAR_ROOT))


def leg_angles(dx: float, dz: float, torso_pitch: float, foot_pitch: float = 0.0) -> tuple[float, float, float]:
    """HipPitch, KneePitch, AnklePitch (URDF signs), rad, that put the ankle at ``(dx, dz)`` from the hip.

    Planar leg kinematics: a segment hanging at absolute pitch ``phi`` points
    along ``(-sin phi, -cos phi)``; the thigh's pitch is ``torso + hip``, the
    tibia's ``torso + hip + knee`` (knee >= 0 bends), the foot's that plus the
    ankle.  ``dx, dz``: m, world frame (dz < 0); the reach is clipped to the
    straight leg.

    Parameters
    ----------
    dx, dz : float
        The ankle's place relative to the hip, m, world frame.
    torso_pitch : float
        Torso pitch, rad.
    foot_pitch : float
        Wanted foot pitch, rad.

    Returns
    -------
    hip, knee, ankle : float
        Joint angles, rad.
    """
    dist = min(math.hypot(dx, dz), THIGH + TIBIA - 1e-9)
    cos_knee = (dist * dist - THIGH * THIGH - TIBIA * TIBIA) / (2.0 * THIGH * TIBIA)
    knee = math.acos(max(-1.0, min(1.0, cos_knee)))
    toward = math.atan2(-dx, -dz)  # the ankle's direction from the hip, as a hanging pitch
    thigh = toward - math.atan2(TIBIA * math.sin(knee), THIGH + TIBIA * math.cos(knee))
    return thigh - torso_pitch, knee, foot_pitch - thigh - knee

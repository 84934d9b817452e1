"""NAO walks in MuJoCo: a ZMP-preview CoM plan, differential IK, position servos at NAO's 10 ms period.

The pipeline of :func:`run_walk`:

1. **Plan** (pure numerics, :mod:`biped_balance.control.gait`): a straight
   footstep plan (:func:`~biped_balance.control.gait.footsteps.walk_plan`,
   NAO's bounds :data:`~biped_balance.control.gait.footsteps.NAO_GAIT`) and
   the CoM (x, y) whose cart-table ZMP tracks the plan's ZMP reference
   (:func:`~biped_balance.control.gait.preview.preview_control`, Kajita et
   al. ICRA 2003), sampled at the controller period, at a constant CoM height.
2. **Task targets** every period: the CoM at (x, y) of the plan and the
   constant height; both feet (ankle position and orientation, soles flat):
   the stance foot on its footstep, the swing foot on a smooth path from its
   footstep to the next one (horizontal: quintic smoothstep in time;
   vertical: ``lift (1 - cos 2 pi s) / 2``, zero velocity at lift-off and
   touch-down); the torso upright (roll, pitch, yaw 0).
3. **Differential IK** (:class:`DifferentialIK`): damped least squares on
   MuJoCo's own Jacobians (``mj_jacSubtreeCom`` for the CoM, ``mj_jacBody``
   for the feet and the torso) of a kinematic copy of the model (floating
   base plus the ten leg hinges), a few Newton iterations per period; the
   leg joint angles are clipped to their ranges.
4. **Joint control**: the ten leg hinges are MuJoCo position servos
   (:func:`~biped_balance.mujoco.nao.nao_mjcf` with ``roll=True, servo=(kp, kv)``),
   their targets the IK's joint angles held over each 10 ms period (NAO's
   DCM cycle), their torques saturated at NAO's limits (3.023 N·m for every
   pitch joint, the knee included, 3.348 N·m for the roll joints:
   ../shared/nao-data.md [U]); the physics (contacts included) steps at 1 ms.

Why not ``mink`` (PyPI, kevinzakka's MuJoCo IK library: its metadata names
it, version 1.3.0): it would add ``qpsolvers`` and a compiled extension to the
project's dependencies, while the equality tasks here (no inequality
constraints) need only the ~40 lines of :class:`DifferentialIK`.

One feedback closes the loop (the rest follows the plan): every period the
IK's CoM target (x, y) is the plan's plus ``dcm_gain`` times the error of the
divergent component of motion, ``xi = c + dc / omega``, ``omega = sqrt(g / z_c)``,
planned minus measured, both relative to the anchor foot (the stance foot;
in double support the foot that landed last) in that foot's frame: the
measured one from MuJoCo's whole-body CoM, its velocity and the foot's pose
(standing for the robot's state estimate).  Measured against the foot, not
the world, the feedback does not fight the robot's drift: with HipYawPitch
welded the heading cannot be steered and the stance foot slips in yaw
(0.005 to 0.01 rad per step: 0.26 rad after 40 steps of 0.04 m), so the walk curves.
Steered walks (:attr:`WalkSpec.steered`: a turn, or ``hip_yaw=True``) free
HipYawPitch (:func:`walk_model`), give the IK each foot's heading (turning
with the swing, :func:`foot_yaws`; the torso's is the mean of the two) and
correct each swing foot's heading target for the anchor foot's measured yaw
slip (:func:`_steer`): the default walk's drift, 0.094 rad after 10 steps
with HipYawPitch welded, is -0.016 rad steered.  The straight walk forward
stays unsteered by default so that its result is unchanged.  Another robot
(``spec.robot``) steers with its own hip yaw joints, one per leg
(:func:`~biped_balance.mujoco.walk_robot.robot_walk` with ``hip_yaw=True``), on every walk by
default; without them it walks straight forward only.  Without the
feedback (``dcm_gain=0``) the servos' lag under NAO's torque limits lets the
lateral sway overshoot and the robot falls within a few steps.
Falls (:attr:`WalkResult.fell`): the torso below ``FALL_HEIGHT`` of its start
height, the torso tilted past ``FALL_TILT``, or a body other than the soles
touching the floor.  Axes: x forward, y left, z up.

A push (:class:`WalkPush`, IHMC's quick push protocol of ``AvatarQuickPushRecoveryWalkingTest``):
a horizontal force ``Δv m / duration`` (``m`` the robot's mass, :func:`robot_mass`) on the torso at
its CoM (MuJoCo's ``xfrc_applied``) for ``duration`` (0.05 s: 50 physics steps), starting at a
fraction ``phase`` of the single support of one step; forward / backward along the plan's x axis,
inward (towards the stance foot of that step) / outward along its y axis.  The walk controller's
timing stays fixed (no step adjustment).

Where the pieces live (all the public names importable from here): the spec, the push and the
result in :mod:`biped_balance.mujoco.walk_spec`; the model and the IK in
:mod:`biped_balance.mujoco.walk_ik`; the robot side of the loop (start, DCM measurement, IK and
servos, physics with the push, recording, falls, the result) in
:class:`~biped_balance.mujoco.walk_loop.WalkLoop`, shared with the adaptive walk
(:mod:`biped_balance.mujoco.walk_adapt`) and the standing reactive step
(:mod:`biped_balance.mujoco.reactive_step`); here, the fixed plan: the feet's targets and headings
and :func:`run_walk`.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from biped_balance.control.gait.footsteps import FootstepPlan, phase_index, support_phases
from biped_balance.control.gait.preview import preview_control
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.nao import FOOT_HEIGHT
from biped_balance.model.params import ParameterError
from biped_balance.mujoco.engine import load_mujoco
from biped_balance.mujoco.walk_ik import HIP_YAW, LEGS, WALK_SERVO, DifferentialIK, walk_model
from biped_balance.mujoco.walk_loop import WalkLoop
from biped_balance.mujoco.walk_spec import (
    COM_HEIGHT_RANGE,
    DCM_GAIN,
    FALL_HEIGHT,
    FALL_TILT,
    LIFT_RANGE,
    PUSH_DIRECTIONS,
    WalkPush,
    WalkResult,
    WalkSpec,
    _number,
    push_window,
    robot_mass,
    turn_limit,
)

__all__ = [
    "COM_HEIGHT_RANGE",
    "DCM_GAIN",
    "FALL_HEIGHT",
    "FALL_TILT",
    "HIP_YAW",
    "LEGS",
    "LIFT_RANGE",
    "PUSH_DIRECTIONS",
    "WALK_SERVO",
    "DifferentialIK",
    "WalkPush",
    "WalkResult",
    "WalkSpec",
    "foot_targets",
    "foot_yaws",
    "push_window",
    "robot_mass",
    "run_walk",
    "turn_limit",
    "walk_model",
]


def foot_yaws(plan: FootstepPlan, times: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Headings of both feet: their footsteps', turning with the swing's smoothstep (as :func:`foot_targets`).

    Parameters
    ----------
    plan : FootstepPlan
        The plan.
    times : ndarray, shape (m,)
        s.

    Returns
    -------
    yaw : ndarray, shape (m, 2)
        Left, right foot yaw, rad.
    progress : ndarray, shape (m, 2)
        Per foot, the swing's smoothstep ``h`` in [0, 1] (0 when the foot is down).
    """
    phases = support_phases(plan)
    out = np.empty((times.size, 2))
    progress = np.zeros((times.size, 2))
    for side, name in enumerate(("left", "right")):
        ks = [k for k in range(plan.positions.shape[0]) if plan.sides[k] == name]
        out[:, side] = plan.yaw[ks[0]]
        for a, b in itertools.pairwise(ks):
            i = next(j for j in range(len(phases.kinds)) if phases.kinds[j] == "single" and phases.feet[j, 0] == b - 1)
            s = (times - phases.starts[i]) / (phases.ends[i] - phases.starts[i])
            during = (s > 0) & (s < 1)
            h = _smooth(s[during])
            out[during, side] = plan.yaw[a] * (1 - h) + plan.yaw[b] * h
            out[s >= 1, side] = plan.yaw[b]
            progress[during, side] = h
    return out, progress


def _smooth(s: FloatArray | float) -> FloatArray:
    s = np.clip(s, 0.0, 1.0)
    return np.asarray(s**3 * (10 - 15 * s + 6 * s * s))


def foot_targets(
    plan: FootstepPlan, times: FloatArray, lift: float, foot_height: float = FOOT_HEIGHT
) -> tuple[FloatArray, np.ndarray]:
    """Ankle targets of both feet: on their footsteps, or on the swing path (module docstring).

    Parameters
    ----------
    plan : FootstepPlan
        The plan.
    times : ndarray, shape (m,)
        s.
    lift : float
        Swing lift, m.
    foot_height : float
        The ankles' height above the floor with the foot down, m (NAO's ``FOOT_HEIGHT`` by default;
        ``WalkRobot.foot_height``).

    Returns
    -------
    targets : ndarray, shape (m, 2, 3)
        Left, right ankle (x, y, z), m (z = ``foot_height`` when down).
    swing : ndarray of int, shape (m, 2)
        Per foot, the footstep it swings to (-1 when it is down).
    """
    phases = support_phases(plan)
    p = plan.positions
    out = np.empty((times.size, 2, 3))
    out[:, :, 2] = foot_height
    swing = np.full((times.size, 2), -1, dtype=np.int64)
    for side, name in enumerate(("left", "right")):
        ks = [k for k in range(p.shape[0]) if plan.sides[k] == name]
        out[:, side, :2] = p[ks[0]]
        for a, b in itertools.pairwise(ks):
            # footstep b is reached in the single support on b - 1
            i = next(j for j in range(len(phases.kinds)) if phases.kinds[j] == "single" and phases.feet[j, 0] == b - 1)
            t0, t1 = phases.starts[i], phases.ends[i]
            s = (times - t0) / (t1 - t0)
            during = (s > 0) & (s < 1)
            after = s >= 1
            h = _smooth(s[during])[:, None]
            out[during, side, :2] = p[a] * (1 - h) + p[b] * h
            out[during, side, 2] = foot_height + lift * 0.5 * (1 - np.cos(2 * np.pi * s[during]))
            out[after, side, :2] = p[b]
            swing[during, side] = b
    return out, swing


def run_walk(
    spec: WalkSpec,
    *,
    model: Any | None = None,
    dcm_gain: float = DCM_GAIN,
    push: WalkPush | None = None,
    adaptation: str = "none",
    stance_cop: Any | None = None,
) -> WalkResult:
    """Walk NAO, or the robot of ``spec.robot``, in MuJoCo as ``spec`` says (see the module docstring).

    The plan is fixed here; the robot side (start, DCM measurement, IK and servos, physics,
    recording, falls) is :class:`~biped_balance.mujoco.walk_loop.WalkLoop`, as in the adaptive walk.

    Parameters
    ----------
    spec : WalkSpec
        The walk.
    model : mujoco.MjModel, optional, keyword-only
        A :func:`walk_model` (default: compiled here); for another robot (``spec.robot``) its
        model from :func:`~biped_balance.mujoco.walk_robot.robot_walk`, required.
    dcm_gain : float, keyword-only
        Gain of the DCM feedback on the CoM target (module docstring), within [0, 2].
    push : WalkPush or None, keyword-only
        A push on the torso during one step (module docstring); None: none (the walk is then
        exactly the unpushed one).
    adaptation : {"none", "location", "location+timing"}, keyword-only
        Online step adjustment (:mod:`biped_balance.mujoco.walk_adapt`): none (the planned walk, the
        default), the next footstep's location, or its location and the step time.
    stance_cop : StanceCop or None, keyword-only
        With an adaptation, the stance CoP as a decision variable of its QP, commanded
        (:func:`~biped_balance.mujoco.walk_adapt.run_adaptive_walk`, e.g.
        :data:`~biped_balance.mujoco.walk_adapt.STANCE_COP`); None: the point-foot QP.

    Returns
    -------
    WalkResult
        The sampled run, up to the plan's end or the fall.

    Raises
    ------
    ParameterError
        For a ``dcm_gain`` out of range, an unknown adaptation, a ``stance_cop`` without one, a push's step
        past the walk's steps,
        a CoM height the legs cannot reach at the start, or another robot without its model or
        with an adaptation (NAO's only).
    """
    _number("dcm_gain", dcm_gain, 0.0, 2.0, closed_low=True)
    from biped_balance.mujoco.walk_adapt import ADAPTATIONS, run_adaptive_walk

    if adaptation not in ADAPTATIONS:
        raise ParameterError(f"adaptation must be one of {', '.join(ADAPTATIONS)} (got {adaptation!r})")
    if stance_cop is not None and adaptation == "none":
        raise ParameterError("stance_cop needs an adaptation (location or location+timing): it is the step QP's")
    mujoco = load_mujoco()
    steered = spec.steered
    robot = spec.walker
    if spec.robot is not None and (model is None or adaptation != "none"):
        what = "its model (robot_walk)" if model is None else "adaptation 'none' (the adaptive walk is NAO's)"
        raise ParameterError(f"a walk of robot {robot.label} needs {what}")
    model = walk_model(hip_yaw=steered) if model is None else model
    yaw_joints = HIP_YAW if spec.robot is None else robot.hip_yaw or ()
    has_yaw = bool(yaw_joints) and all(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) >= 0 for j in yaw_joints)
    if steered != has_yaw:
        if spec.robot is None:
            need = "a walk_model(hip_yaw=True)" if steered else "a walk_model() without HipYawPitch"
        else:
            need = "a robot_walk(hip_yaw=True)" if steered else "a robot_walk() model without its hip yaw joints"
        raise ParameterError(f"model must be {need} for hip_yaw={spec.hip_yaw!r}, turn={spec.turn:g}")
    plan = spec.plan()
    if adaptation != "none":
        return run_adaptive_walk(
            spec, model=model, dcm_gain=dcm_gain, push=push, adaptation=adaptation, stance_cop=stance_cop
        )
    window = push_window(plan, push, float(model.opt.timestep)) if push is not None else None
    period = robot.period
    pattern = preview_control(plan, com_height=spec.com_height, period=period)
    times = pattern.times
    if spec.robot is None:
        feet, swing = foot_targets(plan, times, spec.lift_height)
    else:
        feet, swing = foot_targets(plan, times, spec.lift_height, robot.foot_height)
    yaws, progress = foot_yaws(plan, times) if steered else (None, None)
    loop = WalkLoop(
        model,
        spec.com_height,
        pattern.com[0],
        feet[0],
        None if yaws is None else yaws[0],
        lift_height=spec.lift_height,
        robot=robot,
    )
    if push is not None and window is not None:
        start, count, unit = window
        loop.set_push(push.dv, unit, count, start)
    omega = math.sqrt(9.81 / spec.com_height)
    phases = support_phases(plan)
    anchor = phases.feet[phase_index(phases, times), 1]  # the footstep the DCM is measured from
    side_of = [0 if s == "left" else 1 for s in plan.sides]
    for k in range(times.size):
        target = np.array([*pattern.com[k], spec.com_height])
        j = int(anchor[k])
        if dcm_gain:
            dcm = loop.dcm(side_of[j], float(plan.yaw[j]), omega)
            dcm_ref = pattern.com[k] - plan.positions[j] + pattern.com_velocity[k] / omega
            target[:2] += dcm_gain * (dcm_ref - dcm)
        if yaws is None or progress is None:
            loop.advance(target, feet[k])
        else:
            loop.advance(
                target, feet[k], _steer(loop.yaw_slip(side_of[j], float(plan.yaw[j])), yaws[k], swing[k], progress[k])
            )
        if loop.record(float(times[k] + period), pattern.com[k], swing[k], feet[k]):
            break
    singles = [i for i, kind in enumerate(phases.kinds) if kind == "single"]
    t_go, t_end = float(phases.starts[singles[0]]), float(phases.ends[singles[-1]])
    return loop.result(spec, np.array(plan.positions), t_go, t_end, push)


def _steer(slip: float, yaws: FloatArray, swing: np.ndarray, progress: FloatArray) -> FloatArray:
    """The swing foot's heading target corrected for the anchor foot's measured yaw slip (module docstring).

    The IK's copy stands its anchor foot on the plan; the robot's anchor foot has slipped in yaw
    to ``slip`` short of the plan (:meth:`~biped_balance.mujoco.walk_loop.WalkLoop.yaw_slip`).
    Over the swing (``h`` its smoothstep, ``progress``) the swing foot's heading target turns by
    ``h slip``, so that the foot lands with the plan's heading in the world and the slip does not
    accumulate into a curved walk.  The positions are left to the plan (correcting them too,
    towards the planned footstep seen from the measured anchor foot, made the feet's targets
    jump at touch-down and the robot fell at the closing step of turns of 0.1 to 0.2 rad).
    """
    return np.asarray(yaws + progress * (swing >= 0) * slip)

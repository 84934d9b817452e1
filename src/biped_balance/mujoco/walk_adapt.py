"""Online step adjustment in NAO's MuJoCo walk: the next footstep (and the step time) re-planned every 10 ms.

:func:`run_adaptive_walk` is :func:`~biped_balance.mujoco.walk.run_walk` with
``adaptation="location"`` or ``"location+timing"``: the same robot side
(:class:`~biped_balance.mujoco.walk_loop.WalkLoop`: model, start pose, differential IK,
servos, DCM measurement, push, recording and fall test) and, on steered walks (a turn, a
sideways or backward walk), the same HipYawPitch steering (the swing foot's heading turns
from its lift-off heading to the footstep's with the swing's smoothstep, corrected for the
anchor foot's yaw slip: :func:`~biped_balance.mujoco.walk.run_walk`'s), with three changes
while the robot walks.  Every direction is adapted: forward (HipYawPitch welded, or steered with
``hip_yaw=True``), backward, sideways and turning.  Unpushed, over 10 steps, with ``adaptation="location"``
(docs/walking.md, measured on 2026-12-22), the measured landings stay within 0.032-0.065 m of the
plan, the torso ends within 0.032-0.045 m of the planned displacement and 0.016-0.056 rad of the
planned heading (the planned walks: 0.014-0.048 m, 0.014-0.042 m and 0.005-0.094 rad); the steered
walk forward within 0.075 m, 0.074 m and -0.066 rad (it turned by 0.40 rad before).  The turning walk's
heading lags the planned walk's by up to 0.20 rad mid-walk and catches up by the end.

1. **Step adjustment** (:func:`adapted_plan`).  Every control period of a single
   support, before the swing is 95 % done (:data:`FREEZE`), the step-adjustment QP of
   Khadiv et al. (T-RO 2020, :func:`~biped_balance.control.gait.step_adjustment.adjust_step`)
   is solved in the stance foot's frame (its heading +x), about the *measured* stance ankle,
   within NAO's step bounds (:data:`~biped_balance.control.gait.footsteps.NAO_GAIT`: ±0.08 m forward,
   ankle separation [0.088, 0.16] m towards the swing side).  Its nominal step is the footstep plan's
   next footstep seen from the measured stance ankle, in the stance foot's measured frame (its yaw
   slip removed), and its nominal time the planned single support (Khadiv et al.'s nominal step
   length, width and time, taken from the footstep plan).  The QP therefore steps back to the plan
   when a foot lands off its footstep or slips.  The plan is the original footsteps moved by each step's
   adjustment (the QP's step less the nominal one) beyond :data:`PLAN_REACH`, 0 m: an adjusted step
   moves the rest of the plan with it, so a recovered push is not walked back to the old footsteps,
   but where the feet land does not move it, except while a push is caught: from the period the DCM error
   (below) passes :data:`RECOVERY_ERROR`, 0.02 m, until touchdown, the plan follows the stance foot (its next
   footstep is the planned step from the measured stance ankle, the rest moved with it) and the nominal step is
   the planned step.  (Stepping a pushed foot's landing error back to the plan fought the recovery: quick
   forward pushes at 70 % of the single support, caught by stepping back after the pushed foot lands ahead, were
   recovered up to 0.375 m/s with location against 0.475 before the plan was held, and 0.450 with this rule.
   Unpushed walks' errors stay under 0.017 m, so they are unchanged; docs/walking.md.)  The step is commanded
   from the stance footstep the IK's kinematic copy stands on (the copy's frame, which the measured stance ankle
   stands for), not from the measured ankle.  (Before, the nominal step was the planned step from the measured
   ankle and the landing was commanded at the measured ankle plus the step in the copy's frame, so a stance foot
   that landed ``e`` off made the next footstep land about ``2 e`` off, and the landing errors accumulated:
   unpushed, 10 steps forward crept 0.15 m ahead of the plan, backward turned 0.19 rad,
   sideways and turning walks ended 0.17 m off.)  Holding the plan itself (``PLAN_REACH`` inf, or
   0.02-0.04 m: a recovered push then walked back to the original footsteps) kept the unpushed walks
   within 0.013-0.027 m of the plan but lost recovered pushes: quick outward 45 % with location +
   timing fell from 0.15-0.175 m/s against 0.40 here, long outward with location from 0.45-0.50 m/s
   against 0.75 (docs/walking.md).  The QP is given the DCM its own nominal gait expects at that
   instant plus the error of the DCM measured in MuJoCo (whole-body CoM plus its velocity over
   ``omega``, from the measured stance ankle) from the one the walk tracks at that instant, the
   online preview's (item 3, over the adjusted footsteps and timeline, from the commanded stance
   footstep, as the DCM feedback measures it): on the plan it answers the nominal step.  (Taken
   from the original plan instead, the error grew with every adjusted step: a step moved ahead
   made the online reference, and so the robot, go faster than the original plan, which the QP
   read as a larger error and answered with a step further ahead; measured, it held the
   recovered quick pushes well below the fixed walk's, docs/walking.md.)
   (The QP's nominal gait, a point-foot LIP without double support, is not
   the preview plan's: given the measured DCM alone it would move every step of an
   unpushed walk by centimetres.)  ``location``: the step time is held (``tau``
   bounded to the planned one).  ``location+timing``: when the fixed-timing answer lies on
   a step bound even for the DCM error beyond what the stance ankle's CoP absorbs by
   touchdown (:data:`ANKLE_REACH`) and leaves the DCM more than :data:`TIMING_TRIGGER`
   from its nominal offset, the QP is solved again with the step time free within
   ``[max(elapsed, 0.25 s), 0.8 s]`` (NAO's shortest step, :data:`MIN_STEP_TIME`, and
   :data:`MAX_STEP_TIME`), and the rest of the timeline shifts with it (with the time
   always free, the QP re-timed the steps of an unpushed walk for its tracking errors
   and falls came sooner).  Once freed, the time stays free for the rest of that single
   support (``adapted_plan(retimed=True)``; letting it fall back to the planned time when the
   test failed for one period made the swing's speed flip from period to period).  A cross-over
   (``cross_over``: a second QP with the landing up to ``l_x = 0.062`` m past the stance
   ankle, :meth:`~biped_balance.model.lateral_lip.LateralStepLimits.cross_reach`, the
   cheaper answer taken) is in :func:`adapted_plan` but off in the MuJoCo walk: NAO's soles
   collide there (see :func:`run_adaptive_walk`).
2. **Swing re-planning**: the swing foot's horizontal path is re-anchored at
   each change, from where its target is to the new landing point with the
   remaining part of the quintic smoothstep (position continuous); its progress
   ``s`` runs at ``(1 - s) dt / (T - elapsed)``, so that it lands at the adapted
   time ``T``; the lift ``(1 - cos 2 pi s) / 2`` follows ``s``.
3. **Online CoM reference**: the ZMP preview controller (Kajita 2003, the gains
   of :func:`~biped_balance.control.gait.preview.preview_control`) runs online,
   one step per period, its 1.5 s preview over the ZMP reference of the
   *adjusted* footsteps and timeline: the CoM (and DCM) reference after an
   adjusted step is the preview plan from the adjusted steps (on the unadjusted
   plan it is ``preview_control``'s recursion, sample by sample).

What limits it in MuJoCo (seen in the runs): a push shortly after lift-off tips the
robot so that the swing foot strikes the floor early, short of its adjusted landing,
and the DCM is then caught by that double support rather than by the planned step.

The adaptive walk is not bit-identical to ``run_walk``'s default even unpushed
(the QP's answers for measured and planned DCM differ by the tracking error);
``adaptation="none"`` never comes here.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal, get_args

import numpy as np

from biped_balance.control.gait.footsteps import (
    NAO_GAIT,
    FootstepPlan,
    GaitLimits,
    Side,
    phase_index,
    support_phases,
    zmp_reference,
)
from biped_balance.control.gait.preview import preview_control
from biped_balance.control.gait.step_adjustment import NominalStep, StanceCop, adjust_step, nominal_offset
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.lateral_lip import NAO_SIDE_STEPS
from biped_balance.model.nao import DCM_PERIOD, FOOT_HEIGHT
from biped_balance.model.params import ParameterError

__all__ = [
    "ADAPTATIONS",
    "ANKLE_REACH",
    "CROSS_REACH",
    "FREEZE",
    "MAX_STEP_TIME",
    "RECOVERY_ERROR",
    "STANCE_COP",
    "TIMING_TRIGGER",
    "Adaptation",
    "AdaptedStep",
    "adapted_plan",
    "run_adaptive_walk",
]

Adaptation = Literal["none", "location", "location+timing"]
"""What the walk adapts online: nothing (the planned walk), the next footstep, or the footstep and the step time."""
ADAPTATIONS: tuple[Adaptation, ...] = get_args(Adaptation)
"""The adaptations, in the order of :data:`Adaptation`."""
FREEZE = 0.95
"""Swing progress after which the landing and the step time are no longer changed (the foot is near the floor)."""
MIN_STEP_TIME = NAO_GAIT.step_time
"""Shortest single support the timing adaptation may cut a step to, s (NAO's shortest step, 0.25 s)."""
WEIGHTS = (1.0, 1e-3, 1000.0)
"""The QP's weights ``(a_u, a_tau, a_b)``: :func:`~biped_balance.control.gait.step_adjustment.adjust_step`'s."""
MAX_STEP_TIME = 0.8
"""Longest single support the timing adaptation may stretch a step to, s (the QP's default ``T_max``)."""
TIMING_TRIGGER = 0.015
"""With ``location+timing``, the step time is freed when the fixed-timing step lies on a bound and, for the DCM
error beyond :data:`ANKLE_REACH`, still leaves the DCM more than this far from its nominal offset at touchdown, m."""
ANKLE_REACH = 0.02
"""How far the stance sole's CoP may pull the DCM error back, m (our choice: under half NAO's 0.044 m half-width and
0.05 m heel).  Without it a 3 mm DCM error at lift-off saturates the 12 mm between the default 0.1 m width and the
0.088 m narrowest step, and re-timing for the tracking errors of an unpushed walk made steps flip between 0.25 and
0.47 s from one period to the next (and the walk fall under pushes of 0.05 m/s)."""


STANCE_COP = StanceCop(front=ANKLE_REACH, back=ANKLE_REACH, side=ANKLE_REACH, weight=10.0)
"""The stance CoP of the step QP when the walk asks for it (``run_adaptive_walk(stance_cop=STANCE_COP)``,
:class:`~biped_balance.control.gait.step_adjustment.StanceCop`): :data:`ANKLE_REACH` each way from where the walk's own
CoP is, weighted 10 (the step's location 1, the offset 1000).  Of the weights 0.1, 1 and 10 tried on four quick-push
cells, 10 recovered the most; none beat the point-foot QP (docs/walking.md)."""

PLAN_REACH = 0.0
"""How far a step's adjustment (the QP's step less the nominal one) may go, m per axis, before the rest of the plan
moves with it (by the part beyond).  0: every adjustment moves the rest of the plan; inf: the original footsteps are
held (a recovered push is then walked back to them, and the walk recovered less; module docstring, item 1)."""

RECOVERY_ERROR = 0.02
"""DCM error, m (the norm of the measured DCM less the one the walk tracks), from which a single support is taken as
recovering a push.  From then until its touchdown the plan follows the stance foot (its next footstep is the planned
step from the measured stance ankle, and the rest of the plan moves with it) and the QP's nominal step is the planned
step, so a pushed foot's landing error is not stepped back to the plan while the push is caught (module docstring,
item 1).  Unpushed walks, 10 steps in every direction, stay under it (measured at most 0.017 m): they are unchanged."""

CROSS_REACH = NAO_SIDE_STEPS.cross_reach()
"""How far past the stance ankle a cross-over may land, m (:data:`~biped_balance.model.lateral_lip.NAO_SIDE_STEPS`:
0.16 - 0.098 = 0.062 m)."""


def adapted_plan(
    dcm: FloatArray,
    dcm_plan: FloatArray,
    *,
    planned: FloatArray,
    elapsed: float,
    step_time: float,
    omega: float,
    swing: Side,
    timing: bool,
    cross_over: bool = False,
    cop: StanceCop | None = None,
    retimed: bool = False,
) -> AdaptedStep:
    """The QP's step, time and stance CoP for the DCM error (module docstring, item 1).

    The QP (:func:`~biped_balance.control.gait.step_adjustment.adjust_step`, NAO's step
    bounds about the stance ankle) is given the DCM its own nominal gait (the planned step and
    single support) expects ``elapsed`` into the step plus the error of the measured DCM from
    the planned one: without an error it answers the planned step and time.  With
    ``cross_over`` it is solved a second time with the lateral range ``[-CROSS_REACH, 0]``
    (towards the swing side: past the stance ankle) and the cheaper answer is taken.

    Parameters
    ----------
    dcm : ndarray (2,)
        Measured DCM minus the measured stance ankle, m.
    dcm_plan : ndarray (2,)
        Planned DCM minus the planned stance footstep at the same instant, m.
    planned : ndarray (2,)
        Planned step: next footstep minus stance footstep, m (stance heading +x).
    elapsed : float
        Time into the single support, s, ``0 <= elapsed``.
    step_time : float
        The single support's planned duration, s.
    omega : float
        ``sqrt(g / z)``, 1/s.
    swing : {"left", "right"}
        The swing foot.
    timing : bool
        Adapt the step time too, within ``[max(elapsed, 0.25), MAX_STEP_TIME]`` s (else it is
        held at ``step_time``).
    cross_over : bool, keyword-only
        Allow a cross-over landing.
    cop : StanceCop or None, keyword-only
        The stance CoP as a decision variable of the QP (e.g. :data:`STANCE_COP`), the timing then freed when the
        step is saturated and the touchdown DCM still more than :data:`TIMING_TRIGGER` off; None: the point foot,
        the timing freed by the :data:`ANKLE_REACH` test (module docstring).
    retimed : bool, keyword-only
        With ``timing``: the step time was freed earlier in this single support, so it stays free (without
        it, the time fell back to the planned one whenever the test failed for a period, and the swing's
        speed flipped with it).

    Returns
    -------
    AdaptedStep
        The step (within NAO's bounds), the single support's duration (``step_time`` without
        ``timing``), whether it crosses over and the planned stance CoP offset, all in the stance frame.
    """
    width = max(abs(float(planned[1])), 1e-3)
    nominal = NominalStep(length=float(planned[0]), width=width, time=step_time)
    sign = 1.0 if swing == "left" else -1.0
    u_nom = np.array([float(planned[0]), sign * width])
    b_nom = nominal_offset(nominal, omega=omega, swing=swing)
    xi_nom = (u_nom + b_nom) * math.exp(-omega * max(step_time - elapsed, 0.0))
    xi = xi_nom + (np.asarray(dcm, dtype=float) - np.asarray(dcm_plan, dtype=float))
    fixed = dataclasses.replace(NAO_GAIT, step_time=step_time)
    regions: list[tuple[float, float] | None] = [None]
    if cross_over:
        regions.append((-CROSS_REACH, 0.0))

    def solve(xi: FloatArray, limits: GaitLimits, t_max: float) -> tuple[Any, bool]:
        answers = [
            adjust_step(
                xi,
                np.zeros(2),
                elapsed=min(elapsed, t_max),
                omega=omega,
                swing=swing,
                nominal=nominal,
                limits=limits,
                max_step_time=t_max,
                lateral=region,
                weights=WEIGHTS,
                cop=cop,
            )
            for region in regions
        ]
        best = min(range(len(answers)), key=lambda i: answers[i].cost)
        return answers[best], best == 1

    answer, crossed = solve(xi, fixed, step_time)
    timing = timing and _saturated(answer.footstep, sign, crossed)
    if timing and cop is not None:
        # the QP's CoP already took what the stance sole absorbs: is the touchdown DCM still off?
        timing = float(np.linalg.norm(np.asarray(answer.offset) - b_nom)) > TIMING_TRIGGER
    elif timing:
        # the error beyond what the stance ankle's CoP absorbs by touchdown: does it still saturate the step?
        error = np.asarray(dcm, dtype=float) - np.asarray(dcm_plan, dtype=float)
        absorbed = ANKLE_REACH * (1.0 - math.exp(-omega * max(step_time - elapsed, 0.0)))
        beyond, _ = solve(xi_nom + np.sign(error) * np.maximum(np.abs(error) - absorbed, 0.0), fixed, step_time)
        residual = float(np.linalg.norm(np.asarray(beyond.offset) - b_nom))
        timing = residual > TIMING_TRIGGER and _saturated(beyond.footstep, sign, crossed)
    duration = step_time
    timing = timing or retimed
    if timing:
        answer, crossed = solve(
            xi, dataclasses.replace(NAO_GAIT, step_time=MIN_STEP_TIME), max(MAX_STEP_TIME, step_time)
        )
        duration = float(answer.step_time)
    return AdaptedStep(np.asarray(answer.footstep), duration, crossed, np.asarray(answer.cop), timing)


@dataclasses.dataclass(frozen=True, eq=False)
class AdaptedStep:
    """The answer of :func:`adapted_plan` for one control period.

    Attributes
    ----------
    step : ndarray (2,)
        Next footstep minus the stance ankle, m (stance frame), within NAO's bounds.
    duration : float
        The single support's duration, s.
    crossed : bool
        Whether the answer is a cross-over.
    cop : ndarray (2,)
        The stance CoP's offset the QP plans until touchdown, m (stance frame; zeros for the point foot).
    retimed : bool
        Whether the step time was free in this answer.
    """

    step: FloatArray
    duration: float
    crossed: bool
    cop: FloatArray
    retimed: bool = False

    def __post_init__(self) -> None:
        if np.shape(self.step) != (2,) or np.shape(self.cop) != (2,):
            raise ParameterError("step and cop must be (x, y) offsets, m")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ParameterError(f"duration must be > 0 s (got {self.duration!r})")


def _saturated(step: FloatArray, sign: float, crossed: bool) -> bool:
    """Whether a step lies on NAO's step bounds (within 1 mm)."""
    y = sign * float(step[1])
    lateral = (-CROSS_REACH, 0.0) if crossed else (NAO_GAIT.min_width, NAO_GAIT.max_width)
    return bool(
        float(step[0]) > NAO_GAIT.step_length - 1e-3
        or float(step[0]) < -NAO_GAIT.step_length_back + 1e-3
        or y < lateral[0] + 1e-3
        or y > lateral[1] - 1e-3
    )


def run_adaptive_walk(
    spec: Any,
    *,
    model: Any,
    dcm_gain: float,
    push: Any,
    adaptation: Adaptation,
    cross_over: bool = False,
    stance_cop: StanceCop | None = None,
) -> Any:
    """Walk NAO in MuJoCo with online step adjustment (module docstring); :func:`run_walk`'s other steps.

    Parameters
    ----------
    spec : WalkSpec
        The walk.
    model : mujoco.MjModel
        A :func:`~biped_balance.mujoco.walk.walk_model`.
    dcm_gain : float
        Gain of the DCM feedback on the CoM target.
    push : WalkPush or None
        A push; its onset is taken from the pushed step's actual start (timing may have shifted it).
    adaptation : {"location", "location+timing"}
        What is adapted.
    cross_over : bool, keyword-only
        Allow cross-over landings (:data:`CROSS_REACH`); off by default: in MuJoCo the soles collide
        (a landing 0.062 m past the stance ankle overlaps the 0.088 m wide stance sole unless it is a
        foot length, 0.15 m, ahead or behind, past NAO's 0.08 m step) and the swing path does not go
        round the stance leg.
    stance_cop : StanceCop or None, keyword-only
        The stance CoP as a decision variable of the step QP, within the sole as ``StanceCop``
        gives it (e.g. :data:`STANCE_COP`), and commanded through the online preview's ZMP
        reference; None: the point-foot QP.

    Returns
    -------
    WalkResult
        As :func:`~biped_balance.mujoco.walk.run_walk`'s; ``footsteps`` are the adjusted ones as commanded
        (in the frame of the IK's copy, which stands on them; the measured touch-downs are ``landings``),
        ``com_plan`` the online preview reference.

    Raises
    ------
    ParameterError
        For an unknown adaptation, a push past the walk's steps or an unreachable CoM height.
    """
    from biped_balance.mujoco.walk import _smooth, _steer, push_window
    from biped_balance.mujoco.walk_loop import WalkLoop

    if adaptation not in ("location", "location+timing"):
        raise ParameterError(f"adaptation must be one of {', '.join(ADAPTATIONS)} (got {adaptation!r})")
    timing = adaptation == "location+timing"
    steered = bool(getattr(spec, "steered", False))
    plan: FootstepPlan = spec.plan()
    dt_phys = float(model.opt.timestep)
    period = DCM_PERIOD
    pattern = preview_control(plan, com_height=spec.com_height, period=period)
    gains = pattern.gains
    N = gains.preview.size
    phases = support_phases(plan)
    singles = [i for i, kind in enumerate(phases.kinds) if kind == "single"]
    pushed_phase = singles[push.step - 1] if push is not None else -1
    original = np.array(plan.positions)
    positions = original.copy()  # adjusted footsteps, as the IK's copy is commanded
    goal = original.copy()  # the footstep plan the QP steers to (moved by the adjustments beyond PLAN_REACH)
    moved = np.zeros(2)  # how far the adjusted step moves the rest of the plan (world), m
    omega = math.sqrt(9.81 / spec.com_height)
    side_of = [0 if s == "left" else 1 for s in plan.sides]

    # the start, as run_walk's
    feet0 = np.zeros((2, 3))
    feet0[:, 2] = FOOT_HEIGHT
    foot_yaw = np.zeros(2)  # the feet's heading targets (steered walks)
    for k_ in range(2):
        feet0[side_of[k_], :2] = original[k_]
        foot_yaw[side_of[k_]] = plan.yaw[k_]
    loop = WalkLoop(
        model,
        spec.com_height,
        pattern.com[0],
        feet0,
        foot_yaw.copy() if steered else None,
        lift_height=spec.lift_height,
    )
    if push is not None:
        _, push_count, unit = push_window(plan, push, dt_phys)
        loop.set_push(push.dv, unit, push_count)

    # online state
    shift = 0.0  # accumulated timing change of the completed steps, s (world time = plan time + shift)
    x = np.zeros((3, 2))
    x[0] = pattern.com[0]
    dx = np.zeros((3, 2))
    u = np.zeros(2)
    current = -1  # the single support under way (row of phases), -1 between them
    completed = -1  # the last single support ended (its touchdown may round to just before its planned end)
    duration = 0.0  # its adapted duration, s
    progress = 0.0  # its swing progress s
    anchor_xy = np.zeros(2)  # the swing path's re-anchored start, and its smoothstep value there
    anchor_h = 0.0
    swing_target = np.zeros(2)
    foot_xy = np.array(feet0[:, :2])  # the current ankle targets
    foot_z = np.full(2, FOOT_HEIGHT)
    yaw_from = foot_yaw.copy()  # the swing foot's heading at lift-off
    t_go = t_end = math.nan
    retimed = False
    recovering = False  # the DCM error passed RECOVERY_ERROR in this single support
    cop_cmd = np.zeros(2)  # the QP's stance CoP offset (world frame), commanded through the preview's ZMP reference
    k = 0
    end = float(phases.ends[-1])

    def plan_time(t: FloatArray) -> FloatArray:
        """World times -> plan times (the single support under way stretched to its adapted duration)."""
        tp = np.asarray(t, dtype=float) - shift
        if current >= 0:
            s0, s1 = phases.starts[current], phases.ends[current]
            w_end = s0 + shift + duration
            tp = np.where(t < w_end, np.minimum(tp, s1 - 1e-9), tp - (duration - (s1 - s0)))
        return np.asarray(tp)

    while True:
        t = k * period
        if t > end + shift + 1e-9:
            break
        tp = float(plan_time(np.array([t]))[0])
        i = int(phase_index(phases, np.array([tp]))[0])
        # entering a single support
        if phases.kinds[i] == "single" and i > completed and current != i and tp < phases.ends[i]:
            current, duration, progress = i, float(phases.ends[i] - phases.starts[i]), 0.0
            retimed = False  # the step time freed in this single support (adapted_plan's retimed)
            recovering = False
            b = int(phases.feet[i, 0]) + 1
            side = 0 if plan.sides[b] == "left" else 1
            anchor_xy, anchor_h = foot_xy[side].copy(), 0.0
            swing_target = positions[b].copy()
            yaw_from = foot_yaw.copy()
            if i == singles[0]:
                t_go = t
            if i == pushed_phase:
                start = round((t + push.phase * duration) / dt_phys)
                loop.push_steps = range(start, start + push_count)
        # the online preview: reference at k .. k + N over the adjusted plan and timeline
        adjusted = FootstepPlan(
            positions=positions,
            yaw=plan.yaw,
            sides=plan.sides,
            single_support=plan.single_support,
            double_support=plan.double_support,
            transfer=plan.transfer,
            rest=plan.rest,
        )
        ahead = t + period * np.arange(N + 1)
        ref = zmp_reference(adjusted, plan_time(ahead))
        if current >= 0 and stance_cop is not None:
            # the QP's stance CoP, until the adapted touchdown: the preview plans the CoM for it
            ref[ahead < phases.starts[current] + shift + duration - 1e-9] += cop_cmd
        com_ref, vel_ref = x[0].copy(), x[1].copy()
        e = gains.C @ x - ref[0]
        du = -gains.integral * e - gains.state @ dx - gains.preview @ np.diff(ref, axis=0)
        u = u + du
        x_next = gains.A @ x + np.outer(gains.B, u)
        dx = x_next - x
        x = x_next
        # measured DCM, from the anchor foot
        j = int(phases.feet[i, 1])
        dcm = loop.dcm(side_of[j], float(plan.yaw[j]), omega)
        target = np.array([*com_ref, spec.com_height])
        target[:2] += dcm_gain * (com_ref + vel_ref / omega - positions[j] - dcm)
        # step adjustment and swing
        swung = -1  # the footstep a foot swings to this period
        turning = np.zeros(2)  # per foot, the swing's smoothstep (0 when down): the heading's share of the slip
        if current >= 0:
            stance = int(phases.feet[current, 0])
            b = stance + 1
            side = 0 if plan.sides[b] == "left" else 1
            elapsed = max(0.0, t - (phases.starts[current] + shift))
            if progress < FREEZE:
                heading = float(plan.yaw[stance])  # the QP works in the stance foot's planned frame
                # the DCM the walk tracks now: the online preview's, over the adjusted footsteps and timeline,
                # from the footstep the IK's copy stands on (as the DCM feedback above measures it)
                dcm_plan = com_ref + vel_ref / omega - positions[stance]
                # the plan's next footstep seen from the measured stance ankle, in its measured frame (item 1)
                stance_xy = loop.ankle(1 - side)
                turned = loop.yaw_slip(1 - side, heading) - heading  # world -> the measured stance foot's frame
                planned_step = original[b] - original[stance]
                if not recovering and np.linalg.norm(dcm - dcm_plan) > RECOVERY_ERROR:
                    # a push being caught: the plan follows the stance foot, the landing error not stepped back
                    recovering = True
                    goal[b:] += stance_xy + planned_step - goal[b]
                if recovering:
                    nominal = _rotate(planned_step, -heading)
                else:
                    nominal = _rotate(goal[b] - stance_xy, turned)
                answer = adapted_plan(
                    _rotate(dcm, -heading),
                    _rotate(dcm_plan, -heading),
                    planned=nominal,
                    elapsed=elapsed,
                    step_time=float(phases.ends[current] - phases.starts[current]),
                    omega=omega,
                    swing=plan.sides[b],
                    timing=timing,
                    cross_over=cross_over,
                    cop=stance_cop,
                    retimed=retimed,
                )
                step, new_duration = answer.step, answer.duration
                retimed = retimed or answer.retimed
                cop_cmd = _rotate(answer.cop, heading)
                # commanded in the IK copy's frame: from its stance footstep, which the measured ankle stands for
                landing = positions[stance] + _rotate(step, heading)
                delta = landing - positions[b]
                positions[b] = landing
                # the step's adjustment beyond PLAN_REACH moves the rest of the plan with it (_plan_shift)
                moved = _rotate(_plan_shift(step - nominal), -turned)
                positions[b + 1 :] = goal[b + 1 :] + moved + positions[stance] - stance_xy
                if np.any(delta):
                    anchor_xy, anchor_h = foot_xy[side].copy(), float(_smooth(progress))
                swing_target = positions[b].copy()
                if timing:
                    duration = float(np.clip(new_duration, max(elapsed + period, MIN_STEP_TIME), MAX_STEP_TIME))
            remaining = duration - elapsed
            progress = 1.0 if remaining <= period + 1e-9 else progress + (1 - progress) * period / remaining
            h = (float(_smooth(progress)) - anchor_h) / max(1 - anchor_h, 1e-9)
            foot_xy[side] = anchor_xy + (swing_target - anchor_xy) * h
            foot_z[side] = FOOT_HEIGHT + spec.lift_height * 0.5 * (1 - math.cos(2 * math.pi * progress))
            swung = b
            hy = float(_smooth(progress))
            foot_yaw[side] = yaw_from[side] * (1 - hy) + float(plan.yaw[b]) * hy
            turning[side] = hy if progress < 1.0 else 0.0
            if progress >= 1.0:
                foot_xy[side], foot_z[side], foot_yaw[side] = positions[b], FOOT_HEIGHT, float(plan.yaw[b])
                goal[b + 1 :] += moved
                moved = np.zeros(2)
                shift += duration - float(phases.ends[current] - phases.starts[current])
                if current == singles[-1]:
                    t_end = t + period
                completed, current = current, -1
                cop_cmd = np.zeros(2)
        feet = np.column_stack([foot_xy, foot_z])
        swing = np.array([swung if swung >= 0 and sd == side else -1 for sd in range(2)])
        if steered:
            slip = loop.yaw_slip(side_of[j], float(plan.yaw[j]))
            loop.advance(target, feet, _steer(slip, foot_yaw, swing, turning))
        else:
            loop.advance(target, feet)
        if loop.record(t + period, com_ref, swing, feet):
            break
        k += 1
    return loop.result(spec, positions, t_go, t_end, push)


def _plan_shift(adjustment: FloatArray) -> FloatArray:
    """The part of a step's adjustment that moves the rest of the plan: beyond :data:`PLAN_REACH`, per axis.

    Parameters
    ----------
    adjustment : ndarray (2,)
        The QP's step minus the nominal one, m (stance frame).

    Returns
    -------
    ndarray (2,)
        m (stance frame): zeros while each axis is within :data:`PLAN_REACH`.
    """
    adjustment = np.asarray(adjustment, dtype=float)
    return np.asarray(adjustment - np.clip(adjustment, -PLAN_REACH, PLAN_REACH))


def _rotate(v: FloatArray, angle: float) -> FloatArray:
    """``v`` (2,) turned by ``angle`` rad counter-clockwise (itself, unchanged, for 0)."""
    if angle == 0:
        return np.asarray(v)
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])

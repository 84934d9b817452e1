"""Online step adjustment in NAO's MuJoCo walk: the QP's step for a DCM error, and pushes with and without it."""

import math

import numpy as np
import pytest

from biped_balance.control.gait.footsteps import NAO_GAIT
from biped_balance.model.params import ParameterError
from biped_balance.mujoco.walk_adapt import (
    CROSS_REACH,
    MAX_STEP_TIME,
    MIN_STEP_TIME,
    STANCE_COP,
    AdaptedStep,
    adapted_plan,
)

OMEGA = math.sqrt(9.81 / 0.26)
PLANNED = np.array([0.04, -0.1])  # a right step of the default walk: 0.04 m forward, ankles 0.1 m apart
PLAN_DCM = np.array([0.01, 0.02])  # the planned DCM from the (left) stance ankle, 0.1 s into the step


def step_for(error, *, timing=False, cross_over=False, elapsed=0.1):
    """(step, duration, crossed) of adapted_plan for a DCM ``error`` from the plan, m."""
    answer = adapted_plan(
        PLAN_DCM + np.asarray(error, dtype=float),
        PLAN_DCM,
        planned=PLANNED,
        elapsed=elapsed,
        step_time=0.4,
        omega=OMEGA,
        swing="right",
        timing=timing,
        cross_over=cross_over,
    )
    return answer.step, answer.duration, answer.crossed


def within_limits(step, crossed=False):
    y = -step[1]  # towards the swing (right) side
    lateral = (-CROSS_REACH - 1e-9, 1e-9) if crossed else (NAO_GAIT.min_width - 1e-9, NAO_GAIT.max_width + 1e-9)
    return -NAO_GAIT.step_length_back - 1e-9 <= step[0] <= NAO_GAIT.step_length + 1e-9 and lateral[0] <= y <= lateral[1]


@pytest.mark.parametrize("timing", [False, True])
def test_without_a_dcm_error_the_planned_step_and_time_are_kept(timing):
    step, duration, crossed = step_for((0.0, 0.0), timing=timing)
    np.testing.assert_allclose(step, PLANNED, atol=1e-6)
    assert duration == pytest.approx(0.4, abs=1e-6) and not crossed


@pytest.mark.parametrize(
    ("error", "axis", "sign"),
    [((0.01, 0.0), 0, 1), ((-0.01, 0.0), 0, -1), ((0.0, -0.005), 1, -1)],  # forward, backward, outward (right)
)
def test_the_landing_moves_the_way_of_the_dcm_error_and_stays_within_naos_step_limits(error, axis, sign):
    for scale in (1.0, 10.0):  # a small error moves the step; a large one saturates it at the bound
        step, duration, crossed = step_for(np.asarray(error) * scale)
        assert sign * (step[axis] - PLANNED[axis]) > 0.005
        assert within_limits(step) and duration == 0.4 and not crossed


def test_timing_adapts_only_once_the_location_is_saturated_and_stays_within_its_range():
    small, duration_small, _ = step_for((0.005, 0.0), timing=True)
    assert duration_small == 0.4 and small[0] < NAO_GAIT.step_length  # the location alone suffices
    big, duration_big, _ = step_for((0.05, 0.0), timing=True)
    assert MIN_STEP_TIME - 1e-9 <= duration_big < 0.4 <= MAX_STEP_TIME  # a forward push: a quicker step
    assert within_limits(big)


def test_a_dcm_past_the_stance_ankle_asks_for_a_cross_over_within_its_reach():
    inward = (0.0, 0.04)  # towards the stance (left) foot and past it
    step, _, crossed = step_for(inward)
    assert not crossed and -step[1] == pytest.approx(NAO_GAIT.min_width)  # no cross-over: the narrowest step
    step, _, crossed = step_for(inward, cross_over=True)
    assert crossed and within_limits(step, crossed=True) and step[1] > 0  # lands left of the left stance ankle


def plan_for(error, **options):
    args = {"planned": PLANNED, "elapsed": 0.1, "step_time": 0.4, "omega": OMEGA, "swing": "right", "timing": False}
    return adapted_plan(PLAN_DCM + np.asarray(error, dtype=float), PLAN_DCM, **{**args, **options})


def test_with_the_stance_cop_a_small_error_moves_the_step_less_and_the_cop_within_its_box():
    point, with_cop = plan_for((0.004, 0.0)), plan_for((0.004, 0.0), cop=STANCE_COP)
    np.testing.assert_array_equal(point.cop, np.zeros(2))
    assert 0 < with_cop.step[0] - PLANNED[0] < point.step[0] - PLANNED[0]  # both forward, the CoP takes a share
    assert 0 < with_cop.cop[0] <= STANCE_COP.front + 1e-12 and abs(with_cop.cop[1]) <= STANCE_COP.side + 1e-12
    unchanged = plan_for((0.0, 0.0), cop=STANCE_COP, timing=True)  # on the plan: the planned step, time and CoP
    np.testing.assert_allclose(unchanged.step, PLANNED, atol=1e-6)
    np.testing.assert_allclose(unchanged.cop, 0.0, atol=1e-9)
    assert unchanged.duration == 0.4 and not unchanged.retimed


def test_once_retimed_the_step_time_stays_free():
    small = plan_for((0.005, 0.0), timing=True)  # the location alone suffices: the time is not freed
    assert small.duration == 0.4 and not small.retimed
    latched = plan_for((0.005, 0.0), timing=True, retimed=True)
    assert latched.retimed and latched.duration != 0.4  # free: the QP trades the time against the location
    assert MIN_STEP_TIME - 1e-9 <= latched.duration <= MAX_STEP_TIME + 1e-9
    assert plan_for((0.05, 0.0), timing=True).retimed  # a large error frees it by itself


def test_an_adapted_step_is_validated():
    with pytest.raises(ParameterError, match="duration"):
        AdaptedStep(np.zeros(2), 0.0, False, np.zeros(2))
    with pytest.raises(ParameterError, match="offsets"):
        AdaptedStep(np.zeros(3), 0.4, False, np.zeros(2))


mujoco = pytest.importorskip("mujoco")

from biped_balance.mujoco.walk import WalkPush, WalkSpec, run_walk, walk_model  # noqa: E402

WALK = WalkSpec(steps=6)
# found by trying, on step 3: a quick push forward (0.5 m/s for 0.05 s at 20 % of the single support) fells the
# fixed-timing walk and the location adaptation (which recovers 0.45), and the location + timing adaptation
# recovers it (0.4 m/s before the nominal step was held to the plan); a quick push
# forward at 45 % (0.45 m/s) and a long push forward (0.6 m/s for 0.32 s from 10 %) fell the fixed-timing walk and
# the location adaptation recovers them
QUICK = WalkPush(direction="forward", phase=0.2, dv=0.5, step=3)
LANDING_TOL = 0.05  # m per axis, a measured landing against the plan's footstep (the planned walks: within 0.048 m)
MID = WalkPush(direction="forward", phase=0.45, dv=0.45, step=3)
LONG = WalkPush(direction="forward", phase=0.1, dv=0.6, duration=0.32, step=3)


@pytest.fixture(scope="module")
def model():
    return walk_model()


def test_the_default_adaptation_is_none_and_leaves_the_walk_bit_identical(model):
    short = WalkSpec(steps=2)
    a, b = run_walk(short, model=model), run_walk(short, model=model, adaptation="none")
    for name in ("t", "torso", "com", "com_plan", "cop", "contacts", "footsteps", "landings"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_the_adaptive_walk_unpushed_keeps_to_the_plan_and_commands_the_stance_cop(model):
    planned = WALK.plan().positions
    for stance_cop in (None, STANCE_COP):
        result = run_walk(WALK, model=model, adaptation="location+timing", stance_cop=stance_cop)
        assert not result.fell and result.steps_taken == WALK.steps + 1
        # the measured landings stay on the plan (the QP steps to the plan's footstep from the measured stance ankle;
        # measured within 0.031 m with the point foot and 0.023 m with the stance CoP over 6 steps; the nominal step
        # taken as the planned step from the measured ankle, the footsteps crept 0.045 m and 0.052 m ahead)
        assert np.abs(result.landings - planned[2:]).max() < LANDING_TOL
    with pytest.raises(ParameterError, match="stance_cop needs an adaptation"):
        run_walk(WALK, model=model, stance_cop=STANCE_COP)


def test_an_unknown_adaptation_is_named(model):
    with pytest.raises(ParameterError, match="adaptation must be one of none, location, location\\+timing"):
        run_walk(WalkSpec(steps=2), model=model, adaptation="timing")


@pytest.mark.parametrize(
    ("push", "fails", "adaptation"),
    [(QUICK, ("location",), "location+timing"), (MID, (), "location"), (LONG, (), "location")],
)
def test_a_push_that_fells_the_fixed_timing_walk_is_recovered_with_adaptation(model, push, fails, adaptation):
    assert run_walk(WALK, model=model, push=push).fell
    for weaker in fails:
        assert run_walk(WALK, model=model, push=push, adaptation=weaker).fell
    adapted = run_walk(WALK, model=model, push=push, adaptation=adaptation)
    assert not adapted.fell and adapted.steps_taken == WALK.steps + 1
    planned = WALK.plan().positions
    np.testing.assert_array_equal(adapted.footsteps[:2], planned[:2])  # the start stance stays
    moved = np.abs(adapted.footsteps[2:] - planned[2:]).max(axis=1)
    assert moved.max() > 0.02  # the steps were re-planned
    steps = np.diff(adapted.landings, axis=0)  # measured touch-down to touch-down
    assert np.all(np.abs(steps[:, 0]) <= NAO_GAIT.step_length + 0.02)  # NAO's step, with the landing tolerance


# found by trying, on step 3: a quick push forward at 70 % of the single support (0.4 m/s, location + timing) fells
# the walk whose QP steps a landing error back to the plan even while the push is caught (RECOVERY_ERROR inf, the
# code before it), and is recovered when the plan follows the stance foot from a DCM error of 0.02 m
LATE = WalkPush(direction="forward", phase=0.7, dv=0.4, step=3)


def test_while_a_push_is_caught_the_plan_follows_the_stance_foot(model, monkeypatch):
    import biped_balance.mujoco.walk_adapt as walk_adapt

    assert not run_walk(WALK, model=model, push=LATE, adaptation="location+timing").fell
    monkeypatch.setattr(walk_adapt, "RECOVERY_ERROR", math.inf)
    assert run_walk(WALK, model=model, push=LATE, adaptation="location+timing").fell


# every direction but forward, unpushed: each walk with the largest measured landing's distance from its footstep
# allowed, m (per axis); the torso's displacement and heading change against the plan's are held to
# tests/mujoco/test_walk.py's tolerances for the planned walks.  Measured (landing, torso, heading): backward 6 steps
# 0.038 m, 0.030 m, 0.040 rad; sideways 0.032 m, 0.022 m, 0.045 rad; turning 10 steps 0.065 m, 0.044 m, -0.056 rad
# (mid-walk its heading lags the planned walk's by up to 0.20 rad).  With the nominal step taken as the planned step
# from the measured ankle, the same walks ended 0.052, 0.064 and 0.170 m off, backward 0.220 rad off.
DIRECTIONS = {
    "backward": (WalkSpec(steps=6, step_length=-0.04), LANDING_TOL),
    "left": (WalkSpec(steps=6, step_length=0.0, lateral=0.04), LANDING_TOL),
    "turn-left": (WalkSpec(steps=10, turn=0.3, width=0.13), 0.07),
}


@pytest.fixture(scope="module")
def steered_model():
    return walk_model(hip_yaw=True)


@pytest.mark.parametrize("name", list(DIRECTIONS))
def test_adaptive_walks_in_every_direction_follow_their_plan(steered_model, name):
    spec, landing_tol = DIRECTIONS[name]
    plan = spec.plan()
    result = run_walk(spec, model=steered_model, adaptation="location")
    assert not result.fell and result.steps_taken == spec.steps + 1
    assert np.abs(result.landings - plan.positions[2:]).max() < landing_tol
    planned = 0.5 * (plan.positions[-1] + plan.positions[-2]) - 0.5 * (plan.positions[0] + plan.positions[1])
    moved = result.torso[-1, :2] - result.torso[0, :2]
    assert np.linalg.norm(moved - planned) < 0.05
    heading = np.unwrap(result.heading)
    assert abs(float(heading[-1] - heading[0]) - float(plan.yaw[-1])) < 0.15


def test_a_steered_forward_walk_adapts_and_steers():
    # HipYawPitch free: the adaptive walk steers the feet's heading as run_walk does (measured: -0.028 rad at the end)
    model = walk_model(hip_yaw=True)
    result = run_walk(WalkSpec(steps=4, hip_yaw=True), model=model, adaptation="location")
    assert not result.fell and result.steps_taken == 5
    assert result.heading is not None and result.qpos is not None and result.qpos.shape == (result.t.size, model.nq)
    yaw_hinge = model.jnt_qposadr[model.joint("l_hip_yaw_pitch").id]
    assert np.abs(result.qpos[:, yaw_hinge]).max() > 1e-3  # the heading targets move HipYawPitch
    assert abs(float(result.heading[-1])) < 0.05

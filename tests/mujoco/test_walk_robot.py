"""Which robot walks: NAO's WalkRobot is the walk as it was; an imported robot's is derived from its files and walks."""

import dataclasses
import math
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

mujoco = pytest.importorskip("mujoco")

from biped_balance.control.gait.footsteps import NAO_GAIT  # noqa: E402
from biped_balance.model.nao import DCM_PERIOD, FOOT_HEIGHT, JOINT_TORQUE  # noqa: E402
from biped_balance.model.params import ParameterError  # noqa: E402
from biped_balance.mujoco.humanoid import RobotImportError  # noqa: E402
from biped_balance.mujoco.importer import import_robot  # noqa: E402
from biped_balance.mujoco.nao import nao_mjcf  # noqa: E402
from biped_balance.mujoco.robot import KNEE_SERVO  # noqa: E402
from biped_balance.mujoco.walk import run_walk  # noqa: E402
from biped_balance.mujoco.walk_ik import LEGS, WALK_SERVO, DifferentialIK  # noqa: E402
from biped_balance.mujoco.walk_loop import CROUCH, crouch  # noqa: E402
from biped_balance.mujoco.walk_robot import NAO_LEG, NAO_STANDING_COM, NAO_WALK, robot_walk  # noqa: E402
from biped_balance.mujoco.walk_spec import COM_HEIGHT_RANGE, WalkSpec, robot_spec  # noqa: E402

NAO_JOINTS = {
    "ankle_joints": ("l_ankle_pitch", "r_ankle_pitch"),
    "hip_joints": ("l_hip_pitch", "r_hip_pitch"),
    "knee_joints": ("l_knee_pitch", "r_knee_pitch"),
}
NAO_ROLLS = {"hip_roll_joints": ("l_hip_roll", "r_hip_roll"), "ankle_roll_joints": ("l_ankle_roll", "r_ankle_roll")}


@pytest.fixture(scope="module")
def nao_file(tmp_path_factory):
    """NAO's MJCF with its roll joints, imported as any robot (a [frontal] table), and its walking model."""
    path = tmp_path_factory.mktemp("naowalk") / "nao.xml"
    path.write_text(nao_mjcf(roll=True))
    robot = import_robot(path, **NAO_JOINTS, **NAO_ROLLS, l2=0.33).robot
    model, walker = robot_walk(path, robot)
    return path, robot, model, walker


def test_nao_walk_is_the_walk_as_it_was():
    assert NAO_WALK.legs == LEGS and NAO_WALK.servo == WALK_SERVO == (100.0, 0.5)
    assert NAO_WALK.com_range == COM_HEIGHT_RANGE == (0.23, 0.27) and NAO_WALK.gait == NAO_GAIT
    assert NAO_WALK.period == DCM_PERIOD and NAO_WALK.foot_height == FOOT_HEIGHT
    assert NAO_WALK.crouch == tuple((f"{s}_{j}", a) for s in "lr" for j, a in CROUCH)
    assert NAO_WALK.ankle is None and NAO_WALK.foot_quat is None and NAO_WALK.torso_quat is None
    # NAO's defaults are WalkSpec's own, and its spec carries no robot
    assert robot_spec(NAO_WALK) == WalkSpec() and WalkSpec().robot is None and WalkSpec().walker is NAO_WALK
    assert robot_spec(NAO_WALK, steps=3, step_length=None) == WalkSpec(steps=3)


def test_an_imported_nao_gets_nao_s_joints_crouch_feet_and_gait_by_the_rules(nao_file):
    _, robot, model, w = nao_file
    assert w.legs == LEGS and w.crouch == NAO_WALK.crouch  # NAO's pitch axes are +y: the crouch unsigned
    assert w.feet == ("l_foot", "r_foot") and w.torso == "torso" and w.floor == "_floor"
    assert w.ankle is None and w.foot_quat is None and w.torso_quat is None  # ankle at the foot's origin, level
    assert w.foot_height == pytest.approx(FOOT_HEIGHT, abs=1e-9)
    assert w.hip_yaw is None and w.servo_per_limit and w.servo == KNEE_SERVO
    lam = robot.params.l1 / NAO_LEG
    assert lam == pytest.approx(1.0, abs=1e-9)  # the file's legs are NAO's
    assert w.step_length == pytest.approx(0.04 * lam) and w.gait.step_length == pytest.approx(0.08 * lam)
    assert w.step_time == pytest.approx(0.5 * math.sqrt(lam)) and w.gait.step_time == pytest.approx(0.25)
    assert w.width == pytest.approx(0.1) and w.gait.min_width == pytest.approx(0.088)
    h0 = robot.offsets.com_height
    assert h0 == pytest.approx(NAO_STANDING_COM, abs=1e-3)
    assert w.com_height == pytest.approx(h0 - (NAO_STANDING_COM - 0.26) * lam)
    assert w.com_range == pytest.approx((h0 - (NAO_STANDING_COM - 0.23) * lam, h0 - (NAO_STANDING_COM - 0.27) * lam))
    assert w.period == robot.dcm_period and w.mass == pytest.approx(robot.offsets.total_mass)
    # ten position servos, NAO's 100 N·m/rad at its 3.023 N·m, each saturated at its joint's own limit
    assert model.nu == 10 and set(model.actuator_biastype.tolist()) == {int(mujoco.mjtBias.mjBIAS_AFFINE)}
    limits = np.abs(model.actuator_forcerange[:, 1])
    assert_allclose(limits[[model.actuator(f"{s}_{k}").id for s in "lr" for k in ("ankle", "hip", "knee")]], 3.023)
    assert_allclose(model.actuator_gainprm[:, 0], KNEE_SERVO[0] * limits, rtol=1e-12)
    assert_allclose(model.actuator_gainprm[[model.actuator("l_knee").id], 0], 100.0 * 3.023 / JOINT_TORQUE)
    assert_allclose(-model.actuator_biasprm[:, 2], KNEE_SERVO[1] * limits, rtol=1e-12)


def test_the_imported_nao_walks_on_the_generic_path(nao_file):
    _, _, model, w = nao_file
    spec = robot_spec(w, steps=4)
    assert spec.robot == w and spec.plan().positions.shape[0] == 4 + 3
    result = run_walk(spec, model=model)
    assert not result.fell and result.steps_taken == 5
    assert result.distance == pytest.approx(4 * spec.step_length, abs=0.03)
    assert result.max_torque <= 1.0 + 1e-9  # the servos are clipped at their limits
    assert result.t[1] - result.t[0] == pytest.approx(w.period)
    assert np.nanmax(np.abs(result.landings - result.footsteps[2:])) < 0.03


def test_another_robot_walks_straight_forward_only_within_its_own_ranges(nao_file):
    _, _, _, w = nao_file
    for field, value in (("turn", 0.1), ("lateral", 0.01), ("step_length", -0.02), ("hip_yaw", True)):
        with pytest.raises(ParameterError, match=rf"^{field} must be .* straight forward only"):
            robot_spec(w, **{field: value})
    low, high = w.com_range
    with pytest.raises(ParameterError, match=rf"com_height must be within \[{low:g}, {high:g}\]"):
        robot_spec(w, com_height=high + 0.01)
    with pytest.raises(ParameterError, match="robot must be a WalkRobot"):
        WalkSpec(robot="op3")  # type: ignore[arg-type]


def test_run_walk_refuses_another_robot_without_its_model_or_with_an_adaptation(nao_file):
    _, _, model, w = nao_file
    with pytest.raises(ParameterError, match=r"needs its model \(robot_walk\)"):
        run_walk(robot_spec(w, steps=1))
    with pytest.raises(ParameterError, match="adaptive walk is NAO's"):
        run_walk(robot_spec(w, steps=1), model=model, adaptation="location")


def test_robot_walk_refuses_a_file_without_frontal_or_knees_in_one_line(nao_file):
    path, _, _, _ = nao_file
    sagittal = import_robot(path, **NAO_JOINTS, l2=0.33).robot
    with pytest.raises(RobotImportError, match=r"no \[frontal\] table"):
        robot_walk(path, sagittal)
    kneeless = import_robot(
        path, ankle_joints=NAO_JOINTS["ankle_joints"], hip_joints=NAO_JOINTS["hip_joints"], **NAO_ROLLS, l2=0.33
    ).robot
    with pytest.raises(RobotImportError, match="names no knee joints"):
        robot_walk(path, kneeless)


def test_joints_without_a_range_are_not_clipped_by_the_ik(nao_file, tmp_path):
    path, robot, _, _ = nao_file
    text = path.read_text()
    unlimited = tmp_path / "free.xml"
    # every leg hinge without its range (as the ROBOTIS OP3's file): the IK leaves them unclipped
    unlimited.write_text(re.sub(r'range="[^"]*" limited="true"', 'limited="false"', text))
    model, w = robot_walk(unlimited, robot)
    ik = DifferentialIK(model, robot=w)
    assert not model.jnt_limited[ik.joints].any() and np.all(np.isinf(ik.ranges))
    limited = DifferentialIK(robot_walk(path, robot)[0], robot=w)
    assert np.all(np.isfinite(limited.ranges))


def test_a_foot_whose_origin_is_off_the_ankle_tracks_the_ankle_pitch_anchor(nao_file, tmp_path):
    path = nao_file[0]
    # the ankle-roll bodies 2 cm behind the ankle-pitch axis (as the OP3's): the footsteps are the pitch anchors
    moved = tmp_path / "offset.xml"
    text = path.read_text()
    moved.write_text(
        text.replace('<body name="l_foot">', '<body name="l_foot" pos="-0.02 0 0">').replace(
            '<body name="r_foot">', '<body name="r_foot" pos="-0.02 0 0">'
        )
    )
    offset_robot = import_robot(moved, **NAO_JOINTS, **NAO_ROLLS, l2=0.33).robot
    model, w = robot_walk(moved, offset_robot)
    assert w.ankle is not None
    assert_allclose(w.ankle, [[0.02, 0.0, 0.0], [0.02, 0.0, 0.0]], atol=1e-12)
    spec = robot_spec(w, steps=2)
    ik = DifferentialIK(model, iterations=50, robot=w)
    data = mujoco.MjData(model)
    feet = np.array([[0.0, w.width / 2, w.foot_height], [0.0, -w.width / 2, w.foot_height]])
    ik.set(crouch(model, spec.com_height, w))
    assert ik.solve(np.array([0.0, 0.0, spec.com_height]), feet) < 1e-6
    data.qpos[:] = ik.data.qpos
    mujoco.mj_kinematics(model, data)
    for s, name in enumerate(("l_ankle_pitch", "r_ankle_pitch")):  # the tracked point is the pitch joint's anchor
        assert_allclose(data.xanchor[model.joint(name).id], feet[s], atol=1e-6)
    result = run_walk(spec, model=model)
    assert not result.fell and result.steps_taken == 3


def _yaw_nao_mjcf() -> str:
    """NAO's MJCF with HipYawPitch a vertical hinge per leg, uncoupled: hip yaw joints as a G1's, a T1's, an OP3's."""
    text = nao_mjcf(roll=True, hip_yaw=True)
    text, n = re.subn(r'(name="[lr]_hip_yaw_pitch" type="hinge" axis=)"0 1 -?1(?:\.0)?"', r'\1"0 0 1"', text)
    assert n == 2
    return re.sub(r"<equality>.*?</equality>", "", text)  # one motor for both legs no more


@pytest.fixture(scope="module")
def yaw_file(tmp_path_factory):
    """That robot imported as any robot, its hip yaw joints found in the model, and its steered walking model."""
    path = tmp_path_factory.mktemp("yawwalk") / "yaw.xml"
    path.write_text(_yaw_nao_mjcf())
    robot = import_robot(path, **NAO_JOINTS, **NAO_ROLLS, l2=0.33).robot
    model, walker = robot_walk(path, robot, hip_yaw=True)
    return path, robot, model, walker


def test_hip_yaw_joints_are_found_in_the_model_freed_as_servos_and_steer_every_walk(yaw_file):
    path, robot, model, w = yaw_file
    assert robot.joints.hip_yaw is None  # not recorded: found (vertical hinges above each knee, not the waist)
    assert w.hip_yaw == ("l_hip_yaw_pitch", "r_hip_yaw_pitch") and not w.yaw_coupled and NAO_WALK.yaw_coupled
    welded, same = robot_walk(path, robot)
    assert same == w and welded.nu == 10 and model.nu == 12  # the WalkRobot is one; the steered model has two more
    yaw = [model.actuator(f"{s}_hip_yaw").id for s in "lr"]
    assert_allclose(np.abs(model.actuator_forcerange[yaw, 1]), robot.frontal.hip_torque)  # no limit in the file
    ik = DifferentialIK(model, robot=w)
    assert ik.hip_yaw and ik._coupling is None and len(ik.joints) == 12  # one column per leg, no coupling
    assert robot_spec(w).steered and not robot_spec(w, hip_yaw=False).steered


# Steered walks of the imported robot: 4 steps each (CI's time), as NAO's directions (test_walk.py) are measured.
ROBOT_DIRECTIONS = {  # measured: landings within 9-18 mm of the plan, heading within 0.03-0.08 rad
    "backward": {"step_length": -0.04},
    "sideways": {"step_length": 0.0, "lateral": 0.04},
    "turning": {"turn": 0.3, "width": 0.13},
}


@pytest.mark.parametrize("name", list(ROBOT_DIRECTIONS))
def test_an_imported_robot_with_hip_yaw_walks_backward_sideways_and_turning(yaw_file, name):
    _, _, model, w = yaw_file
    spec = robot_spec(w, steps=4, **ROBOT_DIRECTIONS[name])
    plan = spec.plan()
    result = run_walk(spec, model=model)
    assert not result.fell and result.steps_taken == spec.steps + 1
    assert np.nanmax(np.linalg.norm(result.landings - result.footsteps[2:], axis=1)) < 0.03
    heading = np.unwrap(result.heading)
    assert abs(heading[-1] - heading[0] - float(plan.yaw[-1])) < 0.15
    assert result.max_torque <= 1.0 + 1e-9


def test_a_named_hip_yaw_joint_must_be_a_hinge_of_the_model_and_beats_the_search(yaw_file, nao_file, tmp_path):
    path, robot, _, w = yaw_file

    for names, needle in (
        (("nope", "r_hip_yaw_pitch"), "no joint named 'nope'"),
        (("root", "r_hip_yaw_pitch"), "not a hinge"),
    ):
        bad = dataclasses.replace(robot, joints=dataclasses.replace(robot.joints, hip_yaw=names))
        with pytest.raises(RobotImportError, match=rf"^--hip-yaw-joints: .*{needle}"):
            robot_walk(path, bad)
        with pytest.raises(RobotImportError, match=r"^--hip-yaw-joints: "):
            import_robot(path, **NAO_JOINTS, **NAO_ROLLS, l2=0.33, hip_yaw_joints=names)
    # NAO's own HipYawPitch (45° from vertical) is not found, but named it is (uncoupled here)
    tilted = tmp_path / "tilted.xml"
    tilted.write_text(re.sub(r"<equality>.*?</equality>", "", nao_mjcf(roll=True, hip_yaw=True)))
    assert robot_walk(tilted, import_robot(tilted, **NAO_JOINTS, **NAO_ROLLS, l2=0.33).robot)[1].hip_yaw is None
    named = import_robot(tilted, **NAO_JOINTS, **NAO_ROLLS, l2=0.33, hip_yaw_joints=w.hip_yaw).robot
    assert named.joints.hip_yaw == w.hip_yaw and robot_walk(tilted, named)[1].hip_yaw == w.hip_yaw
    # without hip yaw joints: no steered model, and the walk stays straight forward (the one-line refusal)
    nao_path, nao_robot, _, nao_w = nao_file
    with pytest.raises(RobotImportError, match="has no hip yaw joints to free"):
        robot_walk(nao_path, nao_robot, hip_yaw=True)
    with pytest.raises(ParameterError, match=r"^turn must be 0 for robot .*straight forward only \(no hip yaw joints"):
        robot_spec(nao_w, turn=0.1)

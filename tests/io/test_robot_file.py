"""Robot files: a round trip keeps every number; reading is strict and names the bad key."""

import dataclasses
import math
import tomllib

import pytest

from biped_balance.io.robot_file import (
    JointNames,
    Offsets,
    Provenance,
    RobotFile,
    RobotFileError,
    read_robot,
    robot_to_dict,
    robot_toml,
    write_robot,
)
from biped_balance.model.frontal_params import NAO_FRONTAL
from biped_balance.model.nao import NAO_FOOT, NAO_JOINT_RANGE, NAO_TORQUE_LIMIT, NAO_VELOCITY_LIMIT
from biped_balance.model.params import preset

ROBOT = RobotFile(
    name="nao test",
    params=preset("nao"),
    foot=NAO_FOOT,
    torque_limit=NAO_TORQUE_LIMIT,
    velocity_limit=NAO_VELOCITY_LIMIT,
    joint_range=NAO_JOINT_RANGE,
    dcm_period=0.012,
    armature=(0.09, 0.09),
    offsets=Offsets(leg_com_forward=0.0027, trunk_com_forward=-0.0025, total_mass=5.305),
    joints=JointNames(ankle=("LAnklePitch", "RAnklePitch"), hip=("LHipPitch", "RHipPitch")),
    source=Provenance(file="nao.urdf", sha256="0" * 64, date="2026-12-16", licence="BSD-3-Clause"),
)


WITH_FRONTAL = dataclasses.replace(
    ROBOT,
    frontal=NAO_FRONTAL,
    joints=dataclasses.replace(
        ROBOT.joints, hip_roll=("LHipRoll", "RHipRoll"), ankle_roll=("LAnkleRoll", "RAnkleRoll")
    ),
)


def test_round_trip_keeps_every_number(tmp_path):
    path = write_robot(ROBOT, tmp_path / "nao.toml")
    assert read_robot(path) == ROBOT
    assert ROBOT.frontal is None and "frontal" not in tomllib.loads(path.read_text())
    # no velocity limits and no ranges are written as absent keys and read back as none
    bare = RobotFile(name="bare", params=ROBOT.params, foot=NAO_FOOT, torque_limit=(5.0, 5.0))
    assert read_robot(write_robot(bare, tmp_path / "bare.toml")) == bare
    assert bare.velocity_limit == (math.inf, math.inf) and bare.joint_range is None


def _broken(tmp_path, change):
    doc = robot_to_dict(ROBOT)
    change(doc)
    import tomli_w

    path = tmp_path / "broken.toml"
    path.write_text(tomli_w.dumps(doc))
    return path


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d["params"].update(mass=1.0), r"params: unknown key 'mass'"),
        (lambda d: d.update(colour="red"), r"unknown key 'colour'"),
        (lambda d: d["params"].pop("J2"), r"params: missing key 'J2'"),
        (lambda d: d["params"].update(m1=-1.0), r"m1 \(leg mass\) must be within"),
        (lambda d: d["params"].update(m1="heavy"), r"params.m1 must be a finite number"),
        (lambda d: d["limits"].update(torque=[1.0]), r"limits.torque must be a list of two numbers"),
        (
            lambda d: d["limits"].update(torque=[1.0, 0.0]),
            r"limits.torque must be two numbers within \[0.001, 100000\] N·m",
        ),
        (lambda d: d["limits"].pop("q2_range"), r"both q1_range and q2_range"),
        (lambda d: d["limits"].update(q1_range=[0.1, 0.5]), r"q1_range must satisfy lo < 0 < hi"),
        (lambda d: d["foot"].update(toe=0.0), r"foot toe must be > 0"),
        (lambda d: d["control"].update(dcm_period=2.0), r"dcm_period must be within"),
        (lambda d: d.update(format="other 2"), r"format must be"),
        (lambda d: d["source"].pop("sha256"), r"source: missing key 'sha256'"),
    ],
)
def test_bad_files_name_the_key(tmp_path, change, match):
    with pytest.raises(RobotFileError, match=match) as info:
        read_robot(_broken(tmp_path, change))
    assert "\n" not in str(info.value) and "broken.toml" in str(info.value)


def test_unreadable_and_non_toml_files(tmp_path):
    with pytest.raises(RobotFileError, match="cannot read robot file"):
        read_robot(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(RobotFileError, match="not valid TOML"):
        read_robot(bad)


def test_the_text_is_plain_toml_with_the_14_parameters():
    doc = tomllib.loads(robot_toml(ROBOT))
    assert list(doc["params"]) == list(ROBOT.params.field_names())[:14] and len(doc["params"]) == 14
    # the armature is its own table, and the model's Ja1, Ja2
    assert doc["armature"] == {"ankle": 0.09, "hip": 0.09}
    assert (ROBOT.params.Ja1, ROBOT.params.Ja2) == ROBOT.armature == (0.09, 0.09)
    assert doc["source"]["licence"] == "BSD-3-Clause"


def test_one_armature_in_the_model_and_the_file():
    in_params = dataclasses.replace(ROBOT, params=dataclasses.replace(ROBOT.params, Ja1=0.0, Ja2=0.0))
    assert (in_params.params.Ja1, in_params.params.Ja2) == (0.09, 0.09)  # the table fills the model
    only_model = dataclasses.replace(ROBOT, armature=(0.0, 0.0))
    assert only_model.armature == (0.09, 0.09)  # the model fills the table
    with pytest.raises(RobotFileError, match="differs from params Ja1, Ja2"):
        dataclasses.replace(ROBOT, armature=(0.05, 0.05))


def test_the_frontal_table_round_trips_with_its_joint_names(tmp_path):
    path = write_robot(WITH_FRONTAL, tmp_path / "nao3d.toml")
    got = read_robot(path)
    assert got == WITH_FRONTAL and got.frontal == NAO_FRONTAL
    doc = tomllib.loads(path.read_text())
    assert doc["format"] == "biped-balance robot 1"  # additive: see the module docstring
    assert set(doc["frontal"]) == {f.name for f in dataclasses.fields(NAO_FRONTAL)}
    assert doc["frontal"]["hip_range"] == list(NAO_FRONTAL.hip_range)
    assert doc["joints"]["hip_roll"] == ["LHipRoll", "RHipRoll"]
    # no velocity limit and an unlimited range (a file that gives none) survive as inf
    free = dataclasses.replace(NAO_FRONTAL, ankle_velocity=math.inf, hip_range=(-math.inf, math.inf))
    robot = dataclasses.replace(WITH_FRONTAL, frontal=free)
    assert read_robot(write_robot(robot, tmp_path / "free.toml")).frontal == free


def test_hip_yaw_joints_round_trip_and_are_optional(tmp_path):
    yawed = dataclasses.replace(WITH_FRONTAL, joints=dataclasses.replace(WITH_FRONTAL.joints, hip_yaw=("LYaw", "RYaw")))
    path = write_robot(yawed, tmp_path / "yaw.toml")
    assert read_robot(path) == yawed and tomllib.loads(path.read_text())["joints"]["hip_yaw"] == ["LYaw", "RYaw"]
    assert "hip_yaw" not in tomllib.loads(write_robot(WITH_FRONTAL, tmp_path / "no.toml").read_text())["joints"]


def test_a_frontal_table_with_only_the_required_fields_takes_the_defaults(tmp_path):
    def drop(d):
        for key in ("coulomb", "viscous", "alpha", "g"):
            d["frontal"].pop(key)
        d["frontal"]["leg_mass"] = 1  # an integer is a number

    doc = robot_to_dict(WITH_FRONTAL)
    drop(doc)
    import tomli_w

    path = tmp_path / "short.toml"
    path.write_text(tomli_w.dumps(doc))
    assert read_robot(path).frontal == dataclasses.replace(NAO_FRONTAL, leg_mass=1.0)


def _broken_frontal(tmp_path, change):
    doc = robot_to_dict(WITH_FRONTAL)
    change(doc["frontal"])
    import tomli_w

    path = tmp_path / "broken.toml"
    path.write_text(tomli_w.dumps(doc))
    return path


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda f: f.update(stance=0.1), r"frontal: unknown key 'stance'; allowed: leg_mass, "),
        (lambda f: f.pop("hip_width"), r"frontal: missing key 'hip_width'"),
        (lambda f: f.update(leg_mass=-1.0), r"frontal.leg_mass \(one leg's mass .*\) must be in \[0.001, 10000\] kg"),
        (lambda f: f.update(hip_width="wide"), r"frontal.hip_width .* must be a finite number in m"),
        (lambda f: f.update(ankle_torque=math.inf), r"frontal.ankle_torque .* must be a finite number"),
        (lambda f: f.update(ankle_range=[0.1, 0.5]), r"frontal.ankle_range must satisfy -pi < low < 0 < high < pi"),
        (lambda f: f.update(hip_range=[-0.1]), r"frontal.hip_range must be a \(low, high\) pair"),
        (lambda f: f.update(leg_com=1.0), r"frontal.leg_com must be in \[0, leg_length = 0.2029\] m"),
        (lambda f: f.update(g=0.0), r"frontal.g must equal params.g = 9.81 m/s² \(got 0.0\)"),
        (lambda f: f.update(upper_mass=9999.0), r"frontal masses \(upper_mass \+ 2 leg_mass \+ 2 foot_mass = 10001"),
    ],
)
def test_bad_frontal_tables_name_the_field(tmp_path, change, match):
    with pytest.raises(RobotFileError, match=match) as info:
        read_robot(_broken_frontal(tmp_path, change))
    assert "\n" not in str(info.value) and "broken.toml" in str(info.value)


def test_describe_prints_the_frontal_part_or_says_it_is_absent():
    from biped_balance.io.robot_file import describe

    text = describe(WITH_FRONTAL)
    assert "frontal model (per leg, roll about x) (LHipRoll, RHipRoll; LAnkleRoll, RAnkleRoll):" in text
    assert "upper  3.03009 kg" in text and "hip width 0.1 m" in text and "3.348 N·m, 4.162 rad/s" in text
    assert "frontal model: none in this robot file" in describe(ROBOT)


def test_a_file_written_before_the_frontal_table_still_reads():
    # nao-v5.toml as main shipped it before [frontal] (format "biped-balance robot 1", no roll joints)
    from pathlib import Path

    old = read_robot(Path(__file__).parent / "data" / "nao-v5-format-1.toml")
    assert old.frontal is None and old.joints.hip_roll is None and old.joints.ankle_roll is None
    assert old.name == "nao-v5" and old.params.m1 == 1.3822 and old.torque_limit == (6.046, 6.046)


def test_the_frontal_table_weighs_the_two_link_robot_within_ten_percent():
    from biped_balance.io.robot_file import FRONTAL_MASS_TOLERANCE

    whole = ROBOT.params.m1 + ROBOT.params.m2 + ROBOT.foot.mass  # the two-link model and its feet, kg
    assert FRONTAL_MASS_TOLERANCE == 0.1
    # NAO_FRONTAL weighs the same robot (5.30535 kg against the preset's 5.3054 kg): the upper body takes the excess
    for excess, accepted in ((0.09, True), (-0.09, True), (0.11, False), (-0.11, False)):
        heavier = dataclasses.replace(
            NAO_FRONTAL, upper_mass=NAO_FRONTAL.upper_mass + excess * whole + (whole - NAO_FRONTAL.total_mass)
        )
        assert heavier.total_mass == pytest.approx((1 + excess) * whole, rel=1e-12)
        if accepted:
            assert dataclasses.replace(WITH_FRONTAL, frontal=heavier).frontal == heavier
        else:
            with pytest.raises(RobotFileError, match=r"must be within 10% of params.m1 \+ params.m2 \+ foot.mass"):
                dataclasses.replace(WITH_FRONTAL, frontal=heavier)

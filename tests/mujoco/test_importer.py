"""The importer: a two-link humanoid written here as MJCF and URDF, answer in closed form; NAO re-derived.

Torso (free root, 3 kg) with two arms (0.3 kg each, hanging); each leg: thigh
1 kg, shin 0.5 kg, foot 0.4 kg with a box sole.  Hip at the torso origin, knee
0.3 m below, ankle 0.3 m below the knee.
"""

import math

import pytest
from numpy.testing import assert_allclose

mujoco = pytest.importorskip("mujoco")

from biped_balance.io.robot_file import read_robot, write_robot  # noqa: E402
from biped_balance.mujoco.importer import RobotImportError, import_robot  # noqa: E402

TORSO = (3.0, (0.01, 0.0, 0.2), (0.05, 0.04, 0.03))
ARM = (0.3, (0.0, 0.0, -0.1), (0.0025, 0.0022, 0.0005))
THIGH = (1.0, (0.0, 0.0, -0.15), (0.02, 0.018, 0.005))
SHIN = (0.5, (0.005, 0.0, -0.12), (0.004, 0.0035, 0.001))
FOOT = (0.4, (0.03, 0.0, -0.03), (0.0004, 0.0009, 0.001))
SOLE_POS, SOLE_HALF = (0.03, 0.0, -0.04), (0.1, 0.05, 0.02)
HIP_Y, SHOULDER = 0.1, (0.0, 0.2, 0.3)
THIGH_LEN = SHIN_LEN = 0.3
TORSO_TOP = 0.5
EFFORT = {"hip": 20.0, "knee": 25.0, "ankle": 15.0}
VELOCITY = {"hip": 7.0, "knee": 8.0, "ankle": 6.0}
RANGE = {"hip": (-1.5, 0.5), "knee": (0.0, 2.0), "ankle": (-1.0, 0.8)}
ARMATURE = 0.01
LEGS = ("hip", "knee", "ankle")


def _v(x) -> str:
    return " ".join(repr(float(v)) for v in x)


def _mjcf_inertial(p) -> str:
    m, c, i = p
    return f'<inertial pos="{_v(c)}" mass="{m!r}" diaginertia="{_v(i)}"/>'


def mjcf(
    *, right_thigh_mass: float | None = None, keyframe_shoulder: float | None = None, missing_mesh: bool = False
) -> str:
    """MJCF text; options make it asymmetric, add a keyframe, or reference an absent mesh."""

    def joint(side: str, name: str, axis: str = "0 1 0") -> str:
        lo, hi = RANGE[name]
        return (
            f'<joint name="{side}_{name}" type="hinge" axis="{axis}" range="{lo!r} {hi!r}" limited="true" '
            f'armature="{ARMATURE!r}" actuatorfrcrange="{-EFFORT[name]!r} {EFFORT[name]!r}"/>'
        )

    def leg(side: str, y: float) -> str:
        thigh = THIGH if (side == "l" or right_thigh_mass is None) else (right_thigh_mass, *THIGH[1:])
        return (
            f'<body name="{side}_thigh" pos="0 {y!r} 0">{joint(side, "hip")}'
            f'<joint name="{side}_roll" type="hinge" axis="1 0 0" range="-0.5 0.5"/>{_mjcf_inertial(thigh)}'
            f'<body name="{side}_shin" pos="0 0 {-THIGH_LEN!r}">{joint(side, "knee")}{_mjcf_inertial(SHIN)}'
            f'<body name="{side}_foot" pos="0 0 {-SHIN_LEN!r}">{joint(side, "ankle")}{_mjcf_inertial(FOOT)}'
            f'<geom name="{side}_sole" type="box" pos="{_v(SOLE_POS)}" size="{_v(SOLE_HALF)}" mass="0"/>'
            "</body></body></body>"
        )

    def arm(side: str, y: float) -> str:
        return (
            f'<body name="{side}_arm" pos="{_v((SHOULDER[0], y, SHOULDER[2]))}">'
            f'<joint name="{side}_shoulder" type="hinge" axis="0 1 0"/>{_mjcf_inertial(ARM)}</body>'
        )

    z0 = THIGH_LEN + SHIN_LEN + 0.06
    mesh = '<asset><mesh name="shell" file="absent/shell.stl"/></asset>' if missing_mesh else ""
    shell = '<geom type="mesh" mesh="shell" contype="0" conaffinity="0"/>' if missing_mesh else ""
    key = ""
    if keyframe_shoulder is not None:
        nq = 7 + 2 * 4 + 2
        qpos = [0.0] * nq
        qpos[2], qpos[3] = z0, 1.0
        # joint order: root, l_arm, r_arm, l_hip, l_roll, l_knee, l_ankle, r_...
        qpos[7] = qpos[8] = keyframe_shoulder
        key = f'<keyframe><key name="arms" qpos="{_v(qpos)}"/></keyframe>'
    return (
        '<mujoco model="toy"><compiler angle="radian"/>'
        f"{mesh}<worldbody>"
        f'<body name="torso" pos="0 0 {z0!r}"><freejoint name="root"/>{_mjcf_inertial(TORSO)}'
        f'<geom type="box" pos="0 0 {TORSO_TOP / 2!r}" size="0.1 0.15 {TORSO_TOP / 2!r}" mass="0"/>{shell}'
        f"{arm('l', SHOULDER[1])}{arm('r', -SHOULDER[1])}{leg('l', HIP_Y)}{leg('r', -HIP_Y)}"
        f"</body></worldbody>{key}</mujoco>"
    )


def _urdf_inertial(p) -> str:
    m, c, (ixx, iyy, izz) = p
    return (
        f'<inertial><origin xyz="{_v(c)}"/><mass value="{m!r}"/>'
        f'<inertia ixx="{ixx!r}" iyy="{iyy!r}" izz="{izz!r}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def urdf() -> str:
    """The same robot as URDF (fixed base: MuJoCo's URDF root has no free joint)."""
    links = [
        f'<link name="torso">{_urdf_inertial(TORSO)}<collision><origin xyz="0 0 {TORSO_TOP / 2!r}"/>'
        f'<geometry><box size="0.2 0.3 {TORSO_TOP!r}"/></geometry></collision></link>'
    ]
    joints = []
    for side, s in (("l", 1.0), ("r", -1.0)):
        links.append(f'<link name="{side}_arm">{_urdf_inertial(ARM)}</link>')
        joints.append(
            f'<joint name="{side}_shoulder" type="continuous"><parent link="torso"/><child link="{side}_arm"/>'
            f'<origin xyz="{_v((SHOULDER[0], s * SHOULDER[1], SHOULDER[2]))}"/><axis xyz="0 1 0"/></joint>'
        )
        parent, offset = "torso", (0.0, s * HIP_Y, 0.0)
        for name, child, p in (("hip", "thigh", THIGH), ("knee", "shin", SHIN), ("ankle", "foot", FOOT)):
            geom = ""
            if child == "foot":
                size = _v(2 * h for h in SOLE_HALF)
                geom = f'<collision><origin xyz="{_v(SOLE_POS)}"/><geometry><box size="{size}"/></geometry></collision>'
            links.append(f'<link name="{side}_{child}">{_urdf_inertial(p)}{geom}</link>')
            lo, hi = RANGE[name]
            joints.append(
                f'<joint name="{side}_{name}" type="revolute"><parent link="{parent}"/><child link="{side}_{child}"/>'
                f'<origin xyz="{_v(offset)}"/><axis xyz="0 1 0"/>'
                f'<limit lower="{lo!r}" upper="{hi!r}" effort="{EFFORT[name]!r}" velocity="{VELOCITY[name]!r}"/>'
                "</joint>"
            )
            parent, offset = f"{side}_{child}", (0.0, 0.0, -THIGH_LEN if name == "hip" else -SHIN_LEN)
    return f'<robot name="toy">{"".join(links)}{"".join(joints)}</robot>'


def expected(shoulder: float = 0.0) -> dict[str, float]:
    """The two-link equivalent in closed form (hip at z = 0, arms at ``shoulder`` rad about +y)."""

    def rot(c):  # a point of the arm frame rotated by the shoulder angle about +y
        x, _, z = c
        return (x * math.cos(shoulder) + z * math.sin(shoulder), -x * math.sin(shoulder) + z * math.cos(shoulder))

    # legs: both thighs and shins, positions relative to the hip (x, z)
    leg = [(THIGH, (THIGH[1][0], THIGH[1][2])), (SHIN, (SHIN[1][0], -THIGH_LEN + SHIN[1][2]))] * 2
    ax, az = rot(ARM[1])
    trunk = [(TORSO, (TORSO[1][0], TORSO[1][2]))] + [(ARM, (SHOULDER[0] + ax, SHOULDER[2] + az))] * 2

    def lump(items, rotated_iyy):
        m = sum(p[0] for p, _ in items)
        cx = sum(p[0] * x for p, (x, _) in items) / m
        cz = sum(p[0] * z for p, (_, z) in items) / m
        J = sum(rotated_iyy(p) + p[0] * ((x - cx) ** 2 + (z - cz) ** 2) for p, (x, z) in items)
        return m, cx, cz, J

    m1, x1, z1, J1 = lump(leg, lambda p: p[2][1])
    m2, x2, z2, J2 = lump(trunk, lambda p: p[2][1])  # Iyy is unchanged by a rotation about y
    ankle_z = -(THIGH_LEN + SHIN_LEN)
    foot_m = 2 * FOOT[0]
    return {
        "m1": m1,
        "m2": m2,
        "l1": THIGH_LEN + SHIN_LEN,
        "l2": TORSO_TOP,
        "lc1": z1 - ankle_z,
        "lc2": z2,
        "J1": J1,
        "J2": J2,
        "d1": x1,
        "d2": x2,
        "feet_mass": foot_m,
        "foot_com_x": FOOT[1][0],
        "foot_com_z": FOOT[1][2],
        "toe": SOLE_POS[0] + SOLE_HALF[0],
        "heel": SOLE_HALF[0] - SOLE_POS[0],
        "sole_height": -(SOLE_POS[2] - SOLE_HALF[2]),
        "width": 2 * SOLE_HALF[1],
        "total": m1 + m2 + foot_m,
    }


PAIRS = {"ankle_joints": ("l_ankle", "r_ankle"), "hip_joints": ("l_hip", "r_hip")}
KNEES = {"knee_joints": ("l_knee", "r_knee")}


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def _check_closed_form(robot, want, *, atol=1e-12, armature=ARMATURE):
    p = robot.params
    for key in ("m1", "m2", "l1", "l2", "lc1", "lc2", "J1", "J2"):
        assert_allclose(getattr(p, key), want[key], rtol=0, atol=atol, err_msg=key)
    assert_allclose(robot.offsets.leg_com_forward, want["d1"], rtol=0, atol=atol)
    assert_allclose(robot.offsets.trunk_com_forward, want["d2"], rtol=0, atol=atol)
    f = robot.foot
    got = (f.mass, f.com_x, f.com_z, f.toe, f.heel, f.sole_height, f.width)
    keys = ("feet_mass", "foot_com_x", "foot_com_z", "toe", "heel", "sole_height", "width")
    assert_allclose(got, [want[k] for k in keys], rtol=0, atol=atol)
    # both legs in parallel: torques and armature add; ranges map through q = -theta (axes along +y)
    assert robot.torque_limit == (2 * EFFORT["ankle"], 2 * EFFORT["hip"])
    assert_allclose(robot.armature, (2 * armature, 2 * armature), rtol=0, atol=1e-15)
    (lo1, hi1), (lo2, hi2) = robot.joint_range
    assert (lo1, hi1) == (-RANGE["ankle"][1], -RANGE["ankle"][0])
    assert (lo2, hi2) == (-RANGE["hip"][1], -RANGE["hip"][0])


def test_mjcf_gives_the_closed_form_two_link_equivalent(tmp_path):
    path = _write(tmp_path, "toy.xml", mjcf())
    result = import_robot(path, **PAIRS, **KNEES, pose="zero")
    _check_closed_form(result.robot, expected())
    assert result.robot.velocity_limit == (math.inf, math.inf)  # MJCF has no velocity limits
    assert result.warnings == ()
    assert result.robot.params.g == 9.81 and result.robot.params.c1 == 0.0


def test_urdf_gives_the_same_answer_and_its_velocity_limits(tmp_path):
    path = _write(tmp_path, "toy.urdf", urdf())
    result = import_robot(path, **PAIRS, **KNEES, pose="zero")
    _check_closed_form(result.robot, expected(), armature=0.0)  # URDF has no rotor inertia
    assert result.robot.velocity_limit == (VELOCITY["ankle"], VELOCITY["hip"])


def test_keyframe_pose_moves_the_arms_and_the_trunk_com(tmp_path):
    path = _write(tmp_path, "toy.xml", mjcf(keyframe_shoulder=math.pi / 2))
    zero = import_robot(path, **PAIRS, **KNEES, pose="zero").robot
    posed = import_robot(path, **PAIRS, **KNEES, pose="arms").robot
    want = expected(math.pi / 2)
    for key in ("m2", "lc2", "J2"):
        assert_allclose(getattr(posed.params, key), want[key], rtol=0, atol=1e-12, err_msg=key)
    assert_allclose(posed.offsets.trunk_com_forward, want["d2"], rtol=0, atol=1e-12)
    assert posed.params.lc2 != zero.params.lc2  # arms turned about +y: the trunk CoM rises and moves back
    assert import_robot(path, **PAIRS, pose="keyframe").robot.params == posed.params  # the first keyframe


def test_mass_and_com_height_equal_mujocos_own(tmp_path):
    path = _write(tmp_path, "toy.xml", mjcf(keyframe_shoulder=0.4))
    result = import_robot(path, **PAIRS, **KNEES, pose="arms")
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    root = model.body("torso").id
    assert_allclose(result.total_mass, model.body_mass.sum(), rtol=0, atol=1e-9)
    assert_allclose(result.com, data.subtree_com[root], rtol=0, atol=1e-9)
    sole_z = min(data.geom_xpos[model.geom(g).id][2] - SOLE_HALF[2] for g in ("l_sole", "r_sole"))
    assert_allclose(result.robot.offsets.com_height, data.subtree_com[root][2] - sole_z, rtol=0, atol=1e-9)
    # and the lumped parts add up to the same whole (leg line vertical here)
    r, f = result.robot.params, result.robot.foot
    ankle = result.ankle_point[2]
    com_z = (r.m1 * (ankle + r.lc1) + r.m2 * (ankle + r.l1 + r.lc2) + f.mass * (ankle + f.com_z)) / result.total_mass
    assert_allclose(com_z, data.subtree_com[root][2], rtol=0, atol=1e-9)
    assert_allclose(r.m1 + r.m2 + f.mass, model.body_mass.sum(), rtol=0, atol=1e-9)


def test_bent_knees_measure_along_the_leg_line(tmp_path):
    path = _write(tmp_path, "toy.xml", mjcf())
    straight = import_robot(path, **PAIRS, **KNEES, pose="zero").robot
    bent = import_robot(path, **PAIRS, **KNEES, knee_angle=0.6, pose="zero").robot
    # law of cosines: ankle to hip with the knee bent by 0.6 rad
    assert_allclose(bent.params.l1, 2 * THIGH_LEN * math.cos(0.3), rtol=0, atol=1e-12)
    assert bent.params.m1 == straight.params.m1
    assert abs(bent.offsets.leg_tilt) > 0.1  # with the hip and ankle at zero the leg line leans


def test_missing_meshes_are_dropped_with_a_warning(tmp_path):
    path = _write(tmp_path, "toy.xml", mjcf(missing_mesh=True))
    result = import_robot(path, **PAIRS, **KNEES, pose="zero")
    assert any("mesh" in w for w in result.warnings)
    _check_closed_form(result.robot, expected())


def test_robot_file_round_trip_keeps_every_number(tmp_path):
    result = import_robot(_write(tmp_path, "toy.urdf", urdf()), **PAIRS, **KNEES, pose="zero")
    out = write_robot(result.robot, tmp_path / "toy.toml")
    back = read_robot(out)
    assert back == result.robot
    assert back.source.file == "toy.urdf" and len(back.source.sha256) == 64


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"ankle_joints": ("l_ankle", "nope")}, r"--ankle-joints: no joint named 'nope'"),
        ({"hip_joints": ("l_roll", "r_roll")}, r"'l_roll' is not a pitch joint"),
        ({"hip_joints": ("l_hip", "l_hip")}, r"not 'l_hip' twice"),
        ({"ankle_joints": ("l_hip", "r_hip"), "hip_joints": ("l_ankle", "r_ankle")}, r"is not below"),
        # a knee given as the ankle: the real ankle pitch joint is below it
        (
            {"ankle_joints": ("l_knee", "r_knee")},
            r"'l_knee' is not the last pitch joint above the left sole: the "
            r"pitch joint 'l_ankle' is below it",
        ),
        ({"pose": "crouch"}, r"no keyframes"),
    ],
)
def test_bad_options_are_one_line_errors(tmp_path, options, match):
    path = _write(tmp_path, "toy.xml", mjcf())
    with pytest.raises(RobotImportError, match=match) as info:
        import_robot(path, **(PAIRS | {"pose": "zero"} | options))
    assert "\n" not in str(info.value)


def test_asymmetric_legs_are_refused(tmp_path):
    path = _write(tmp_path, "toy.xml", mjcf(right_thigh_mass=1.2))
    with pytest.raises(RobotImportError, match=r"left/right asymmetry: leg mass"):
        import_robot(path, **PAIRS, pose="zero")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("<mujoco><worldbody><body></mujoco>", r"cannot parse broken.xml"),
        ('<mujoco><worldbody><body name="a"><geom size="0.1"/></body></worldbody></mujoco>', r"no inertial elements"),
    ],
)
def test_broken_or_massless_files_are_refused(tmp_path, text, match):
    with pytest.raises(RobotImportError, match=match):
        import_robot(_write(tmp_path, "broken.xml", text), **PAIRS)


def test_nao_re_derived_through_the_importer(tmp_path):
    from biped_balance.model.nao import NAO_FOOT, NAO_JOINT_RANGE, NAO_TORQUE_LIMIT
    from biped_balance.model.params import preset
    from biped_balance.mujoco.nao import nao_mjcf, nao_model, two_link_equivalent

    path = _write(tmp_path, "nao.xml", nao_mjcf(knee="locked"))
    robot = import_robot(
        path, ankle_joints=("l_ankle_pitch", "r_ankle_pitch"), hip_joints=("l_hip_pitch", "r_hip_pitch"), l2=0.33
    ).robot
    eq = two_link_equivalent(nao_model(knee="locked"))  # the independent lumping by body names
    for key in ("m1", "m2", "l1", "lc1", "lc2", "J1", "J2"):
        assert_allclose(getattr(robot.params, key), eq[key], rtol=0, atol=1e-9, err_msg=key)
    assert_allclose(robot.foot.mass, eq["feet_mass"], rtol=0, atol=1e-9)
    nao = preset("nao")
    # the preset carries 4-5 significant digits of the same numbers; friction is the preset's exactly
    for key, tol in (
        ("m1", 1e-9),
        ("m2", 1e-4),
        ("l1", 1e-9),
        ("lc1", 1e-4),
        ("lc2", 1e-4),
        ("J1", 1e-5),
        ("J2", 1e-4),
    ):
        assert_allclose(getattr(robot.params, key), getattr(nao, key), rtol=0, atol=tol, err_msg=key)
    assert (robot.params.c1, robot.params.c2, robot.params.v1, robot.params.v2) == (nao.c1, nao.c2, nao.v1, nao.v2)
    assert robot.torque_limit == NAO_TORQUE_LIMIT and robot.joint_range == NAO_JOINT_RANGE
    assert_allclose(
        (robot.foot.toe, robot.foot.heel, robot.foot.sole_height, robot.foot.width),
        (NAO_FOOT.toe, NAO_FOOT.heel, NAO_FOOT.sole_height, NAO_FOOT.width),
        rtol=0,
        atol=1e-12,
    )
    # knees servoed instead of welded: the same standing equivalent
    servo = _write(tmp_path, "nao_servo.xml", nao_mjcf())
    knees = {"knee_joints": ("l_knee_pitch", "r_knee_pitch")}
    again = import_robot(
        servo,
        ankle_joints=("l_ankle_pitch", "r_ankle_pitch"),
        hip_joints=("l_hip_pitch", "r_hip_pitch"),
        l2=0.33,
        **knees,
    )
    assert again.robot.params == robot.params

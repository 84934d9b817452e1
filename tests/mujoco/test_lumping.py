"""Lumping a humanoid's bodies into feet, legs and trunk: a tiny MJCF biped whose answer is in closed form.

Torso (fixed, 3 kg) at 1 m; each leg: thigh 1 kg, shin 0.5 kg, foot 0.4 kg, with pitch
joints at the hip (torso origin), knee (0.3 m below) and ankle (0.3 m below the knee).
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

mujoco = pytest.importorskip("mujoco")

from biped_balance.mujoco.humanoid import RobotImportError, StandingModel  # noqa: E402
from biped_balance.mujoco.lumping import body_groups, check_symmetric, lump  # noqa: E402

TORSO = (3.0, (0.01, 0.0, 0.2), (0.05, 0.04, 0.03))
THIGH = (1.0, (0.0, 0.0, -0.15), (0.02, 0.018, 0.005))
SHIN = (0.5, (0.005, 0.0, -0.12), (0.004, 0.0035, 0.001))
FOOT = (0.4, (0.03, 0.0, -0.03), (0.0004, 0.0009, 0.001))
HIP_Z, HIP_Y, LINK = 1.0, 0.1, 0.3


def _inertial(p, quat="1 0 0 0"):
    m, c, i = p
    return f'<inertial pos="{" ".join(map(str, c))}" quat="{quat}" mass="{m}" diaginertia="{" ".join(map(str, i))}"/>'


def _leg(side, y, foot=FOOT):
    return f"""
      <body name="{side}_thigh" pos="0 {y} 0">
        <joint name="{side}_hip" type="hinge" axis="0 1 0"/>{_inertial(THIGH)}
        <body name="{side}_shin" pos="0 0 -{LINK}">
          <joint name="{side}_knee" type="hinge" axis="0 1 0"/>{_inertial(SHIN)}
          <body name="{side}_foot" pos="0 0 -{LINK}">
            <joint name="{side}_ankle" type="hinge" axis="0 1 0"/>{_inertial(foot)}
          </body>
        </body>
      </body>"""


def _standing(*, right_foot=FOOT, joints=None, qpos=None):
    xml = f"""<mujoco><worldbody>
      <body name="torso" pos="0 0 {HIP_Z}">{_inertial(TORSO)}{_leg("l", HIP_Y)}{_leg("r", -HIP_Y, right_foot)}
      </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    if qpos is not None:
        data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    names = joints or {"hip": ("l_hip", "r_hip"), "knee": ("l_knee", "r_knee"), "ankle": ("l_ankle", "r_ankle")}
    ids = {k: (model.joint(a).id, model.joint(b).id) for k, (a, b) in names.items()}
    return StandingModel(model=model, data=data, qpos=data.qpos.copy(), joints=ids, warnings=())


def _closed_form(parts):
    """(mass, CoM x, CoM z, J) of point-located rigid parts (m, (x, z), Iyy), by hand."""
    m = sum(p[0] for p in parts)
    cx = sum(p[0] * p[1][0] for p in parts) / m
    cz = sum(p[0] * p[1][1] for p in parts) / m
    J = sum(p[2] + p[0] * ((p[1][0] - cx) ** 2 + (p[1][1] - cz) ** 2) for p in parts)
    return m, cx, cz, J


# world (x, z) of each CoM at the zero pose
THIGH_W = (THIGH[0], (THIGH[1][0], HIP_Z + THIGH[1][2]), THIGH[2][1])
SHIN_W = (SHIN[0], (SHIN[1][0], HIP_Z - LINK + SHIN[1][2]), SHIN[2][1])
FOOT_W = (FOOT[0], (FOOT[1][0], HIP_Z - 2 * LINK + FOOT[1][2]), FOOT[2][1])
TORSO_W = (TORSO[0], (TORSO[1][0], HIP_Z + TORSO[1][2]), TORSO[2][1])


def test_groups_match_the_closed_form():
    sm = _standing()
    g = body_groups(sm, tol=1e-9)
    name = {sm.model.body(n).id: n for n in ("torso", "l_thigh", "l_shin", "l_foot", "r_thigh", "r_shin", "r_foot")}
    ids = {v: k for k, v in name.items()}
    assert g.feet_sets == [{ids["l_foot"]}, {ids["r_foot"]}]
    assert g.trunk_ids == {ids["torso"]}
    assert set(g.legs.bodies) == {"l_thigh", "l_shin", "r_thigh", "r_shin"}
    assert set(g.feet.bodies) == {"l_foot", "r_foot"}
    assert g.trunk.bodies == ("torso",)
    for group, parts in (
        (g.legs, [THIGH_W, SHIN_W] * 2),
        (g.feet, [FOOT_W] * 2),
        (g.trunk, [TORSO_W]),
    ):
        m, cx, cz, J = _closed_form(parts)
        assert_allclose(group.mass, m, rtol=1e-12)
        assert_allclose(group.com, (cx, 0.0, cz), rtol=1e-12, atol=1e-12)  # mirror-image sides: CoM y = 0
        assert_allclose(group.J, J, rtol=1e-10, atol=1e-14)
    total = g.legs.mass + g.feet.mass + g.trunk.mass
    assert_allclose(total, sum(sm.model.body_mass), rtol=1e-12)  # every body in exactly one group


def test_lump_of_a_union_is_the_parallel_axis_sum_of_its_parts():
    sm = _standing(qpos=[0.3, -0.6, 0.2, -0.1, 0.4, -0.25])
    model, data = sm.model, sm.data
    a = {model.body(n).id for n in ("torso", "l_thigh", "r_shin")}
    b = {model.body(n).id for n in ("l_foot", "r_thigh", "l_shin")}
    la, lb, lab = lump(model, data, a), lump(model, data, b), lump(model, data, a | b)
    assert_allclose(lab.mass, la.mass + lb.mass, rtol=1e-14)
    assert_allclose(lab.com, (la.mass * la.com + lb.mass * lb.com) / lab.mass, rtol=1e-12, atol=1e-14)
    d = la.com - lab.com, lb.com - lab.com
    steiner = la.mass * (d[0][0] ** 2 + d[0][2] ** 2) + lb.mass * (d[1][0] ** 2 + d[1][2] ** 2)
    assert_allclose(lab.J, la.J + lb.J + steiner, rtol=1e-12, atol=1e-14)
    assert lab.bodies == tuple(model.body(i).name for i in sorted(a | b))


def test_pitch_inertia_is_invariant_under_a_rigid_pitch_of_the_group():
    """Bend only at the hip: the leg rotates rigidly about y, so its J and the CoM's distance to the hip stay."""
    straight, bent = _standing(), _standing(qpos=[0.7, 0, 0, 0, 0, 0])
    leg = {straight.model.body(n).id for n in ("l_thigh", "l_shin", "l_foot")}
    s, b = lump(straight.model, straight.data, leg), lump(bent.model, bent.data, leg)
    assert_allclose(b.J, s.J, rtol=1e-12)
    assert_allclose(b.mass, s.mass, rtol=0)
    hip = np.array([0.0, HIP_Y, HIP_Z])
    assert_allclose(np.linalg.norm(b.com - hip), np.linalg.norm(s.com - hip), rtol=1e-12)
    # the CoM turned by 0.7 rad about +y: x' = x cos + z sin, z' = -x sin + z cos (relative to the hip)
    r = s.com - hip
    c, sn = math.cos(0.7), math.sin(0.7)
    assert_allclose(b.com - hip, (c * r[0] + sn * r[2], 0.0, -sn * r[0] + c * r[2]), rtol=1e-12, atol=1e-14)


def test_a_tilted_inertia_contributes_its_world_yy_component():
    """An inertial frame rolled by a about x: world Iyy = Iyy cos^2 a + Izz sin^2 a (a single body: no Steiner)."""
    a = 0.5
    i = (0.03, 0.02, 0.04)
    xml = f"""<mujoco><worldbody><body name="b" pos="0.1 0.2 0.3">
      {_inertial((2.0, (0.0, 0.0, 0.0), i), quat=f"{math.cos(a / 2)} {math.sin(a / 2)} 0 0")}
      </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    g = lump(model, data, {1})
    assert_allclose(g.J, i[1] * math.cos(a) ** 2 + i[2] * math.sin(a) ** 2, rtol=1e-10)
    assert_allclose(g.com, (0.1, 0.2, 0.3), rtol=1e-12)
    assert (g.mass, g.bodies) == (2.0, ("b",))


def test_a_massless_group_lumps_to_zero():
    sm = _standing()
    g = lump(sm.model, sm.data, {0})  # the world body
    assert (g.mass, g.J, g.bodies) == (0.0, 0.0, ("world",))
    assert_allclose(g.com, np.zeros(3), rtol=0, atol=0)


def test_check_symmetric_refuses_over_the_tolerance_only():
    check_symmetric("leg mass (kg)", 1.0, 1.0 + 0.5e-3, 1e-3)
    check_symmetric("leg mass (kg)", 2.0, 1.0, 1.0)  # exactly at the tolerance: accepted
    with pytest.raises(RobotImportError, match=r"leg mass \(kg\) differs by 0\.002 .*left 1, right 1\.002"):
        check_symmetric("leg mass (kg)", 1.0, 1.002, 1e-3)


def test_an_asymmetric_foot_is_refused_naming_it():
    heavy = (0.45, FOOT[1], FOOT[2])
    with pytest.raises(RobotImportError, match=r"left/right asymmetry: foot mass \(kg\)"):
        body_groups(_standing(right_foot=heavy), tol=1e-3)
    body_groups(_standing(right_foot=heavy), tol=0.06)  # within a looser tolerance
    shifted = (FOOT[0], (0.05, 0.0, -0.03), FOOT[2])
    with pytest.raises(RobotImportError, match=r"foot CoM x \(m\)"):
        body_groups(_standing(right_foot=shifted), tol=1e-3)


@pytest.mark.parametrize(
    ("joints", "message"),
    [
        (
            {"hip": ("l_ankle", "r_ankle"), "ankle": ("l_hip", "r_hip")},
            r"the left ankle joint 'l_hip' is not below the left hip joint 'l_ankle'",
        ),
        (
            {"hip": ("l_hip", "r_hip"), "ankle": ("l_knee", "r_knee")},
            r"--ankle-joints: 'l_knee' is not the last pitch joint above the left sole: the pitch joint 'l_ankle'",
        ),
        ({"hip": ("l_hip", "l_hip"), "ankle": ("l_ankle", "l_ankle")}, r"--hip-joints: .* share bodies"),
    ],
)
def test_joints_out_of_place_are_refused_naming_them(joints, message):
    with pytest.raises(RobotImportError, match=message):
        body_groups(_standing(joints=joints), tol=1e-9)

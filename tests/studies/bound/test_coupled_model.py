"""The coupled bound's model alone: its settings, the torque bounds and the per-foot split of the sagittal load."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.model.contact import ground_reaction, zmp_from_momentum
from biped_balance.model.dynamics import forward_dynamics, friction
from biped_balance.model.frontal import dynamics as frontal_dynamics
from biped_balance.model.frontal import reactions
from biped_balance.model.frontal_params import NAO_FRONTAL
from biped_balance.model.nao import JOINT_TORQUE, NAO_FOOT
from biped_balance.model.params import ParameterError, preset
from biped_balance.studies.bound.coupled_model import CoupledSettings, foot_terms, torque_bounds
from biped_balance.studies.bound.recovery_model import OcpSettings

NAO = preset("nao")
FRONTAL = NAO_FRONTAL
SAGITTAL = OcpSettings()
FOOT = (NAO_FOOT.sole_height, NAO_FOOT.mass, NAO_FOOT.com_x, NAO.g)

# ----------------------------------------------------------------------------- the settings


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"motor_limit": -1.0}, "motor_limit"),
        ({"motor_limit": 0.0}, "motor_limit"),
        ({"motor_limit": math.inf}, "motor_limit"),
        ({"motor_limit": math.nan}, "motor_limit"),
        ({"margin": 0.5}, "margin"),
        ({"margin": -1e-9}, "margin"),
        ({"margin": math.nan}, "margin"),
        ({"max_iter": 0}, "max_iter"),
        ({"max_iter": 2.5}, "max_iter"),
        ({"max_iter": "10"}, "max_iter"),
        ({"max_iter": True}, "max_iter"),
        ({"motor_limit": True}, "motor_limit"),
        ({"backoffs": (0.0,)}, "backoffs"),
        ({"backoffs": (0.5,)}, "backoffs"),
        ({"backoffs": (1e-2, 1e-3)}, "backoffs"),
        ({"backoffs": (1e-3, 1e-3)}, "backoffs"),
        ({"backoffs": [1e-3]}, "backoffs"),
        ({"backoffs": (math.nan,)}, "backoffs"),
        ({"final_tolerance": 0.0}, "final_tolerance"),
        ({"final_tolerance": 0.2}, "final_tolerance"),
        ({"final_tolerance": math.nan}, "final_tolerance"),
        ({"final_tolerance": "0.01"}, "final_tolerance"),
        ({"final_tolerance": True}, "final_tolerance"),
    ],
)
def test_bad_settings_are_refused_in_one_line(kwargs, match):
    with pytest.raises(ParameterError, match=rf"^{match} must be") as err:
        CoupledSettings(**kwargs)
    assert "\n" not in str(err.value)
    assert repr(next(iter(kwargs.values()))) in str(err.value)  # the value given, named


@pytest.mark.parametrize("kind", ["single", "step"])
def test_only_both_soles_side_by_side_are_a_coupled_stance(kind):
    from biped_balance.model.contact import Stance

    criteria = dataclasses.replace(SAGITTAL.criteria, stance=Stance(kind, step_length=0.05 if kind == "step" else 0.0))
    with pytest.raises(ParameterError, match=rf"^sagittal.criteria.stance must be double.*got {kind}"):
        CoupledSettings(sagittal=dataclasses.replace(SAGITTAL, criteria=criteria))


def test_the_range_ends_are_accepted():
    for kwargs in (
        {"motor_limit": None},
        {"motor_limit": 1e-9},
        {"margin": 0.0},
        {"margin": 0.4999},
        {"max_iter": 1},
        {"backoffs": ()},
        {"backoffs": (0.4999,)},
    ):
        s = CoupledSettings(**kwargs)
        assert getattr(s, next(iter(kwargs))) == next(iter(kwargs.values()))


def test_the_per_motor_limit_is_capped_by_the_lumped_one():
    assert CoupledSettings().pitch_limit == JOINT_TORQUE
    assert CoupledSettings(motor_limit=None).pitch_limit == SAGITTAL.torque_limit[0]
    assert CoupledSettings(motor_limit=100.0).pitch_limit == SAGITTAL.torque_limit[0]
    weak = OcpSettings(torque_limit=(2.0, 5.0))
    assert CoupledSettings(sagittal=weak).pitch_limit == 2.0  # NAO's 3.023 N·m motor past a 2 N·m ankle
    assert CoupledSettings(sagittal=weak, motor_limit=1.5).pitch_limit == 1.5
    assert CoupledSettings(sagittal=weak, motor_limit=None).pitch_limit == 2.0


# ----------------------------------------------------------------------------- the torque bounds


@pytest.mark.parametrize(
    ("motor_limit", "pitch"),
    [(3.0, 3.0), (None, 5.0), (6.0, 5.0)],  # a motor at most the lumped ankle's 5 N·m
)
def test_the_torque_bounds_are_the_pitch_motors_the_hip_and_the_roll_joints_by_hand(motor_limit, pitch):
    frontal = dataclasses.replace(FRONTAL, ankle_torque=2.5, hip_torque=4.0)  # unequal: the order shows
    s = CoupledSettings(sagittal=OcpSettings(torque_limit=(5.0, 7.0)), motor_limit=motor_limit)
    bounds = torque_bounds(frontal, s)
    assert bounds.shape == (7,) and bounds.dtype == np.float64
    assert_allclose(bounds, [pitch, pitch, 7.0, 2.5, 2.5, 4.0, 4.0], rtol=0, atol=0)


def test_naos_torque_bounds():
    """NAO: two AnklePitch motors of 3.023 N·m, the lumped hip 2 x 3.023, four roll joints of 3.348 N·m."""
    bounds = torque_bounds(FRONTAL, CoupledSettings())
    assert_allclose(bounds, [3.023, 3.023, 6.046, 3.348, 3.348, 3.348, 3.348], rtol=1e-12, atol=0)


# ----------------------------------------------------------------------------- the per-foot split

# By hand: a 50 N load on frontal reactions of 24 N and 16 N (40 N: scale 1.25), 5 N forward, 2 N and -1 N
# sideways; the soles 4 cm below the ankles, 0.6 kg of feet 2 cm ahead of them, g = 10; motors 0.5, -0.2 N·m.
HAND = {
    "fx": 5.0,
    "fz": 50.0,
    "frontal": (2.0, -1.0, 24.0, 16.0),
    "pitch_net": (0.5, -0.2),
    "foot": (0.04, 0.6, 0.02, 10.0),
}


def test_foot_terms_by_hand():
    load_l, load_r, fx_l, fx_r, fy_l, fy_r, mom_l, mom_r = foot_terms(**HAND)
    assert_allclose([load_l, load_r], [30.0, 20.0], rtol=1e-15)  # 1.25 x (24, 16)
    assert_allclose([fx_l, fx_r], [3.0, 2.0], rtol=1e-15)  # 5 N shared as the loads
    assert_allclose([fy_l, fy_r], [2.5, -1.25], rtol=1e-15)  # the frontal forces, scaled as the loads
    # each foot's pitch balance about its ankle: x_i F_i = -h fx_i + (m_f / 2) g x_f - tau_i
    weight = 0.5 * 0.6 * 10.0 * 0.02  # 0.06 N·m
    assert_allclose(mom_l, -0.04 * 3.0 + weight - 0.5, rtol=1e-14)  # -0.56 N·m
    assert_allclose(mom_r, -0.04 * 2.0 + weight + 0.2, rtol=1e-14)  # 0.18 N·m


def test_the_loads_sum_to_the_total_and_the_load_weighted_cop_is_the_sagittal_one():
    """The lumped sagittal foot by its own statics: x F = -h fx + m_f g x_f - (tau_l + tau_r), x = -7.6 mm."""
    load_l, load_r, fx_l, fx_r, _, _, mom_l, mom_r = foot_terms(**HAND)
    assert_allclose(load_l + load_r, 50.0, rtol=1e-15)
    assert_allclose(fx_l + fx_r, 5.0, rtol=1e-15)
    cop = (-0.04 * 5.0 + 0.6 * 10.0 * 0.02 - (0.5 - 0.2)) / 50.0
    assert_allclose(cop, -0.0076, rtol=1e-12)
    x_l, x_r = mom_l / load_l, mom_r / load_r  # each foot's CoP, m ahead of its ankle
    assert_allclose((x_l * load_l + x_r * load_r) / (load_l + load_r), cop, rtol=1e-12)


def test_foot_terms_work_elementwise_on_arrays():
    rng = np.random.default_rng(11)
    n = 6
    fx, fz = rng.uniform(-10, 10, n), rng.uniform(20, 80, n)
    frontal = (rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(5, 40, n), rng.uniform(5, 40, n))
    pitch = (rng.uniform(-3, 3, n), rng.uniform(-3, 3, n))
    out = np.array(foot_terms(fx, fz, frontal, pitch, FOOT))
    assert out.shape == (8, n)
    for i in range(n):
        one = foot_terms(fx[i], fz[i], tuple(f[i] for f in frontal), (pitch[0][i], pitch[1][i]), FOOT)
        assert_allclose(out[:, i], one, rtol=1e-15, atol=0)
    assert_allclose(out[0] + out[1], fz, rtol=1e-14)
    assert_allclose(out[0] / out[1], frontal[2] / frontal[3], rtol=1e-14)


def test_foot_terms_take_casadi_symbols():
    """The NLP builds it on CasADi symbols: the same numbers once evaluated."""
    ca = pytest.importorskip("casadi")
    fx, fz = ca.SX.sym("fx"), ca.SX.sym("fz")
    fr = ca.SX.sym("fr", 4)
    pn = ca.SX.sym("pn", 2)
    terms = foot_terms(fx, fz, (fr[0], fr[1], fr[2], fr[3]), (pn[0], pn[1]), HAND["foot"])
    f = ca.Function("f", [fx, fz, fr, pn], [ca.vertcat(*terms)])
    got = np.array(f(HAND["fx"], HAND["fz"], HAND["frontal"], HAND["pitch_net"])).ravel()
    assert_allclose(got, foot_terms(**HAND), rtol=1e-15, atol=0)


def test_per_foot_sagittal_cop_by_hand_statics():
    """At rest, upright: the hip-roll torques shift 4 tau_h / w of load; each foot's CoP from its own statics."""
    tau_h, pitch = 0.8, (1.2, -0.4)
    roll = np.array([tau_h, tau_h, tau_h, tau_h])  # ankles = hips: Q = 0, at rest
    r = reactions(np.zeros(2), roll, FRONTAL, foot=NAO_FOOT)
    weight = FRONTAL.total_mass * FRONTAL.g
    fz = ground_reaction(np.zeros(4), np.zeros(2), NAO, NAO_FOOT)[1]
    load_l, load_r, fx_l, fx_r, _, _, mom_l, mom_r = foot_terms(
        0.0, fz, (r.fy[0], r.fy[1], r.fz[0], r.fz[1]), pitch, FOOT
    )
    # the pelvis's moment balance: (w/2)(R_L - R_R) = 2 tau_h, the rest of the weight shared equally;
    # the feet carry the sagittal model's weight (its lumped masses total 5e-5 kg more than the frontal's)
    scale = fz / weight
    assert abs(scale - 1) < 1e-5
    np.testing.assert_allclose(load_l - load_r, scale * 4 * tau_h / FRONTAL.hip_width, rtol=1e-10)
    np.testing.assert_allclose(load_l + load_r, fz, rtol=1e-12)
    assert fx_l == fx_r == 0.0
    # foot i's pitch moment about its ankle: -x_i F_i + (m_f / 2) g x_f - tau_i = 0
    for mom, load, tau in ((mom_l, load_l, pitch[0]), (mom_r, load_r, pitch[1])):
        x = (0.5 * NAO_FOOT.mass * NAO.g * NAO_FOOT.com_x - tau) / load
        np.testing.assert_allclose(mom / load, x, rtol=1e-12)


def test_the_feet_together_give_both_planes_zmp_by_momentum():
    """In motion: the two feet's combined CoP is each plane's ZMP from the bodies' momentum rates."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        xs = rng.uniform(-1, 1, 4) * [0.2, 0.3, 1.0, 1.0]
        tau_l, tau_r, tau_h = rng.uniform(-3, 3, 3)
        ddq = forward_dynamics(xs, [tau_l + tau_r, tau_h], NAO)[2:]
        fx, fz = ground_reaction(xs, ddq, NAO, NAO_FOOT)
        share = 0.5 * friction(xs[2:], NAO)[0]
        xf = rng.uniform(-1, 1, 2) * [0.2, 0.5]
        roll = rng.uniform(-0.2, 0.2, 4)
        r = reactions(xf, roll, FRONTAL, foot=NAO_FOOT)
        assert np.all(r.fz > 0)  # both feet loaded: each has a CoP
        load_l, load_r, fx_l, fx_r, fy_l, fy_r, mom_l, mom_r = foot_terms(
            fx, fz, (r.fy[0], r.fy[1], r.fz[0], r.fz[1]), (tau_l - share, tau_r - share), FOOT
        )
        np.testing.assert_allclose(load_l + load_r, fz, rtol=1e-12)
        np.testing.assert_allclose(fx_l + fx_r, fx, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(load_l / load_r, r.fz[0] / r.fz[1], rtol=1e-12)
        np.testing.assert_allclose(np.divide([fy_l, fy_r], [load_l, load_r]), r.fy / r.fz, rtol=1e-12)
        zmp_x = zmp_from_momentum(xs, ddq, NAO, NAO_FOOT)
        np.testing.assert_allclose((mom_l + mom_r) / fz, zmp_x, rtol=1e-9, atol=1e-12)
        # the frontal ZMP from momentum: legs (rotating, about -x) and the upper body (translating)
        p, (th, w) = FRONTAL, xf
        dd = frontal_dynamics(xf, roll, p)[1]
        s, c, h = math.sin(th), math.cos(th), NAO_FOOT.sole_height
        acc = np.array([c * dd - s * w * w, -s * dd - c * w * w])  # d²/dt² of (sin, cos)
        num, den = 0.0, 0.0
        for y0, m, lever, z0 in (
            (0.5 * p.hip_width, p.leg_mass, p.leg_com, h),
            (-0.5 * p.hip_width, p.leg_mass, p.leg_com, h),
            (0.0, p.upper_mass, p.leg_length, h + p.upper_com),
        ):
            y, z = y0 + lever * s, z0 + lever * c
            ay, az = lever * acc
            num += m * (y * (az + p.g) - z * ay)
            den += m * (az + p.g)
        den += 2 * p.foot_mass * p.g  # the static feet, each above its sole's centre
        num -= 2 * p.leg_inertia * dd
        sides = 0.5 * p.hip_width * np.array([1.0, -1.0])
        combined = np.sum((sides + r.cop) * np.array([load_l, load_r])) / (load_l + load_r)
        np.testing.assert_allclose(combined, num / den, rtol=1e-9, atol=1e-12)


def test_each_motor_carries_half_the_friction_and_the_rotor_torque_with_an_armature():
    """With rotor inertia (Ja1 > 0, NAO has none): the feet's moments with each motor's share
    (``_pitch_share``) sum to the lumped model's CoP, ``cop_from_foot_wrench`` (its ``tau1 - f1 - Ja1 ddq1``)."""
    from biped_balance.model.contact import cop_from_foot_wrench
    from biped_balance.model.dynamics import param_vector
    from biped_balance.studies.bound.coupled_model import _pitch_share

    params = dataclasses.replace(NAO, Ja1=0.02, Ja2=0.01)
    p = param_vector(params)
    rng = np.random.default_rng(7)
    for _ in range(5):
        xs = rng.uniform(-1, 1, 4) * [0.2, 0.3, 1.0, 1.0]
        tau_l, tau_r, tau_h = rng.uniform(-3, 3, 3)
        ddq = forward_dynamics(xs, [tau_l + tau_r, tau_h], params)[2:]
        share = _pitch_share(xs[2], ddq[0], p)
        assert_allclose(2 * share, friction(xs[2:], params)[0] + params.Ja1 * ddq[0], rtol=1e-13)
        fx, fz = ground_reaction(xs, ddq, params, NAO_FOOT)
        r = reactions(np.zeros(2), np.zeros(4), FRONTAL, foot=NAO_FOOT)
        load_l, load_r, *_, mom_l, mom_r = foot_terms(
            fx, fz, (r.fy[0], r.fy[1], r.fz[0], r.fz[1]), (tau_l - share, tau_r - share), FOOT
        )
        lumped = cop_from_foot_wrench(xs, [tau_l + tau_r, tau_h], ddq, params, NAO_FOOT)
        assert_allclose((mom_l + mom_r) / (load_l + load_r), lumped, rtol=1e-10, atol=1e-13)

"""Balance quantities: ZMP two ways, static case, capture point, support."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.model.contact import (
    Stance,
    balance_quantities,
    capture_point,
    com_state,
    cop_ankle_bounds,
    cop_from_foot_wrench,
    ground_reaction,
    link_kinematics,
    zmp_from_momentum,
)
from biped_balance.model.dynamics import forward_dynamics
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import ParameterError, preset

NAO = preset("nao")


def _states(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.6, 0.6, (n, 4)) * [1, 1, 3, 3], rng.uniform(-4, 4, (n, 2))


# armature and point masses at the link ends: the rotor's reaction stays in its joint
ARMATURE = dataclasses.replace(NAO, J1=0.0, lc1=NAO.l1, Ja1=0.02, Ja2=0.01)


@pytest.mark.parametrize("params", [NAO, ARMATURE], ids=["nao", "armature"])
@pytest.mark.parametrize("push", [0.0, 15.0])
def test_zmp_by_momentum_equals_cop_by_foot_wrench(push, params):
    x, u = _states(200, seed=5)
    force = np.full(200, push)
    bq = balance_quantities(x, u, params, push_force=force, push_height=0.3)
    assert_allclose(bq.zmp, bq.cop, rtol=0, atol=1e-12)


def test_routes_disagree_when_accelerations_are_not_the_dynamics():
    # The agreement is a real check: perturb the accelerations and it breaks.
    x, u = _states(10, seed=6)
    ddq = forward_dynamics(x, u, NAO)[:, 2:]
    zmp = zmp_from_momentum(x, ddq + 0.1, NAO)
    cop = cop_from_foot_wrench(x, u, ddq + 0.1, NAO)
    assert np.abs(zmp - cop).min() > 1e-4


def test_static_case_zmp_is_the_com_projection():
    massless = dataclasses.replace(NAO_FOOT, mass=0.0)
    for q1, q2 in [(0.0, 0.0), (0.05, -0.1), (-0.03, 0.2)]:
        x = np.array([q1, q2, 0.0, 0.0])
        com, _ = com_state(x, NAO)
        # hold the pose: the torques that cancel gravity, so ddq = 0
        from biped_balance.model.dynamics import bias

        u = bias(x, NAO) + np.array([NAO.c1, NAO.c2]) * 0  # dq = 0: no friction
        ddq = forward_dynamics(x, u, NAO)[2:]
        assert_allclose(ddq, 0, atol=1e-12)
        bq = balance_quantities(x, u, NAO, foot=massless)
        assert_allclose(bq.zmp, com[0], atol=1e-12)
        assert_allclose(bq.cop, com[0], atol=1e-12)
        assert_allclose(bq.grf, [0.0, NAO.total_mass * NAO.g], atol=1e-10)
    # with the feet, the CoP is the whole robot's CoM projection at upright
    bq = balance_quantities(np.zeros(4), np.zeros(2), NAO)
    assert_allclose(bq.cop, NAO_FOOT.mass * NAO_FOOT.com_x / (NAO.total_mass + NAO_FOOT.mass), rtol=1e-12)


def test_whole_robot_com_height_matches_the_data_sheet():
    com, _ = com_state(np.zeros(4), NAO)
    total = NAO.total_mass + NAO_FOOT.mass
    z = (com[1] * NAO.total_mass + NAO_FOOT.com_z * NAO_FOOT.mass) / total
    assert_allclose(z, 0.231, atol=1e-3)  # nao-data.md: 0.231 m above the ankle axis


def test_kinematics_velocity_is_the_time_derivative_of_position():
    x, u = _states(5, seed=7)
    h = 1e-6
    xdot = forward_dynamics(x, u, NAO)
    pos_p, _, _ = link_kinematics(x + h * xdot, np.zeros((5, 2)), NAO)
    pos_m, _, _ = link_kinematics(x - h * xdot, np.zeros((5, 2)), NAO)
    _, vel, acc = link_kinematics(x, xdot[:, 2:], NAO)
    assert_allclose((pos_p - pos_m) / (2 * h), vel, rtol=1e-7, atol=1e-9)
    _, vel_p, _ = link_kinematics(x + h * xdot, np.zeros((5, 2)), NAO)
    _, vel_m, _ = link_kinematics(x - h * xdot, np.zeros((5, 2)), NAO)
    assert_allclose((vel_p - vel_m) / (2 * h), acc, rtol=1e-5, atol=1e-6)


def test_capture_point():
    x = np.array([0.0, 0.0, 0.5, 0.0])
    com, vel = com_state(x, NAO)
    omega = math.sqrt(NAO.g / (com[1] + NAO_FOOT.sole_height))
    assert_allclose(capture_point(x, NAO), com[0] + vel[0] / omega, rtol=1e-14)
    assert vel[0] > 0


def test_support_intervals():
    foot = NAO_FOOT
    assert Stance("single").support_interval(foot) == (-0.05, 0.10)
    assert Stance("double").support_interval(foot) == (-0.05, 0.10)
    assert Stance("step", 0.08).support_interval(foot) == pytest.approx((-0.05, 0.18))
    with pytest.raises(ParameterError, match="stance"):
        Stance("kneel")
    with pytest.raises(ParameterError, match="step_length"):
        Stance("double", 0.1)
    with pytest.raises(ParameterError, match="toe"):
        dataclasses.replace(NAO_FOOT, toe=-0.1)


def test_cop_ankle_bounds_put_the_static_cop_on_the_margins():
    lo, hi = cop_ankle_bounds(NAO, margin=0.0)
    for tau, edge in ((lo, NAO_FOOT.toe), (hi, -NAO_FOOT.heel)):
        cop = cop_from_foot_wrench(np.zeros(4), [tau, 0.0], np.zeros(2), NAO)
        # with ddq = 0 imposed, the CoP is exactly on the edge
        assert_allclose(cop, edge, atol=1e-12)


def test_ground_reaction_is_newtons_law():
    x, u = _states(20, seed=8)
    ddq = forward_dynamics(x, u, NAO)[:, 2:]
    _, _, acc = link_kinematics(x, ddq, NAO)
    expected = NAO.m1 * acc[:, 0] + NAO.m2 * acc[:, 1]
    expected[:, 1] += (NAO.total_mass + NAO_FOOT.mass) * NAO.g
    assert_allclose(ground_reaction(x, ddq, NAO), expected, rtol=1e-14)


@pytest.mark.parametrize("length", [5.01, 1e308, -1e-300, math.nan])
def test_a_step_beyond_its_physical_range_is_refused(length):
    from biped_balance.model.contact import MAX_STEP_LENGTH, Stance
    from biped_balance.model.params import ParameterError

    assert Stance("step", MAX_STEP_LENGTH).step_length == MAX_STEP_LENGTH
    with pytest.raises(ParameterError, match=r"step_length must be within \[0, 5\] m"):
        Stance("step", length)

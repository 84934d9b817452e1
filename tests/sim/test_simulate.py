"""Simulation: integrators against each other, batches, falls, hold, errors."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.law import ankle_pd, lqr_controller, lqr_plus_pd, no_control
from biped_balance.control.lqr import lqr
from biped_balance.model.linearize import linearize
from biped_balance.model.params import preset
from biped_balance.sim.grid import SimulationError
from biped_balance.sim.simulate import simulate, simulate_batch

NAO = preset("nao")
# A moderate design (R = 1) keeps the closed loop within RK4's reach at 1 ms.
DESIGN = lqr(linearize(NAO), R=1.0)
LQR = lqr_controller(DESIGN)
COMBINED = lqr_plus_pd(DESIGN, 20.0, 2.0)


def test_expm_matches_rk4_and_solve_ivp_on_the_linear_plant():
    x0 = [0.05, -0.02, 0.0, 0.1]
    kw = dict(duration=2.0, dynamics="linear")
    exact = simulate(NAO, COMBINED, x0, method="expm", dt=5e-4, **kw)
    assert exact.settings["method"] == "expm"
    assert exact.x.shape == (4001, 4) and exact.u.shape == (4001, 2) and exact.t.shape == (4001,)
    ivp = simulate(NAO, COMBINED, x0, method="solve_ivp", rtol=1e-10, atol=1e-12, dt=5e-4, **kw)
    assert_allclose(ivp.x, exact.x, rtol=0, atol=1e-8)
    # RK4 against the exact solution: 4th-order convergence (the friction
    # slope puts a pole at ~-215 rad/s, so |λ| dt = 0.2 at 1 ms).
    fine = np.abs(simulate(NAO, COMBINED, x0, method="rk4", dt=5e-4, **kw).x - exact.x).max()
    coarse = np.abs(simulate(NAO, COMBINED, x0, method="rk4", dt=1e-3, **kw).x - exact.x[::2]).max()
    assert fine < 2e-6
    assert coarse / fine > 12


def test_expm_is_the_matrix_exponential_of_eq_24():
    from scipy.linalg import expm

    lin = linearize(NAO, model="paper")
    design = lqr(lin, R=1e-3)
    x0 = np.array([0.0, 0.35, 0.0, 0.0])
    traj = simulate(
        NAO,
        lqr_controller(design),
        x0,
        duration=2.0,
        dt=0.01,
        dynamics="linear",
        model="paper",
        divergence_limit=math.inf,
    )
    for k in (1, 50, 200):
        assert_allclose(traj.x[k], expm((lin.A - lin.B @ design.K) * traj.t[k]) @ x0, rtol=1e-9, atol=1e-12)


def test_rk4_converges_to_solve_ivp_on_the_nonlinear_plant():
    # Without Coulomb friction the vector field is smooth and RK4 is 4th order.
    p = dataclasses.replace(NAO, c1=0.0, c2=0.0)
    x0 = [0.1, 0.0, 0.0, 0.0]
    ref = simulate(p, COMBINED, x0, duration=2.0, dt=1e-3, method="solve_ivp", rtol=1e-12, atol=1e-13)
    fine = simulate(p, COMBINED, x0, duration=2.0, dt=1e-3, method="rk4")
    coarse = simulate(p, COMBINED, x0, duration=2.0, dt=2e-3, method="rk4")
    err_fine = np.abs(fine.x - ref.x).max()
    err_coarse = np.abs(coarse.x - ref.x[::2]).max()
    assert err_fine < 1e-6
    assert err_coarse / err_fine > 12  # 16 in theory


def test_rk4_with_tanh_coulomb_friction_converges_more_slowly():
    # tanh(50 dq) switches within a few mrad/s: RK4 loses its order where dq
    # crosses zero, so 1 ms gives ~1e-3 rad, not ~1e-7 (measured, see the speed issue).
    x0 = [0.1, 0.0, 0.0, 0.0]
    ref = simulate(NAO, COMBINED, x0, duration=2.0, dt=1e-3, method="solve_ivp", rtol=1e-11, atol=1e-12)
    errors = [
        np.abs(simulate(NAO, COMBINED, x0, duration=2.0, dt=dt, method="rk4").x - ref.x[:: int(dt / 1e-3)]).max()
        for dt in (2e-3, 1e-3)
    ]
    assert errors[1] < 2e-3
    assert errors[0] > errors[1]


def test_batch_equals_single_runs_and_freezes_falls():
    x0 = np.array([[0.02, 0.0, 0.0, 0.0], [0.0, 0.01, 0.0, 0.0], [1.2, 0.0, 0.0, 0.0]])
    batch = simulate_batch(NAO, COMBINED, x0, duration=2.0, dt=1e-3)
    assert batch.x.shape == (3, 2001, 4) and batch.u.shape == (3, 2001, 2) and len(batch) == 3
    for i in range(3):
        single = simulate(NAO, COMBINED, x0[i], duration=2.0, dt=1e-3, method="rk4")
        member = batch.member(i)
        assert_allclose(member.x, single.x, rtol=0, atol=1e-13)
        assert member.metrics.diverged == single.metrics.diverged
    assert math.isnan(batch.event_time[0]) and not math.isnan(batch.event_time[2])
    fell = int(np.searchsorted(batch.t, batch.event_time[2]))
    assert np.all(batch.x[2, fell:] == batch.x[2, fell])
    assert abs(batch.x[2, fell, 0]) > math.pi / 2


def test_a_fall_stops_the_trajectory_and_is_reported():
    traj = simulate(NAO, no_control(), [0.1, 0.0, 0.0, 0.0], duration=5.0, dt=1e-3)
    m = traj.metrics
    assert m.diverged and m.return_time is None
    assert 0 < m.event_time < 5.0
    assert traj.t[-1] == pytest.approx(m.event_time)
    assert np.abs(traj.x[-1, :2]).max() == pytest.approx(math.pi / 2, abs=1e-6)


def test_combined_law_recovers_on_the_nonlinear_robot():
    traj = simulate(NAO, COMBINED, [0.1, 0.0, 0.0, 0.0], duration=10.0, dt=1e-3)
    m = traj.metrics
    assert not m.diverged and m.return_time is not None and m.return_time < 5.0
    assert m.band == pytest.approx(0.002)
    assert np.abs(traj.x[-1, :2]).max() < m.band


def test_zero_order_hold_approaches_continuous_control():
    x0 = [0.05, 0.0, 0.0, 0.0]
    cont = simulate(NAO, COMBINED, x0, duration=2.0, dt=5e-4, method="rk4")
    errs = []
    for period in (4e-3, 2e-3, 1e-3):
        held = simulate(NAO, COMBINED, x0, duration=2.0, dt=5e-4, period=period)
        assert held.settings["method"] == "rk4"
        errs.append(np.abs(held.x - cont.x).max())
    assert errs[0] > errs[1] > errs[2]
    assert errs[1] / errs[2] > 1.5  # first order in the period


def test_rk4_refuses_an_unstable_step():
    stiff = lqr_controller(lqr(linearize(NAO)))  # R = 1e-11: pole ~ 1e7 rad/s
    with pytest.raises(SimulationError, match="too large for RK4"):
        simulate(NAO, stiff, [0.01, 0, 0, 0], duration=1.0, dt=1e-3, method="rk4")
    auto = simulate(NAO, stiff, [0.001, 0, 0, 0], duration=1.0, dt=1e-3)
    assert auto.settings["method"] == "solve_ivp"


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(duration=-1.0), "duration"),
        (dict(dt=0.0), "dt"),
        (dict(duration=1.0, dt=0.3), "multiple"),
        (dict(dynamics="quantum"), "dynamics"),
        (dict(method="euler"), "method"),
        (dict(method="expm"), "expm"),
        (dict(period=0.0015), "period"),
        (dict(period=0.002, method="solve_ivp"), "rk4"),
        (dict(divergence_limit=-1.0), "divergence_limit"),
    ],
)
def test_bad_requests(kwargs, match):
    with pytest.raises(SimulationError, match=match):
        simulate(NAO, COMBINED, [0.01, 0, 0, 0], **{"duration": 1.0, "dt": 1e-3, **kwargs})


def test_bad_initial_state():
    with pytest.raises(SimulationError, match="x0"):
        simulate(NAO, COMBINED, [0.01, 0, 0])
    with pytest.raises(SimulationError, match="finite"):
        simulate(NAO, COMBINED, [np.nan, 0, 0, 0])


def test_torque_limit_is_applied():
    sat = lqr_plus_pd(DESIGN, 20.0, 2.0, torque_limit=[0.5, 0.5])
    traj = simulate(NAO, sat, [0.05, 0.0, 0.0, 0.0], duration=1.0, dt=1e-3)
    assert np.abs(traj.u).max() <= 0.5 + 1e-15
    assert max(traj.metrics.peak_torque) == pytest.approx(0.5)


def test_pd_alone_cannot_hold_a_passive_hip():
    # With the hip free the trunk falls whatever the ankle does.
    traj = simulate(NAO, ankle_pd(20.0, 2.0), [0.0, 0.02, 0.0, 0.0], duration=5.0, dt=1e-3)
    assert traj.metrics.diverged


def test_settings_record_the_run():
    p = dataclasses.replace(NAO, c1=0.01)
    traj = simulate(p, COMBINED, [0.01, 0, 0, 0], duration=1.0, dt=1e-3)
    s = traj.settings
    assert s["params"]["c1"] == 0.01 and s["controller"]["name"] == "lqr+pd"
    assert s["method"] == "solve_ivp" and s["dt"] == 1e-3 and s["duration"] == 1.0


@pytest.mark.parametrize(
    "duration, dt, message",
    [(1e308, 1e-3, r"= inf steps; at most 1e\+08"), (3.0, 1e-300, r"= 3e\+300 steps"), (1e9, 1.0, r"1e\+09 steps")],
)
def test_a_step_count_is_checked_finite_and_capped_before_round(duration, dt, message):
    from biped_balance.sim.grid import SimulationError, hold_steps, step_count, time_grid

    assert step_count(3.0, 1e-3) == 3000
    with pytest.raises(SimulationError, match=message):
        step_count(duration, dt)
    with pytest.raises(SimulationError, match=message):
        time_grid(duration, dt)
    with pytest.raises(SimulationError, match=r"period / dt = 1e\+308 s"):
        hold_steps(1e308, 1e-3)

"""Discrete LQR against python-control on the ZOH model, its DARE, its limit T -> 0 and its errors."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.analysis import DesignError
from biped_balance.control.dlqr import discrete_controller, dlqr
from biped_balance.control.lqr import lqr
from biped_balance.model.linearize import linearize
from biped_balance.model.params import preset

control = pytest.importorskip("control")

DISCRETE_CASES = [
    (name, model, act, r, period)
    for name in ("nao", "paper-mid")
    for model in ("paper", "physical")
    for act in ("hip", "ankle", "ankle+hip")
    for r in (1e-3, 1.0)
    for period in (0.002, 0.01)
]


@pytest.mark.parametrize("name, model, actuation, r, period", DISCRETE_CASES)
def test_dlqr_matches_python_control_on_the_zoh_model(name, model, actuation, r, period):

    lin = linearize(preset(name), model=model, actuation=actuation)
    design = dlqr(lin, period, Q=np.eye(4), R=r)
    act = np.flatnonzero(np.diag(lin.B_N))
    sysd = control.c2d(control.ss(lin.A, lin.B[:, act], np.eye(4), 0), period, method="zoh")
    assert_allclose(design.Ad, sysd.A, rtol=1e-12, atol=1e-14)
    assert_allclose(design.Bd[:, act], sysd.B, rtol=1e-10, atol=1e-14 * np.abs(sysd.B).max())
    K_ref, S_ref, E_ref = control.dlqr(sysd.A, sysd.B, np.eye(4), r * np.eye(act.size))
    assert_allclose(design.K[act], K_ref, rtol=1e-8, atol=1e-10 * np.abs(K_ref).max())
    assert_allclose(design.P, S_ref, rtol=1e-8, atol=1e-10 * np.abs(S_ref).max())
    assert_allclose(np.sort_complex(design.poles), np.sort_complex(E_ref), rtol=1e-8, atol=1e-12)
    assert np.all(design.K[[j for j in range(2) if j not in act]] == 0)


@pytest.mark.parametrize("r", [1e-11, 1e-3, 1.0])
@pytest.mark.parametrize("actuation", ["hip", "ankle+hip"])
def test_dlqr_dare_residual_and_stable_discrete_poles(actuation, r):

    lin = linearize(preset("nao"), actuation=actuation)
    T = 0.01
    design = dlqr(lin, T, R=r)
    act = np.flatnonzero(np.diag(lin.B_N))
    Ad, Bd, P, Ra = design.Ad, design.Bd[:, act], design.P, r * np.eye(act.size)
    # independent residual of the DARE, relative to its largest term
    gain_term = Ad.T @ P @ Bd @ np.linalg.solve(Ra + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    res = Ad.T @ P @ Ad - P - gain_term + np.eye(4)
    assert np.linalg.norm(res) / max(np.linalg.norm(P), np.linalg.norm(gain_term)) < 1e-10
    assert design.riccati_residual < 1e-12
    assert_allclose(design.P, design.P.T, rtol=0, atol=1e-12 * np.abs(P).max())
    assert np.linalg.eigvalsh(design.P).min() > 0
    # closed-loop discrete poles inside the unit circle, and the equivalent s-plane poles
    z = np.linalg.eigvals(Ad - Bd @ design.K[act])
    assert_allclose(np.sort_complex(design.poles), np.sort_complex(z), rtol=1e-12, atol=1e-14)
    assert design.spectral_radius == pytest.approx(np.abs(z).max(), rel=1e-14)
    assert design.spectral_radius < 1.0
    assert_allclose(np.exp(design.equivalent_poles * T), design.poles, rtol=1e-12)
    assert np.all(design.equivalent_poles.real < 0)


@pytest.mark.parametrize("actuation", ["hip", "ankle", "ankle+hip"])
def test_dlqr_converges_to_the_continuous_lqr_at_first_order(actuation):

    lin = linearize(preset("nao"), actuation=actuation)
    K_c = lqr(lin, Q=np.eye(4), R=1.0).K
    periods = 1e-3 / 2.0 ** np.arange(5)
    err = np.array([np.abs(dlqr(lin, T, Q=np.eye(4), R=1.0).K - K_c).max() / np.abs(K_c).max() for T in periods])
    assert np.all(np.diff(err) < 0)
    order = np.log2(err[:-1] / err[1:])  # measured rate: 1 means |K_d - K_c| = O(T)
    assert_allclose(order[-2:], 1.0, atol=0.02)
    assert err[-1] < 1e-3
    # ... and so do the sampled closed-loop poles: log(z) / T -> eig(A - B K_c)
    d = dlqr(lin, periods[-1], Q=np.eye(4), R=1.0)
    s_c = np.sort_complex(np.linalg.eigvals(lin.A - lin.B @ K_c))
    assert_allclose(np.sort_complex(d.equivalent_poles), s_c, rtol=1e-3)


def test_discrete_controller_reproduces_the_sampled_linear_closed_loop():
    from biped_balance.sim.simulate import simulate

    params = preset("nao")
    lin = linearize(params, actuation="ankle+hip")
    T = 0.01
    ctrl = discrete_controller(lin, T, Q=np.eye(4), R=1.0)
    design = dlqr(lin, T, Q=np.eye(4), R=1.0)
    assert ctrl.name == "dlqr" and np.array_equal(ctrl.K, design.K) and not ctrl.saturates
    x0 = np.array([0.05, -0.03, 0.0, 0.1])
    traj = simulate(params, ctrl, x0, duration=1.0, dt=T / 100, dynamics="linear", period=T, method="rk4")
    # x_{k+1} = (Ad - Bd K) x_k exactly at the samples; RK4 with 100 steps a period (|λ| dt = 0.02
    # for the fast friction mode at -203 rad/s) is ~2e-11 off, falling as dt^4
    Phi = design.Ad - design.Bd @ design.K
    x = x0.copy()
    for k in range(1, 101):
        x = Phi @ x
        assert_allclose(traj.x[100 * k], x, rtol=0, atol=1e-10)
    sat = discrete_controller(lin, T, R=1.0, torque_limit=6.0, velocity_limit=[6.4, 6.4])
    assert_allclose(sat.torque_limit, [6.0, 6.0]) and sat.saturates


def test_dlqr_errors():

    lin = linearize(preset("nao"))
    for bad in (0.0, -0.01, math.nan, math.inf):
        with pytest.raises(DesignError, match="period"):
            dlqr(lin, bad)
    with pytest.raises(DesignError, match="R must be positive definite"):
        dlqr(lin, 0.01, R=0.0)
    with pytest.raises(DesignError, match="Q must be positive semi-definite"):
        dlqr(lin, 0.01, Q=[-1, 1, 1, 1])
    p = dataclasses.replace(preset("nao"), g=0.0, c1=0.0, c2=0.0, v1=0.0, v2=0.0)
    with pytest.raises(DesignError, match="not stabilisable"):
        dlqr(linearize(p, actuation="hip"), 0.01)

"""Capture-point / momentum controller: exact constraints at each control instant, and what it recovers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from biped_balance.control import qp
from biped_balance.control.momentum import MomentumPolicy, MomentumSettings, qp2_terms
from biped_balance.control.strategies import StrategySettings, strategy_controller, strategy_law
from biped_balance.model.contact import com_state, foot_wrench_terms
from biped_balance.model.dynamics import accel_terms, param_vector
from biped_balance.model.events import FailureCriteria
from biped_balance.model.params import ParameterError, preset
from biped_balance.model.pushes import Push
from biped_balance.sim.kernel import run_batch
from biped_balance.sim.policy_loop import run_policy_batch

pytest.importorskip("daqp")

NAO = preset("nao")


def _contact(x, u, policy):
    p = tuple(param_vector(NAO).tolist())
    foot = (policy.foot.sole_height, policy.foot.mass, policy.foot.com_x)
    a1, a2 = accel_terms(x[:, 0], x[:, 1], x[:, 2], x[:, 3], u[:, 0], u[:, 1], p)
    return foot_wrench_terms(x[:, 0], x[:, 1], x[:, 2], x[:, 3], a1, a2, u[:, 0], 0.0, p, foot)


def test_torques_keep_cop_and_friction_at_the_control_instant():
    # The CoP of the nonlinear model with the chosen torques, recomputed independently, is inside the
    # tightened foot (and Fx inside the cone) to 1e-9 for states after real pushes.
    policy = MomentumPolicy(NAO)
    rng = np.random.default_rng(7)
    x = np.column_stack(
        [
            rng.uniform(-0.15, 0.15, 200),
            rng.uniform(-0.3, 0.3, 200),
            rng.uniform(-1.5, 1.5, 200),
            rng.uniform(-2, 2, 200),
        ]
    )
    u = policy.torque(x, np.arange(200))
    fx, fz, cop = _contact(x, u, policy)
    lo, hi = policy.cop_bounds
    assert policy.infeasible < 20
    assert np.all(np.abs(u) <= np.asarray(policy.settings.torque_limit) + 1e-12)
    # where the QP was feasible (almost all) the constraints hold to 1e-9
    inside = (cop >= lo - 1e-9) & (cop <= hi + 1e-9) & (np.abs(fx) <= policy.settings.friction_coefficient * fz + 1e-9)
    assert inside.sum() >= 200 - policy.infeasible


def _daqp_torque(policy, x):
    """The law as it was before it was compiled (numpy affine maps, DAQP): the reference; (torques, infeasible)."""
    daqp = qp.import_daqp()
    s, p = policy.settings, policy.params
    pv = tuple(param_vector(p).tolist())
    foot = (policy.foot.sole_height, policy.foot.mass, policy.foot.com_x)
    terms = []
    for u1, u2 in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)):
        a1, a2 = accel_terms(x[:, 0], x[:, 1], x[:, 2], x[:, 3], u1, u2, pv)
        fx, fz, cop = foot_wrench_terms(x[:, 0], x[:, 1], x[:, 2], x[:, 3], a1, a2, u1, 0.0, pv, foot)
        terms.append((fx, fz, cop * fz, a1 + a2))
    fx, fz, num, acc = (np.array([t[i] for t in terms]) for i in range(4))
    mass = p.m1 + p.m2
    com, vel = com_state(x, p)
    omega = np.sqrt(p.g / (com[:, 1] + policy.foot.sole_height))
    fx_des = mass * (-omega * (s.capture_gain * omega * (com[:, 0] + vel[:, 0] / omega) + vel[:, 0]))
    trunk_des = -s.trunk_stiffness * (x[:, 0] + x[:, 1]) - s.trunk_damping * (x[:, 2] + x[:, 3])
    lo, hi = policy.cop_bounds
    mu, umax = s.friction_coefficient, np.asarray(s.torque_limit)
    f_scale, a_scale, w = mass * p.g, p.g / (p.l1 + p.lc2), np.sqrt(s.posture_weight)
    out, bad = np.zeros((x.shape[0], 2)), 0
    for i in range(x.shape[0]):
        fx0, fxu, fz0, fzu = fx[0, i], fx[1:, i] - fx[0, i], fz[0, i], fz[1:, i] - fz[0, i]
        n0, nu, a0, au = num[0, i], num[1:, i] - num[0, i], acc[0, i], acc[1:, i] - acc[0, i]
        rows = np.array([fxu / f_scale, w * au / a_scale])
        target = np.array([(fx_des[i] - fx0) / f_scale, w * (trunk_des[i] - a0) / a_scale])
        H = 2.0 * (rows.T @ rows + s.torque_weight * np.eye(2))
        A = np.array([nu - hi * fzu, lo * fzu - nu, fxu - mu * fzu, -fxu - mu * fzu])
        b = np.array([hi * fz0 - n0, n0 - lo * fz0, mu * fz0 - fx0, mu * fz0 + fx0])
        upper, lower = np.concatenate([umax, b]), np.concatenate([-umax, np.full(4, -1e30)])
        u, _, flag, _ = daqp.solve(H, -2.0 * rows.T @ target, A, upper, lower)
        if flag != 1:
            bad += 1
            u = np.linalg.lstsq(rows, target, rcond=None)[0]
        out[i] = np.clip(u, -umax, umax)
    return out, bad


class _DaqpPolicy(MomentumPolicy):
    """The policy with the reference law and no compiled law: the numpy loop as it ran before."""

    def torque(self, x, members):
        out, bad = _daqp_torque(self, x)
        self.infeasible += bad
        return out

    kernel_law = None  # type: ignore[assignment]


def _states(n, scale, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, 4)) * np.asarray(scale)


@pytest.mark.parametrize("scale", [(0.15, 0.3, 1.5, 2.0), (0.5, 1.0, 8.0, 12.0)])
def test_compiled_law_matches_the_daqp_solution(scale):
    # momentum_terms (every active set of the two-torque QP) against DAQP on the same QP: 1e-8 N·m, and the
    # same infeasible states (the wide states make about a quarter of them infeasible: the fallback is checked)
    policy = MomentumPolicy(NAO)
    x = _states(1500, scale, 3)
    ref, bad = _daqp_torque(policy, x)
    u = policy.torque(x, np.arange(x.shape[0]))
    assert policy.infeasible == bad
    if scale[0] > 0.2:
        assert bad > 100
    assert_allclose(u, ref, rtol=0, atol=1e-8)


def test_qp2_matches_daqp_on_random_qps():
    # random strictly convex two-variable QPs with 8 random rows (about half of them infeasible)
    daqp = qp.import_daqp()
    rng = np.random.default_rng(11)
    solved = 0
    for _ in range(400):
        L = rng.normal(size=(2, 2))
        H = L @ L.T + 0.1 * np.eye(2)
        f = rng.normal(size=2) * 3
        A = rng.normal(size=(8, 2))
        b = rng.normal(size=8)
        u1, u2, ok = qp2_terms(H[0, 0], H[0, 1], H[1, 1], f[0], f[1], tuple(A.ravel()), tuple(b))
        u, _, flag, _ = daqp.solve(H, f, A, b, np.full(8, -1e30))
        assert ok == (flag == 1)
        if ok:
            solved += 1
            assert_allclose([u1, u2], u, rtol=0, atol=1e-8 * (1 + np.abs(u).max()))
    assert 50 < solved < 400


@pytest.mark.parametrize("delay", [0, 2])
def test_compiled_loop_matches_the_numpy_loop(delay):
    # The policy in the compiled kernel (run_policy_batch's default) against the numpy loop with the DAQP law
    # (the path before): identical events and times, states to 1e-9 rad, on pushes that recover and that fail
    # (tip-over, slip, joint range), impulses and force pulses.
    s = StrategySettings()
    policy = strategy_law("capture-point", NAO, s)
    reference = _DaqpPolicy(NAO, policy.settings, foot=policy.foot)
    trunk = NAO.l1 + NAO.lc2
    pushes = [Push("impulse", m, trunk) for m in np.linspace(-1.4, 2.8, 24)]
    pushes += [Push("force", f, trunk, duration=0.05, start=0.1) for f in (-40.0, 30.0, 60.0)]
    x0 = np.zeros((len(pushes), 4))
    x0[::5, 0] = 0.03
    kwargs = dict(duration=3.0, dt=s.dt, period=policy.period, pushes=pushes, criteria=s.criteria, band=s.band)
    got = run_policy_batch(NAO, policy, x0, delay=delay, record=True, **kwargs)
    ref = run_policy_batch(NAO, reference, x0, delay=delay, record=True, **kwargs)
    assert got.infeasible is not None and ref.infeasible is None  # which path ran
    assert_array_equal(got.event, ref.event)
    assert got.event.any() and not got.event.all() and len(set(got.event.tolist())) >= 3
    assert_array_equal(got.event_time, ref.event_time)
    assert_array_equal(got.recovered, ref.recovered)
    assert_allclose(got.return_time, ref.return_time, rtol=0, atol=1e-12)
    assert_allclose(got.x, ref.x, rtol=0, atol=1e-9)
    assert_allclose(got.u, ref.u, rtol=0, atol=1e-7)
    assert_allclose(got.peak_torque, ref.peak_torque, rtol=0, atol=1e-7)
    assert policy.infeasible == int(got.infeasible.sum()) == reference.infeasible
    # the same policy on the numpy loop (compiled=False) runs the same compiled law
    alone = run_policy_batch(NAO, policy, x0, delay=delay, compiled=False, **kwargs)
    assert_array_equal(alone.event, got.event)


def test_recovers_a_push_the_clipped_lqr_cannot():
    # 2.2 N·s forward at the trunk's CoM: the combined LQR tips over the toe, the momentum controller recovers.
    s = StrategySettings()
    trunk = NAO.l1 + NAO.lc2
    push = [Push("impulse", 2.2, trunk)]
    lqr = run_batch(
        NAO,
        strategy_controller("combined", NAO, s),
        np.zeros((1, 4)),
        duration=4.0,
        dt=s.dt,
        pushes=push,
        criteria=s.criteria,
        band=s.band,
    )
    mine = run_policy_batch(
        NAO,
        MomentumPolicy(NAO),
        np.zeros((1, 4)),
        duration=4.0,
        dt=s.dt,
        period=0.01,
        pushes=push,
        criteria=FailureCriteria(),
        band=s.band,
    )
    assert lqr.event[0] != 0
    assert mine.event[0] == 0 and mine.recovered[0]


def test_bad_settings_are_refused():
    with pytest.raises(ParameterError, match="capture_gain"):
        MomentumSettings(capture_gain=0.0)
    with pytest.raises(ParameterError, match="posture_weight"):
        MomentumSettings(posture_weight=2.0)

"""Integrators on plants with closed forms: RK4's step and order, the event cut, expm, solve_ivp, pushes."""

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from numpy.testing import assert_allclose, assert_array_equal

from biped_balance.control.law import Controller, lqr_controller, no_control
from biped_balance.control.lqr import lqr
from biped_balance.model.events import Event, FailureCriteria
from biped_balance.model.linearize import linearize
from biped_balance.model.params import preset
from biped_balance.model.pushes import Push, apply_impulse, generalized_force
from biped_balance.sim.grid import SimulationError, time_grid
from biped_balance.sim.integrators import Pushes, expm_response, first_event, ivp_response, rk4, rk4_update

NAO = preset("nao")
W = 3.0  # rad/s, the test oscillator's frequency


def _criteria(limit=math.inf):
    """Only the divergence test (no foot, no joint range)."""
    return FailureCriteria(foot=None, joint_range=None, divergence_limit=limit)


def _oscillator(x, u):
    """Two decoupled unit-mass oscillators ddq = -W^2 q + u."""
    return np.concatenate([x[..., 2:], -(W**2) * x[..., :2] + u], axis=-1)


def _growth(x, u):
    """dx = x: every component grows as e^t."""
    return np.array(x, dtype=np.float64, copy=True)


def _exact_oscillator(x0, t):
    q0, v0 = x0[:2], x0[2:]
    c, s = np.cos(W * t)[:, None], np.sin(W * t)[:, None]
    return np.hstack([q0 * c + v0 / W * s, -q0 * W * s + v0 * c])


def _run_rk4(f, x0, t, *, controller=None, hold=None, criteria=None, pushes=None):
    return rk4(
        f,
        no_control() if controller is None else controller,
        np.atleast_2d(np.asarray(x0, dtype=np.float64)),
        t,
        hold=hold,
        params=NAO,
        criteria=_criteria() if criteria is None else criteria,
        pushes=pushes,
    )


# --- rk4_update -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("z", [0.1, -0.5, 1.0, -2.0])
def test_rk4_update_is_the_fourth_order_taylor_polynomial_on_a_linear_ode(z):
    lam, h = -1.7, z / -1.7
    x = np.array([1.0, -2.0, 0.5, 3.0])

    def slope(v):
        return lam * v

    out = rk4_update(x, slope(x), h, slope, slope)
    assert_allclose(out, x * (1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24), rtol=1e-14, atol=1e-15)


def test_rk4_update_uses_half_for_the_middle_stages_and_full_for_the_last():
    # slopes independent of the state: the step adds h (k1 + 2 k2 + 2 k3 + k4) / 6
    x = np.zeros(4)
    out = rk4_update(x, np.full(4, 1.0), 0.6, lambda v: np.full(4, 2.0), lambda v: np.full(4, 5.0))
    assert_allclose(out, np.full(4, 0.6 * (1 + 4 + 4 + 5) / 6), rtol=1e-15, atol=0)


# --- rk4 --------------------------------------------------------------------------------------------------


def test_rk4_matches_the_oscillator_and_converges_at_fourth_order():
    x0 = np.array([0.1, -0.05, 0.0, 0.2])
    errors = []
    for dt in (0.02, 0.01):
        t = time_grid(2.0, dt)
        xs, us, code, when = _run_rk4(_oscillator, x0, t)
        assert xs.shape == (1, t.size, 4) and us.shape == (1, t.size, 2)
        assert_array_equal(xs[0, 0], x0)
        assert_array_equal(us, 0.0)
        assert code.tolist() == [0]
        assert np.isnan(when).all()
        errors.append(np.abs(xs[0] - _exact_oscillator(x0, t)).max())
    assert errors[1] < 1e-6
    assert 12 < errors[0] / errors[1] < 20  # 2^4 = 16


def test_rk4_batch_members_are_independent():
    x0 = np.array([[0.1, 0.0, 0.0, 0.0], [0.0, -0.2, 0.3, 0.0], [0.05, 0.05, -0.1, 0.1]])
    t = time_grid(0.5, 0.01)
    xs = _run_rk4(_oscillator, x0, t)[0]
    for i in range(3):
        alone = _run_rk4(_oscillator, x0[i], t)
        assert_allclose(xs[i], alone[0][0], rtol=0, atol=1e-15)


def test_rk4_hold_keeps_the_torque_for_a_period():
    # u = -K x with a stiffening gain; held for 5 steps of 0.01 s
    ctl = Controller(K=np.diag([4.0, 2.0, 0.0, 0.0])[:2], u0=np.zeros(2), torque_limit=np.full(2, np.inf), name="pd")
    x0 = np.array([0.1, -0.1, 0.0, 0.0])
    t = time_grid(0.5, 0.01)
    xs, us, _, _ = _run_rk4(_oscillator, x0, t, controller=ctl, hold=5)
    for k in range(t.size):
        start = k - k % 5
        assert_array_equal(us[0, k], -ctl.K @ xs[0, start])
    # without a hold the torque follows the state at every sample
    xs1, us1, _, _ = _run_rk4(_oscillator, x0, t, controller=ctl)
    assert_allclose(us1[0], -(xs1[0] @ ctl.K.T), rtol=1e-14, atol=1e-15)
    # hold=1: the torque is constant over each step, so the record follows the exact zero-order-hold recursion
    # x_{k+1} = Ad x_k + Bd u_k (independent route: the matrix exponential)
    xh, uh, _, _ = _run_rk4(_oscillator, x0, t, controller=ctl, hold=1)
    a = np.zeros((4, 4))
    a[:2, 2:] = np.eye(2)
    a[2:, :2] = -(W**2) * np.eye(2)
    aug = np.zeros((6, 6))
    aug[:4, :4], aug[2:4, 4:] = a, np.eye(2)
    step = scipy.linalg.expm(aug * 0.01)
    x = x0.copy()
    for k in range(1, t.size):
        x = step[:4, :4] @ x + step[:4, 4:] @ (-ctl.K @ x)
        assert_allclose(xh[0, k], x, rtol=0, atol=1e-7)  # RK4 truncation, ~(3.6 * 0.01)^5 / 120 a step
    assert_allclose(uh[0], -(xh[0] @ ctl.K.T), rtol=1e-14, atol=1e-15)
    # and it differs from the law at every stage by the hold's O(dt) effect
    assert np.abs(xh[0] - xs1[0]).max() > 1e-4


def test_rk4_divergence_is_detected_at_the_first_sample_past_the_limit_and_frozen():
    x0 = np.array([[0.1, 0.0, 0.0, 0.0], [0.01, 0.0, 0.0, 0.0]])
    t = time_grid(3.0, 0.01)
    xs, _, code, when = _run_rk4(_growth, x0, t, criteria=_criteria(1.0))
    assert code.tolist() == [int(Event.DIVERGED), 0]
    # q1 = 0.1 e^t crosses 1 rad at t = ln 10; the event is the first sample past it
    assert math.log(10) < when[0] < math.log(10) + 0.01 + 1e-9
    assert np.isnan(when[1])
    k = round(when[0] / 0.01)
    assert abs(xs[0, k, 0]) > 1.0 >= abs(xs[0, k - 1, 0])
    # frozen from the event on; the other member goes on as 0.01 e^t
    assert_array_equal(xs[0, k:], np.broadcast_to(xs[0, k], xs[0, k:].shape))
    assert_allclose(xs[1, :, 0], 0.01 * np.exp(t), rtol=1e-8, atol=0)


def test_rk4_stops_early_when_every_member_failed():
    t = time_grid(1.0, 0.1)
    xs, _, code, when = _run_rk4(_growth, [2.0, 0.0, 0.0, 0.0], t, criteria=_criteria(1.0))
    assert code.tolist() == [int(Event.DIVERGED)]
    assert when[0] == 0.0
    assert_array_equal(xs[0], np.broadcast_to([2.0, 0.0, 0.0, 0.0], (t.size, 4)))


def test_rk4_overflow_counts_as_diverged():
    def huge(x, u):
        return 1e306 * x

    t = time_grid(0.3, 0.1)
    with np.errstate(over="ignore", invalid="ignore"):
        xs, _, code, when = _run_rk4(huge, [1.0, 0.0, 0.0, 0.0], t)
    assert code.tolist() == [int(Event.DIVERGED)]
    assert when[0] == pytest.approx(0.1, abs=1e-15)
    assert np.isfinite(xs).all()
    assert_array_equal(xs[0, -1], [1.0, 0.0, 0.0, 0.0])


def test_rk4_impulse_lands_on_the_nearest_sample():
    pushes = Pushes.build([Push("impulse", 2.0, 0.3, start=0.104)], NAO)
    t = time_grid(0.3, 0.01)
    xs = _run_rk4(_oscillator, np.zeros(4), t, pushes=pushes)[0]
    # the window of the sample at 0.10 s is [0.095, 0.105): the kick is in the record from there
    assert_array_equal(xs[0, :10], 0.0)
    kicked = apply_impulse(np.zeros((1, 4)), np.array([0.3]), np.array([2.0]), NAO)[0]
    assert_allclose(xs[0, 10], kicked, rtol=1e-14, atol=1e-15)
    assert np.abs(kicked[2:]).min() > 0
    # the state after the kick at 0.10 s is the impulse's, then free motion: compare with the closed form
    assert_allclose(xs[0, 10:], _exact_oscillator(kicked, t[10:] - t[10]), rtol=0, atol=1e-7)


# --- Pushes -----------------------------------------------------------------------------------------------


def test_pushes_build():
    assert Pushes.build([None, None], NAO) is None
    p = Pushes.build([None, Push("force", 5.0, 0.2, duration=0.1, start=0.5), Push("impulse", -1.0, 0.1)], NAO)
    assert p is not None
    assert p.is_force.tolist() == [False, True, False]
    assert_array_equal(p.magnitude, [0.0, 5.0, -1.0])
    assert_array_equal(p.height, [0.0, 0.2, 0.1])
    assert_array_equal(p.start, [0.0, 0.5, 0.0])
    assert_allclose(p.end, [0.0, 0.6, 0.0], rtol=1e-15, atol=0)


def test_pushes_build_refuses_a_push_above_the_body():
    top = NAO.l1 + NAO.l2
    assert Pushes.build([Push("impulse", 1.0, top)], NAO) is not None  # at the top: allowed
    with pytest.raises(SimulationError, match=r"^push height must be within 0 … l1 \+ l2 = .* m \(got "):
        Pushes.build([None, Push("impulse", 1.0, top + 1e-3)], NAO)


def test_pushes_force_acts_in_its_window_only():
    p = Pushes.build([Push("force", 5.0, 0.2, duration=0.1, start=0.5), Push("impulse", 3.0, 0.2, start=0.5)], NAO)
    assert p is not None
    assert p.force(0.49).tolist() == [0.0, 0.0]
    assert p.force(0.5).tolist() == [5.0, 0.0]
    assert p.force(0.55).tolist() == [5.0, 0.0]
    assert p.force(float(p.end[0])).tolist() == [0.0, 0.0]  # [start, end)


def test_pushes_generalized_matches_generalized_force():
    p = Pushes.build([Push("force", 5.0, 0.2, duration=0.1), Push("force", -2.0, 0.3, duration=0.1)], NAO)
    assert p is not None
    x = np.array([[0.1, -0.2, 0.0, 0.0], [0.0, 0.3, 1.0, 0.0]])
    force = np.array([5.0, -2.0])
    out = p.generalized(x, force, NAO)
    assert out.shape == (2, 2)
    for i in range(2):
        assert_allclose(out[i], generalized_force(x[i, :2], p.height[i], force[i], NAO), rtol=1e-14, atol=1e-15)
    # linear in the force
    assert_allclose(p.generalized(x, 2 * force, NAO), 2 * out, rtol=1e-14, atol=1e-15)


def test_pushes_kick_applies_due_impulses_only():
    p = Pushes.build(
        [
            Push("impulse", 2.0, 0.3, start=0.1),
            Push("impulse", 2.0, 0.3, start=0.2),
            Push("force", 2.0, 0.3, duration=0.1, start=0.1),
            Push("impulse", 0.0, 0.3, start=0.1),
        ],
        NAO,
    )
    assert p is not None
    x = np.tile([0.05, -0.05, 0.1, 0.0], (4, 1))
    out = p.kick(x, 0.1, 0.2, NAO)  # [0.1, 0.2): only member 0
    assert_allclose(out[0], apply_impulse(x[0], 0.3, 2.0, NAO), rtol=1e-14, atol=1e-15)
    assert not np.allclose(out[0], x[0])
    assert_array_equal(out[1:], x[1:])
    assert_array_equal(x, np.tile([0.05, -0.05, 0.1, 0.0], (4, 1)))  # input untouched
    assert p.kick(x, 0.3, 0.4, NAO) is x  # nothing due: the same array


# --- expm_response ----------------------------------------------------------------------------------------


def test_expm_response_matches_solve_ivp_of_the_affine_loop():
    lin = linearize(NAO)
    base = lqr_controller(lqr(lin, R=1.0))
    ctl = Controller(K=base.K, u0=np.array([0.5, -0.3]), torque_limit=base.torque_limit, name="lqr+pd")
    x0 = np.array([0.05, -0.02, 0.0, 0.1])
    t = time_grid(1.0, 0.01)
    t_out, x = expm_response(lin, ctl, x0, t)
    assert t_out is t
    assert x.shape == (t.size, 4)
    assert_array_equal(x[0], x0)
    a_cl = lin.A - lin.B_torque @ ctl.K
    b = lin.B_torque @ ctl.u0
    ref = scipy.integrate.solve_ivp(
        lambda _t, z: a_cl @ z + b, (0.0, 1.0), x0, t_eval=t, rtol=1e-11, atol=1e-13, method="Radau"
    )
    assert_allclose(x, ref.y.T, rtol=0, atol=1e-8)
    # fixed point of the affine loop: started there, it stays
    x_star = -np.linalg.solve(a_cl, b)
    assert_allclose(expm_response(lin, ctl, x_star, t)[1], np.tile(x_star, (t.size, 1)), rtol=1e-9, atol=1e-12)


def test_expm_response_is_nan_from_the_overflow_of_an_unstable_loop():
    lin = linearize(NAO)
    t = np.arange(200) * 10.0
    _, x = expm_response(lin, no_control(), np.array([0.01, 0.0, 0.0, 0.0]), t)
    bad = ~np.isfinite(x).all(axis=1)
    assert bad.any() and not bad[0]
    first = int(np.argmax(bad))
    assert bad[first:].all()  # NaN from there on
    assert np.isnan(x[first + 1 :]).all()


# --- first_event -----------------------------------------------------------------------------------------


def test_first_event_without_an_event_keeps_the_record():
    t = np.linspace(0, 1, 11)
    x = np.column_stack([0.1 * t, -0.1 * t, np.zeros((11, 2))])
    u = np.zeros((11, 2))
    t1, x1, u1, event, when = first_event(_oscillator, t, x, u, NAO, _criteria(1.0), None)
    assert event is Event.NONE and when is None
    assert t1 is t and x1 is x and u1 is u


def test_first_event_cuts_at_the_first_sample_past_the_limit():
    t = np.linspace(0, 1, 11)
    x = np.column_stack([2.0 * t, np.zeros((11, 3))])  # |q1| > 1 from t = 0.6
    u = np.zeros((11, 2))
    t1, x1, u1, event, when = first_event(_oscillator, t, x, u, NAO, _criteria(1.0), None)
    assert event is Event.DIVERGED
    assert when == pytest.approx(0.6, abs=1e-15)
    assert t1.shape == (7,) and x1.shape == (7, 4) and u1.shape == (7, 2)
    assert_array_equal(x1, x[:7])


def test_first_event_drops_a_non_finite_sample():
    t = np.linspace(0, 1, 11)
    x = np.zeros((11, 4))
    x[4:] = np.nan
    u = np.zeros((11, 2))
    t1, x1, _, event, when = first_event(_oscillator, t, x, u, NAO, _criteria(), None)
    assert event is Event.DIVERGED
    assert when == pytest.approx(0.4, abs=1e-15)
    assert t1.shape == (4,)
    assert np.isfinite(x1).all()


# --- ivp_response ----------------------------------------------------------------------------------------


def _ivp(f, x0, t, *, pushes=None, limit=math.inf):
    return ivp_response(
        f,
        no_control(),
        np.asarray(x0, dtype=np.float64),
        t,
        rtol=1e-10,
        atol=1e-12,
        ivp_method="LSODA",
        params=NAO,
        pushes=pushes,
        limit=limit,
    )


def test_ivp_response_matches_the_oscillator():
    x0 = np.array([0.1, -0.05, 0.0, 0.2])
    t = time_grid(2.0, 0.05)
    t1, x = _ivp(_oscillator, x0, t)
    assert_array_equal(t1, t)
    assert_allclose(x, _exact_oscillator(x0, t), rtol=0, atol=1e-8)


def test_ivp_response_stops_at_the_fall():
    t = time_grid(3.0, 0.1)
    t1, x = _ivp(_growth, [0.1, 0.0, 0.0, 0.0], t, limit=1.0)
    # q1 = 0.1 e^t reaches 1 rad at ln 10: the record ends with the crossing itself
    assert_allclose(t1[-1], math.log(10), rtol=1e-6, atol=0)
    assert_allclose(x[-1, 0], 1.0, rtol=1e-6, atol=0)
    assert_array_equal(t1[:-1], t[t < math.log(10)])
    assert_allclose(x[:-1, 0], 0.1 * np.exp(t1[:-1]), rtol=1e-8, atol=0)


def test_ivp_response_impulse_equals_free_motion_kicked_at_its_time():
    t = time_grid(1.0, 0.05)
    x0 = np.array([0.05, 0.0, 0.0, 0.0])
    push = Push("impulse", 1.5, 0.25, start=0.3)
    t1, x = _ivp(_oscillator, x0, t, pushes=Pushes.build([push], NAO))
    assert_allclose(t1, t, rtol=0, atol=1e-12)
    # independent route: the closed form to 0.3 s, the impulse, the closed form again
    before = _exact_oscillator(x0, np.array([0.3]))[0]
    after = apply_impulse(before, push.height, push.magnitude, NAO)
    late = t > push.start  # samples strictly after the push carry the kick
    assert_allclose(x[~late], _exact_oscillator(x0, t[~late]), rtol=0, atol=1e-8)
    assert_allclose(x[late], _exact_oscillator(after, t[late] - 0.3), rtol=0, atol=1e-8)

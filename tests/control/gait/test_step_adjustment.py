"""control.gait.step_adjustment: the QP against the nominal gait and an independent solver, its bounds, and
recovery of a lateral DCM offset with adapted steps where fixed steps diverge."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import minimize

from biped_balance.control.gait.footsteps import NAO_GAIT
from biped_balance.control.gait.step_adjustment import (
    NominalStep,
    StanceCop,
    adjust_step,
    nominal_offset,
    simulate_steps,
)
from biped_balance.model.params import ParameterError

OMEGA = math.sqrt(9.81 / 0.26)  # 1/s: NAO's LIP (test_preview.py's CoM height)
NOMINAL = NominalStep(length=0.04, width=0.1, time=0.4)


def test_nominal_offset_is_the_periodic_gaits():
    # one step of the point-foot LIP from the mirrored offset lands on the offset again (eq. 12)
    b = nominal_offset(NOMINAL, omega=OMEGA, swing="left")
    tau = math.exp(OMEGA * NOMINAL.time)
    start = np.array([b[0], -b[1]])  # from the stance foot at the step's start
    u_next = np.array([NOMINAL.length, NOMINAL.width])
    np.testing.assert_allclose(start * tau - u_next, b, atol=1e-15)
    assert b[1] < 0  # the left foot swings: the offset points back to the right, towards the stance side


def test_on_the_nominal_gait_the_qp_returns_the_nominal_step():
    b = nominal_offset(NOMINAL, omega=OMEGA, swing="left")
    stance = np.array([0.2, -0.05])
    dcm = stance + np.array([b[0], -b[1]])
    out = adjust_step(dcm, stance, elapsed=0.0, omega=OMEGA, swing="left", nominal=NOMINAL)
    assert out.exit_flag == 1
    np.testing.assert_allclose(out.footstep, stance + np.array([0.04, 0.1]), atol=1e-9)
    assert out.step_time == pytest.approx(0.4, abs=1e-9)
    np.testing.assert_allclose(out.offset, b, atol=1e-9)


def _qp_cost(z, dcm, stance, elapsed, weights, swing):
    a_u, a_tau, a_b = weights
    sign = 1.0 if swing == "left" else -1.0
    u_nom = stance + np.array([NOMINAL.length, sign * NOMINAL.width])
    b_nom = nominal_offset(NOMINAL, omega=OMEGA, swing=swing)
    tau, u = z[0], z[1:]
    b = stance + (dcm - stance) * math.exp(-OMEGA * elapsed) * tau - u
    tau_nom = math.exp(OMEGA * NOMINAL.time)
    return a_u * np.sum((u - u_nom) ** 2) + a_tau * (tau - tau_nom) ** 2 + a_b * np.sum((b - b_nom) ** 2)


@pytest.mark.parametrize(
    ("push", "elapsed", "swing"),
    [((0.0, 0.02), 0.1, "left"), ((0.03, -0.01), 0.05, "left"), ((0.0, 0.02), 0.2, "right")],
)
def test_the_qp_matches_an_independent_solver_within_the_bounds(push, elapsed, swing):
    weights = (1.0, 1e-3, 1000.0)
    stance = np.array([0.0, 0.05 if swing == "right" else -0.05])
    sign = 1.0 if swing == "left" else -1.0
    dcm = stance + np.array([0.004, sign * 0.008]) + np.asarray(push)
    out = adjust_step(dcm, stance, elapsed=elapsed, omega=OMEGA, swing=swing, nominal=NOMINAL, weights=weights)
    step = out.footstep - stance
    assert -NAO_GAIT.step_length_back - 1e-9 <= step[0] <= NAO_GAIT.step_length + 1e-9
    assert NAO_GAIT.min_width - 1e-9 <= sign * step[1] <= NAO_GAIT.max_width + 1e-9
    assert max(NAO_GAIT.step_time, elapsed) - 1e-9 <= out.step_time <= 0.8 + 1e-9
    # the equality: footstep + offset is where the DCM is at touchdown
    at_touchdown = stance + (dcm - stance) * math.exp(OMEGA * (out.step_time - elapsed))
    np.testing.assert_allclose(out.footstep + out.offset, at_touchdown, atol=1e-9)
    # scipy's SLSQP on the same problem, started from the nominal step
    lateral = (NAO_GAIT.min_width, NAO_GAIT.max_width) if sign > 0 else (-NAO_GAIT.max_width, -NAO_GAIT.min_width)
    bounds = [
        (math.exp(OMEGA * max(NAO_GAIT.step_time, elapsed)), math.exp(OMEGA * 0.8)),
        (stance[0] - NAO_GAIT.step_length_back, stance[0] + NAO_GAIT.step_length),
        (stance[1] + lateral[0], stance[1] + lateral[1]),
    ]
    z0 = np.array([math.exp(OMEGA * 0.4), stance[0] + 0.04, stance[1] + sign * 0.1])
    ref = minimize(_qp_cost, z0, args=(dcm, stance, elapsed, weights, swing), bounds=bounds, method="SLSQP", tol=1e-14)
    assert _qp_cost(np.concatenate([[out.tau], out.footstep]), dcm, stance, elapsed, weights, swing) <= ref.fun + 1e-9
    np.testing.assert_allclose(out.footstep, ref.x[1:], atol=1e-5)
    assert out.tau == pytest.approx(ref.x[0], rel=1e-4)


def test_adapted_steps_recover_a_lateral_dcm_offset_that_fixed_steps_do_not():
    push = (0.0, 0.02)  # m: a lateral push of omega * 0.02 = 0.12 m/s towards the swing side, 0.1 s into the step
    adapted = simulate_steps(steps=10, omega=OMEGA, nominal=NOMINAL, push=push, adapt=True)
    fixed = simulate_steps(steps=10, omega=OMEGA, nominal=NOMINAL, push=push, adapt=False)
    # the adapted walk returns to the nominal offset (within 0.1 mm) and its offset stays bounded throughout
    assert abs(adapted.offsets[-1] - adapted.nominal_offsets[-1]) < 1e-4
    assert adapted.offsets.max() < 0.1
    # fixed steps: the offset grows by tau = e^(omega T) each step
    assert fixed.offsets[-1] > 100.0
    ratio = fixed.offsets[-1] / fixed.offsets[-2]
    assert ratio == pytest.approx(math.exp(OMEGA * NOMINAL.time), rel=1e-2)
    # the first adapted step widens the stance and is shorter than nominal
    first = adapted.footsteps[1] - adapted.footsteps[0]
    assert first[1] > NOMINAL.width + 0.01
    assert adapted.step_times[0] < NOMINAL.time
    assert np.all(np.abs(np.diff(adapted.footsteps[:, 1])) <= NAO_GAIT.max_width + 1e-9)


def test_without_a_push_both_walks_stay_on_the_nominal_gait():
    for adapt in (True, False):
        run = simulate_steps(steps=4, omega=OMEGA, nominal=NOMINAL, adapt=adapt)
        np.testing.assert_allclose(run.offsets, run.nominal_offsets, atol=1e-9)
        np.testing.assert_allclose(run.step_times, 0.4, atol=1e-9)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"elapsed": -0.1}, r"^elapsed must be within \[0, max_step_time = 0.8\] s"),
        ({"max_step_time": 0.2}, r"^max_step_time must be within \[0.25, 10\] s"),
        ({"omega": 0.0}, r"^omega must be within \(0, 100\] 1/s"),
        ({"swing": "up"}, r"^swing must be 'left' or 'right'"),
        ({"weights": (1.0, 0.0, 1.0)}, r"^weights must be three numbers > 0"),
    ],
)
def test_options_are_checked(options, message):
    args = {"elapsed": 0.0, "omega": OMEGA, "swing": "left", "nominal": NOMINAL, **options}
    with pytest.raises(ParameterError, match=message):
        adjust_step([0.0, 0.0], [0.0, -0.05], **args)
    with pytest.raises(ParameterError, match=r"^steps must be an integer"):
        simulate_steps(steps=0, omega=OMEGA, nominal=NOMINAL)
    with pytest.raises(ParameterError, match=r"^push_time must be within"):
        simulate_steps(steps=1, omega=OMEGA, nominal=NOMINAL, push_time=0.5)


# --- the stance CoP as a decision variable (Khadiv et al. 2016) ---------------------------------------------

COP = StanceCop(front=0.03, back=0.02, side=0.015, weight=10.0)


def _bilinear_cost(z, dcm, stance, elapsed, weights, swing, cop):
    """The cost in (tau, u, delta): the CoP offset held until touchdown, the dynamics bilinear in (delta, tau)."""
    a_u, a_tau, a_b = weights
    sign = 1.0 if swing == "left" else -1.0
    u_nom = stance + np.array([NOMINAL.length, sign * NOMINAL.width])
    b_nom = nominal_offset(NOMINAL, omega=OMEGA, swing=swing)
    tau, u, delta = z[0], z[1:3], z[3:5]
    sigma = math.exp(-OMEGA * elapsed) * tau
    p = stance + delta  # the CoP
    xi_t = p + (dcm - p) * sigma  # the LIP's DCM at touchdown
    b = xi_t - u
    q = delta * (sigma - 1.0)
    tau_nom = math.exp(OMEGA * NOMINAL.time)
    return (
        a_u * np.sum((u - u_nom) ** 2)
        + a_tau * (tau - tau_nom) ** 2
        + a_b * np.sum((b - b_nom) ** 2)
        + cop.weight * np.sum(q**2)
    )


@pytest.mark.parametrize(
    ("push", "elapsed", "swing", "max_step_time"),
    [
        ((0.0, 0.02), 0.1, "left", 0.8),  # sideways: the CoP and the step share it
        ((0.03, -0.01), 0.05, "left", 0.8),
        ((0.06, 0.0), 0.15, "right", 0.8),  # a big forward error: the CoP on its front edge, the step saturated
        ((0.03, 0.01), 0.1, "left", 0.4),  # the timing held at 0.4 s (tau fixed)
    ],
)
def test_the_qp_with_the_stance_cop_matches_an_independent_solver(push, elapsed, swing, max_step_time):
    weights = (1.0, 1e-3, 1000.0)
    stance = np.array([0.0, 0.05 if swing == "right" else -0.05])
    sign = 1.0 if swing == "left" else -1.0
    dcm = stance + np.array([0.004, sign * 0.008]) + np.asarray(push)
    limits = NAO_GAIT if max_step_time > 0.4 else dataclasses.replace(NAO_GAIT, step_time=0.4)
    args = {"elapsed": elapsed, "omega": OMEGA, "swing": swing, "nominal": NOMINAL, "weights": weights}
    out = adjust_step(dcm, stance, cop=COP, limits=limits, max_step_time=max_step_time, **args)
    assert out.exit_flag == 1
    # the CoP within its box, and the equality: the LIP about that CoP lands the DCM on footstep + offset
    assert -COP.back - 1e-9 <= out.cop[0] <= COP.front + 1e-9 and abs(out.cop[1]) <= COP.side + 1e-9
    p = stance + out.cop
    np.testing.assert_allclose(
        out.footstep + out.offset, p + (dcm - p) * math.exp(OMEGA * (out.step_time - elapsed)), atol=1e-9
    )
    # SLSQP on the bilinear problem in (tau, u, delta), from several starts
    lateral = (NAO_GAIT.min_width, NAO_GAIT.max_width) if sign > 0 else (-NAO_GAIT.max_width, -NAO_GAIT.min_width)
    bounds = [
        (math.exp(OMEGA * max(limits.step_time, elapsed)), math.exp(OMEGA * max_step_time)),
        (stance[0] - NAO_GAIT.step_length_back, stance[0] + NAO_GAIT.step_length),
        (stance[1] + lateral[0], stance[1] + lateral[1]),
        (-COP.back, COP.front),
        (-COP.side, COP.side),
    ]
    cost_args = (dcm, stance, elapsed, weights, swing, COP)
    best = None
    for tau0 in {bounds[0][0], math.sqrt(bounds[0][0] * bounds[0][1]), bounds[0][1]}:
        for d0 in (0.0, 0.01):
            z0 = np.array([tau0, stance[0] + 0.04, stance[1] + sign * 0.1, d0, -d0])
            ref = minimize(_bilinear_cost, z0, args=cost_args, bounds=bounds, method="SLSQP", tol=1e-15)
            best = ref if best is None or ref.fun < best.fun else best
    z = np.concatenate([[out.tau], out.footstep, out.cop])
    assert _bilinear_cost(z, *cost_args) == pytest.approx(out.cost, rel=1e-9, abs=1e-15)
    assert out.cost <= best.fun + 1e-10
    np.testing.assert_allclose(out.footstep, best.x[1:3], atol=1e-5)
    np.testing.assert_allclose(out.cop, best.x[3:5], atol=1e-4)
    assert out.tau == pytest.approx(best.x[0], rel=1e-4)


def test_the_stance_cop_takes_the_error_first_and_the_step_moves_less():
    stance = np.array([0.0, -0.05])
    b = nominal_offset(NOMINAL, omega=OMEGA, swing="left")
    dcm = stance + np.array([b[0], -b[1]]) + np.array([0.002, 0.0])
    args = {"elapsed": 0.0, "omega": OMEGA, "swing": "left", "nominal": NOMINAL, "max_step_time": 0.4}
    limits = dataclasses.replace(NAO_GAIT, step_time=0.4)
    point = adjust_step(dcm, stance, limits=limits, **args)
    with_cop = adjust_step(
        dcm, stance, limits=limits, cop=StanceCop(front=0.05, back=0.05, side=0.04, weight=1e-3), **args
    )
    np.testing.assert_array_equal(point.cop, np.zeros(2))
    # a cheap CoP absorbs a 2 mm forward error almost whole: the CoP moves ~2 mm ahead, the step hardly moves
    assert with_cop.cop[0] == pytest.approx(0.002, abs=3e-4)
    assert point.footstep[0] - stance[0] > 0.04 + 0.015  # the point foot steps ~ 2 mm x tau (11.7) further
    assert abs(with_cop.footstep[0] - stance[0] - 0.04) < 0.005
    # on the nominal gait both answer the nominal step, the CoP on the ankle
    dcm0 = stance + np.array([b[0], -b[1]])
    nominal = adjust_step(dcm0, stance, limits=limits, cop=COP, **args)
    np.testing.assert_allclose(nominal.footstep, stance + np.array([0.04, 0.1]), atol=1e-9)
    np.testing.assert_allclose(nominal.cop, 0.0, atol=1e-9)


def test_a_stance_cop_box_is_validated():
    with pytest.raises(ParameterError, match="front"):
        StanceCop(front=-0.01, back=0.02, side=0.01)
    with pytest.raises(ParameterError, match="weight"):
        StanceCop(front=0.01, back=0.02, side=0.01, weight=0.0)

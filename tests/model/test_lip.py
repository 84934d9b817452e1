"""N-step capturability: closed forms against a simulated pendulum, the capture point, monotonicity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from biped_balance.model.contact import capture_point
from biped_balance.model.lip import (
    NAO_STEPS,
    StepLimits,
    capture_region,
    com_velocity_per_impulse,
    lip_omega,
    n_step_distance,
    stepping_limits,
)
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import PRESETS, ParameterError
from biped_balance.model.pushes import apply_impulse

NAO = PRESETS["nao"]
TRUNK = NAO.l1 + NAO.lc2


def _lip_steps(xi0: float, omega: float, reach: float, length: float, period: float, n: int) -> float:
    """ICP offset from the last stance ankle after ``n`` steps, by integrating the pendulum itself.

    The CoM starts above the ankle with the velocity of the ICP ``xi0``; each
    step holds the CoP at ``reach`` ahead of the stance ankle for ``period``
    and lands ``length`` ahead of it.
    """
    x, v, ankle = 0.0, xi0 * omega, 0.0
    for _ in range(n):
        cop = ankle + reach
        sol = solve_ivp(
            lambda _t, s, c=cop: [s[1], omega**2 * (s[0] - c)],
            (0.0, period),
            [x, v],
            rtol=1e-12,
            atol=1e-14,
        )
        x, v = sol.y[0, -1], sol.y[1, -1]
        ankle += length
    return x + v / omega - ankle


@pytest.mark.parametrize("support", ["point", "foot", "foot+torque"])
@pytest.mark.parametrize("direction", [1, -1])
def test_one_simulated_step_from_s_n_lands_on_the_landed_region(support: str, direction: int) -> None:
    # From the ICP s_N, one step of the simulated pendulum (CoP at the stance
    # reach, touchdown at the step time, the longest step) leaves the ICP
    # exactly at D_{N-1} from the new ankle: the edge of capture.
    r = capture_region(NAO, direction=direction, support=support)  # type: ignore[arg-type]
    # D_0 = r_1 (just landed), D_1 = max(r_1, s_1)
    for n, landed in ((1, r.landed_reach), (2, max(r.landed_reach, r.stepping[0]))):
        end = _lip_steps(r.stepping[n - 1], r.omega, r.stance_reach, r.step_length, r.step_time, 1)
        assert_allclose(end, landed, atol=1e-6)


def test_two_steps_reach_exactly_the_landed_reach_when_stepping_helps() -> None:
    # Backward (heel binds, no torque loss): stepping helps; after two steps
    # from s_2 the ICP sits at d_0 of the last foot, above s_2 it escapes.
    r = capture_region(NAO, direction=-1, support="foot")
    end = _lip_steps(r.stepping[1], r.omega, r.stance_reach, r.step_length, r.step_time, 2)
    assert_allclose(end, r.landed_reach, atol=1e-6)
    assert _lip_steps(r.stepping[1] * 1.001, r.omega, r.stance_reach, r.step_length, r.step_time, 2) > r.landed_reach
    assert _lip_steps(r.stepping[1] * 0.999, r.omega, r.stance_reach, r.step_length, r.step_time, 2) < r.landed_reach


def test_no_slower_or_shorter_step_captures_beyond_the_one_step_limit() -> None:
    # Optimality of the closed form's step: among later touchdowns and shorter
    # steps, none lands the ICP inside the new foot from above s_1.
    r = capture_region(NAO, direction=1, support="foot")
    xi0 = r.stepping[0] * 1.002
    for period in (r.step_time, r.step_time * 1.2, r.step_time * 1.5):
        for length in (r.step_length, 0.5 * r.step_length, 0.0):
            assert _lip_steps(xi0, r.omega, r.stance_reach, length, period, 1) > r.landed_reach


def test_zero_step_limit_is_the_capture_point_estimate() -> None:
    # P_0: the capture point of model.contact after the toolkit's impulse is at the toe (heel).
    heights = np.array([0.1, NAO.l1, TRUNK, NAO.l1 + NAO.l2])
    for lim in stepping_limits(NAO, heights, support="foot"):
        x = apply_impulse(np.zeros(4), lim.height, lim.direction * lim.impulses[0], NAO)
        edge = NAO_FOOT.toe if lim.direction > 0 else -NAO_FOOT.heel
        assert_allclose(capture_point(x, NAO, NAO_FOOT), edge, rtol=1e-12, atol=1e-12)


def test_velocity_per_impulse_is_the_push_model_and_linear() -> None:
    k = com_velocity_per_impulse(NAO, [TRUNK])[0]
    # CoM velocity from the joint velocities by hand: (m1 lc1 dq1 + m2 (l1 dq1 + lc2 (dq1 + dq2))) / M.
    dq = apply_impulse(np.zeros(4), TRUNK, 0.7, NAO)[2:]
    v = (NAO.m1 * NAO.lc1 * dq[0] + NAO.m2 * (NAO.l1 * dq[0] + NAO.lc2 * dq.sum())) / (NAO.m1 + NAO.m2)
    assert_allclose(0.7 * k, v, rtol=1e-12)


def test_point_foot_closed_form_is_the_geometric_sum() -> None:
    omega, length, period = 5.0, 0.1, 0.3
    e = math.exp(-omega * period)
    for n in (1, 2, 3):
        expected = sum(length * e**i for i in range(1, n + 1))
        d = n_step_distance(
            n, standing_reach=0.0, landed_reach=0.0, stance_reach=0.0, step_length=length, step_time=period, omega=omega
        )
        assert_allclose(d, expected, rtol=1e-12)
    d_inf = n_step_distance(
        math.inf,
        standing_reach=0.0,
        landed_reach=0.0,
        stance_reach=0.0,
        step_length=length,
        step_time=period,
        omega=omega,
    )
    assert_allclose(d_inf, length * e / (1 - e), rtol=1e-12)


def test_monotone_in_steps_length_and_time() -> None:
    omega = lip_omega(NAO)

    def d(n: float, length: float, period: float) -> float:
        return n_step_distance(
            n,
            standing_reach=0.05,
            landed_reach=0.05,
            stance_reach=0.05,
            step_length=length,
            step_time=period,
            omega=omega,
        )

    for n in (1, 2, math.inf):
        assert np.all(np.diff([d(n, length, 0.25) for length in (0.02, 0.05, 0.08, 0.12)]) > 0)
        assert np.all(np.diff([d(n, 0.08, t) for t in (0.15, 0.25, 0.35, 0.5)]) < 0)
    assert np.all(np.diff([d(n, 0.08, 0.25) for n in (0, 1, 2, 3, math.inf)]) > 0)
    # the impulse limits follow: longer, quicker steps recover more, at every height
    quick = StepLimits(step_length=0.12, step_length_back=0.12, step_time=0.2, ankle_torque=3.023)
    for slow_lim, quick_lim in zip(
        stepping_limits(NAO, [0.2, TRUNK]), stepping_limits(NAO, [0.2, TRUNK], steps=quick), strict=True
    ):
        assert all(q > s for q, s in zip(quick_lim.stepping, slow_lim.stepping, strict=True))


def test_nao_forward_step_cannot_beat_standing() -> None:
    # One ankle motor holds the CoP only ~6 cm ahead in single support: s_N < d_0.
    r = capture_region(NAO, direction=1, support="foot+torque")
    assert r.stance_reach < NAO_FOOT.toe
    assert r.landed_reach == r.stance_reach  # ahead of the front foot, one ankle holds
    assert all(s < r.standing_reach for s in r.stepping)
    assert r.distances == (r.standing_reach,) * 4


def test_bad_input() -> None:
    with pytest.raises(ParameterError, match="step_time"):
        StepLimits(step_length=0.1, step_length_back=0.1, step_time=0.0, ankle_torque=1.0)
    with pytest.raises(ParameterError, match="heights"):
        stepping_limits(NAO, [0.0])
    with pytest.raises(ParameterError, match="support"):
        capture_region(NAO, support="hand")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="whole number"):
        n_step_distance(1.5, standing_reach=0, landed_reach=0, stance_reach=0, step_length=0.1, step_time=0.2, omega=5)
    assert NAO_STEPS.source

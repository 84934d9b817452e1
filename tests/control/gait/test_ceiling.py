"""control.gait.ceiling: the closed-form N-step push ceiling against the LIP integrated with the bang-bang steps,
against Koolen's s_N, and its inputs."""

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from biped_balance.control.gait.ceiling import PushCeiling, push_ceiling, push_kick
from biped_balance.model.lip import n_step_distance
from biped_balance.model.params import ParameterError

OMEGA = math.sqrt(9.81 / 0.26)  # 1/s: NAO's walk
T_MIN = 0.25  # s


def _captured(dv, *, dcm, elapsed, duration, reach, advances, steps):
    """Integrate the LIP (the push as a force, the CoP on the sole's edge, the longest steps at the earliest times)
    for each strategy "k steps, then stand" (k = 1 .. steps); captured if one of them ends with the DCM within
    the support after the push and the last touchdown."""
    a = dv / duration  # m/s^2 while the push acts

    def rhs(_t, y, p, force):
        return [OMEGA * (y[0] - p) + force / OMEGA]

    wait = max(T_MIN, elapsed) - elapsed
    for k in range(1, steps + 1):
        landings = [wait + j * T_MIN for j in range(k)]
        t_star = max(duration, landings[-1])
        breaks = sorted({0.0, duration, t_star, *landings})
        xi, u, u_prev, landed = dcm, 0.0, math.nan, 0
        for t0, t1 in itertools.pairwise(breaks):
            while landed < k and landings[landed] <= t0 + 1e-12:  # a touchdown: the new stance ankle
                u_prev, u = u, u + advances[landed % 2]
                landed += 1
            edge = u + reach if landed < k else max(u + reach, u_prev + reach)  # then both feet down
            force = a if t0 < duration - 1e-12 else 0.0
            sol = solve_ivp(rhs, (t0, t1), [xi], args=(edge, force), rtol=1e-12, atol=1e-14, method="DOP853")
            xi = float(sol.y[0, -1])
        while landed < k:  # a touchdown at t_star itself
            u_prev, u = u, u + advances[landed % 2]
            landed += 1
        edge = max(u + reach, u_prev + reach)
        if xi <= edge:
            return True
    return False


def _bisect(**kwargs):
    lo, hi = 0.0, 10.0
    while hi - lo > 1e-9:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _captured(mid, **kwargs) else (lo, mid)
    return lo


CASES = [
    # quick forward push at 20 % of a 0.4 s single support: toe 0.10 m, NAO's 0.08 m step
    {"dcm": 0.012, "elapsed": 0.08, "duration": 0.05, "reach": 0.10, "advances": (0.08, 0.08)},
    # long backward push from 10 %: heel 0.05 m, 0.32 s
    {"dcm": -0.02, "elapsed": 0.04, "duration": 0.32, "reach": 0.05, "advances": (0.08, 0.08)},
    # quick outward push at 70 % (past T_min: the step may land at once): half-width, 0.16 m out then 0.088 m back
    {"dcm": 0.01, "elapsed": 0.28, "duration": 0.05, "reach": 0.044, "advances": (0.16, -0.088)},
    # inward: the swing foot must land at least 0.088 m on the far side, the next step 0.16 m towards the push
    {"dcm": -0.03, "elapsed": 0.18, "duration": 0.05, "reach": 0.044, "advances": (-0.088, 0.16)},
]


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("steps", [1, 2, 3])
def test_the_closed_form_is_the_integrated_bang_bang_limit(case, steps):
    ceiling = push_ceiling(omega=OMEGA, min_step_time=T_MIN, steps=steps, **case)
    assert ceiling.steps == steps
    assert ceiling.dv == pytest.approx(_bisect(steps=steps, **case), abs=1e-6)


@pytest.mark.parametrize("case", CASES)
def test_unlimited_steps_converge_to_many_steps_integrated(case):
    ceiling = push_ceiling(omega=OMEGA, min_step_time=T_MIN, steps=None, **case)
    assert ceiling.dv == pytest.approx(_bisect(steps=12, **case), abs=1e-6)
    assert ceiling.dv >= push_ceiling(omega=OMEGA, min_step_time=T_MIN, steps=3, **case).dv


def test_with_equal_steps_from_the_step_start_it_is_koolens_s_n():
    r, length = 0.1, 0.08
    for n in (1, 2, 5):
        ceiling = push_ceiling(
            dcm=0.0,
            elapsed=0.0,
            duration=0.0,
            omega=OMEGA,
            reach=r,
            advances=(length, length),
            min_step_time=T_MIN,
            steps=n,
        )
        s_n = n_step_distance(
            n,
            standing_reach=r,
            landed_reach=r,
            stance_reach=r,
            step_length=length,
            step_time=T_MIN,
            omega=OMEGA,
            stepping=True,
        )
        assert ceiling.capture_distance == pytest.approx(s_n, abs=1e-15)
        assert ceiling.dv == pytest.approx(s_n * OMEGA, rel=1e-12)  # an impulse jumps the DCM by Δv / omega


def test_the_kick_of_a_push_integrated_without_cop():
    for duration in (0.05, 0.32):
        sol = solve_ivp(
            lambda _t, y, dt=duration: [OMEGA * y[0] + 1.0 / dt / OMEGA], (0, duration), [0.0], rtol=1e-12, atol=1e-15
        )
        # the push's DCM at its end, carried back to its onset
        assert push_kick(duration, omega=OMEGA) == pytest.approx(sol.y[0, -1] * math.exp(-OMEGA * duration), rel=1e-9)
    assert push_kick(0.0, omega=OMEGA) == 1.0 / OMEGA
    assert push_kick(1e-12, omega=OMEGA) == pytest.approx(1.0 / OMEGA, rel=1e-11)


def test_a_dcm_already_past_the_capture_distance_gives_zero():
    ceiling = push_ceiling(
        dcm=1.0, elapsed=0.1, duration=0.05, omega=OMEGA, reach=0.1, advances=(0.08, 0.08), min_step_time=T_MIN
    )
    assert ceiling.dv == 0.0
    assert ceiling.capture_distance < 1.0


def test_inward_without_cross_over_only_the_stance_sole_captures():
    ceiling = push_ceiling(
        dcm=0.0, elapsed=0.1, duration=0.05, omega=OMEGA, reach=0.044, advances=(-0.088, 0.16), min_step_time=T_MIN
    )
    assert ceiling.capture_distance == pytest.approx(0.044, abs=1e-15)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"omega": 0.0}, "omega"),
        ({"reach": -0.01}, "reach"),
        ({"elapsed": -1.0}, "elapsed"),
        ({"duration": math.nan}, "duration"),
        ({"min_step_time": 0.0}, "min_step_time"),
        ({"advances": (0.08,)}, "advances"),
        ({"steps": 0}, "steps"),
        ({"steps": True}, "steps"),
    ],
)
def test_bad_inputs_are_named(kwargs, needle):
    base = {
        "dcm": 0.0,
        "elapsed": 0.1,
        "duration": 0.05,
        "omega": OMEGA,
        "reach": 0.1,
        "advances": (0.08, 0.08),
        "min_step_time": T_MIN,
    }
    with pytest.raises(ParameterError, match=needle):
        push_ceiling(**{**base, **kwargs})


def test_the_result_is_validated():
    with pytest.raises(ParameterError):
        PushCeiling(dv=-1.0, capture_distance=0.1, dcm=0.0, kick=0.1, wait=0.0, steps=1)
    assert np.isfinite(
        push_ceiling(
            dcm=0.0, elapsed=0.0, duration=0.05, omega=OMEGA, reach=0.0, advances=(0.08, 0.08), min_step_time=T_MIN
        ).dv
    )

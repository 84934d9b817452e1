"""Strategies as controllers, the one strategy vocabulary, trial outcomes."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.strategies import GAIN_STRATEGIES, STRATEGIES, StrategySettings, strategy_controller
from biped_balance.model.events import OUTCOME_LABELS, outcome_codes
from biped_balance.model.nao import NAO_TORQUE_LIMIT
from biped_balance.model.params import ParameterError, preset

NAO = preset("nao")
FAST = StrategySettings(duration=2.0, dt=4e-3)


@pytest.mark.parametrize("name", GAIN_STRATEGIES)
def test_strategy_controllers_respect_nao_limits(name):
    c = strategy_controller(name, NAO)
    assert c.name == name
    assert_allclose(c.torque_limit, NAO_TORQUE_LIMIT)
    u = c.torque(np.array([[0.5, -0.5, 3.0, -3.0]]))
    assert np.all(np.abs(u) <= NAO_TORQUE_LIMIT[0] + 1e-12)
    if name in ("ankle", "ankle-only"):
        lo, hi = c.ankle_bounds
        assert lo < 0 < hi and hi < NAO_TORQUE_LIMIT[0]
    if name in ("hip", "lqr+pd"):
        assert np.all(c.K[1] != 0)
    if name == "hip":
        assert np.all(c.K[0] == 0)


def test_one_strategy_vocabulary():
    from typing import get_args

    from biped_balance.control.law import ankle_pd
    from biped_balance.control.strategies import LQR_ACTUATION, LQR_STRATEGIES, Strategy

    assert STRATEGIES == get_args(Strategy)
    assert set(LQR_STRATEGIES) == set(GAIN_STRATEGIES) - {"pd"}
    assert set(STRATEGIES) == set(GAIN_STRATEGIES) | {"mpc", "capture-point"}
    assert set(LQR_ACTUATION) == set(LQR_STRATEGIES) - {"ankle"}  # ankle: the locked-hip pendulum
    s = StrategySettings(kp=15.0, kd=1.5)
    pd, ref = (
        strategy_controller("pd", NAO, s),
        ankle_pd(15.0, 1.5, torque_limit=s.torque_limit, velocity_limit=s.velocity_limit),
    )
    for field in ("K", "u0", "torque_limit", "velocity_limit"):
        assert np.array_equal(getattr(pd, field), getattr(ref, field))
    assert pd.name == "pd" and pd.ankle_bounds is None


def test_unknown_strategy():
    with pytest.raises(ParameterError, match="strategy"):
        strategy_controller("stepping", NAO)


def test_outcome_codes():
    codes = outcome_codes([0, 0, 3, 6], [True, False, False, False])
    assert [OUTCOME_LABELS[c] for c in codes] == ["recovered", "not-settled", "slip", "diverged"]


@pytest.mark.parametrize("dt", [2e-3, 4e-3, 3e-3])
def test_policy_strategies_are_laws_at_the_dcm_period(dt):
    from biped_balance.control.law import Controller
    from biped_balance.control.strategies import POLICY_STRATEGIES, strategy_law

    pytest.importorskip("daqp")
    s = StrategySettings(dt=dt)
    assert isinstance(strategy_law("combined", NAO, s), Controller)
    for name in POLICY_STRATEGIES:
        law = strategy_law(name, NAO, s)
        assert law.name == name
        steps = law.period / dt
        assert abs(steps - round(steps)) < 1e-9 and abs(law.period - 0.01) <= dt / 2  # 10 ms in whole steps
        with pytest.raises(ParameterError, match="not a fixed-gain"):
            strategy_controller(name, NAO)


def test_a_trial_and_the_pd_gains_are_capped_before_anything_runs():
    from biped_balance.control.strategies import MAX_PD_GAIN, MAX_TRIAL_STEPS

    StrategySettings(duration=MAX_TRIAL_STEPS * 1e-3, dt=1e-3, kp=MAX_PD_GAIN, kd=-MAX_PD_GAIN)  # the ends
    with pytest.raises(ParameterError, match=r"duration / dt = 4 s / 1e-300 s = 4e\+300 RK4 steps per trial"):
        StrategySettings(dt=1e-300)
    with pytest.raises(ParameterError, match=r"= inf RK4 steps per trial; at most 100000"):
        StrategySettings(duration=1e308)
    with pytest.raises(ParameterError, match=r"kp must be within ±1e\+06"):
        StrategySettings(kp=1e308)

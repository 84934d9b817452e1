"""The recoverable-push search (one design, many designs at once) and the capture-point estimate."""

import numpy as np
from numpy.testing import assert_allclose

from biped_balance.control.strategies import StrategySettings, strategy_controller
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import preset
from biped_balance.studies.search.push import lip_push_limit, push_limits, push_trials, recoverable_push

NAO = preset("nao")
FAST = StrategySettings(duration=2.0, dt=4e-3)


def test_recoverable_push_brackets_a_real_limit():
    controller = strategy_controller("combined", NAO, FAST)
    limits = recoverable_push(NAO, controller, [0.3], settings=FAST, max_impulse=4.0, grid=8, refine=6)
    assert [lim.direction for lim in limits] == [1, -1]
    for lim in limits:
        lo, hi = lim.bracket
        assert 0 < lo < hi <= 4.0 and hi - lo <= 4.0 / 8 / 6 + 1e-12
        assert lim.failure != "recovered" and lim.return_time is not None
    # check the bracket independently with two single trials
    codes, _ = push_trials(
        NAO, controller, np.array([limits[0].bracket[0], limits[0].bracket[1]]), np.full(2, 0.3), FAST
    )
    assert codes[0] == 0 and codes[1] != 0


def test_capture_point_estimate():
    fwd, back = lip_push_limit(NAO)
    mass = NAO.total_mass
    z = (NAO.m1 * NAO.lc1 + NAO.m2 * (NAO.l1 + NAO.lc2)) / mass + NAO_FOOT.sole_height
    assert_allclose(fwd, mass * np.sqrt(NAO.g / z) * 0.10, rtol=1e-12)
    assert_allclose(fwd / back, 2.0, rtol=1e-12)  # toe 0.10, heel 0.05
    # rigid body pushed at the CoM height: between the point mass and a heavier effective mass
    c = z - NAO_FOOT.sole_height
    rigid, _ = lip_push_limit(NAO, height=c)
    assert rigid > fwd  # the rotational inertia about the CoM adds to the mass seen by the push


def test_push_limits_of_many_designs_equal_one_at_a_time():
    nao = preset("nao")
    s = StrategySettings(duration=1.5, dt=0.005)
    designs = [(nao, strategy_controller(name, nao, s)) for name in ("combined", "ankle", "lqr+pd")]
    together = push_limits([p for p, _ in designs], [c for _, c in designs], [0.2, 0.3], settings=s, grid=5, refine=3)
    for (p, c), limits in zip(designs, together, strict=True):
        alone = recoverable_push(p, c, [0.2, 0.3], settings=s, grid=5, refine=3)
        assert [(x.impulse, x.bracket, x.failure) for x in limits] == [(x.impulse, x.bracket, x.failure) for x in alone]

"""Basin maps: deterministic, members independent, push axes, and one-line refusals before allocation."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.strategies import StrategySettings, strategy_controller
from biped_balance.model.events import Outcome, outcome_codes
from biped_balance.model.params import ParameterError, preset
from biped_balance.studies.search import basin

NAO = preset("nao")
FAST = StrategySettings(duration=2.0, dt=4e-3)


def test_basin_map_is_deterministic_and_consistent():
    kwargs = dict(axes=("q1", "q2"), ranges=((-0.2, 0.2), (-0.3, 0.3)), grid=(7, 5), settings=FAST)
    a = basin.compute(NAO, "combined", **kwargs)
    b = basin.compute(NAO, "combined", **kwargs)
    assert a.outcome.shape == (5, 7) and a.grid == (7, 5)
    np.testing.assert_array_equal(a.outcome, b.outcome)
    np.testing.assert_array_equal(a.return_time, b.return_time)
    assert a.outcome[2, 3] == 0  # the centre (upright) recovers
    # one grid point re-run alone gives the same outcome (members do not interact)
    from biped_balance.sim.simulate import simulate_batch

    controller = strategy_controller("combined", NAO, FAST)
    single = simulate_batch(
        NAO, controller, [[a.x_values[0], a.y_values[0], 0, 0]], duration=2.0, dt=4e-3, criteria=FAST.criteria
    )
    assert (single.event[0] > 0) == (a.outcome[0, 0] not in (Outcome.RECOVERED, Outcome.NOT_SETTLED))
    # area = recovered cells times the cell (0.4/6 rad by 0.6/4 rad)
    assert_allclose(a.recovered_area, np.count_nonzero(a.outcome == 0) * (0.4 / 6) * (0.6 / 4), rtol=1e-12)


def test_state_grid_sets_the_two_named_components_x_fastest():
    xv, yv, x0 = basin.state_grid(("dq1", "q2"), ((-1.0, 1.0), (0.0, 0.2)), (3, 2))
    assert_allclose(xv, [-1.0, 0.0, 1.0], rtol=0, atol=0)
    assert_allclose(yv, [0.0, 0.2], rtol=0, atol=0)
    expected = [[0, 0, -1, 0], [0, 0, 0, 0], [0, 0, 1, 0], [0, 0.2, -1, 0], [0, 0.2, 0, 0], [0, 0.2, 1, 0]]
    assert_allclose(x0, expected, rtol=0, atol=0)


def test_basin_over_push_impulse_and_height():
    m = basin.compute(
        NAO, "ankle", axes=("impulse", "height"), ranges=((-0.5, 0.5), (0.05, 0.5)), grid=(3, 3), settings=FAST
    )
    assert m.outcome[:, 1].tolist() == [0, 0, 0]  # zero impulse recovers at every height
    with pytest.raises(ParameterError, match="height"):
        basin.compute(NAO, "ankle", axes=("impulse", "height"), ranges=((-1, 1), (0, 2.0)), grid=(2, 2), settings=FAST)
    with pytest.raises(ParameterError, match="axes"):
        basin.compute(NAO, "ankle", axes=("q1", "q9"), grid=(2, 2), settings=FAST)


def test_a_grid_over_the_cap_is_refused_before_any_allocation(monkeypatch):
    def no_run(*args, **kwargs):
        raise AssertionError("the kernel ran")

    monkeypatch.setattr(basin, "run_closed_loop", no_run)
    with pytest.raises(ParameterError, match=r"at most 4000000 points.*100000x100000") as info:
        basin.compute(NAO, "ankle", grid=(100_000, 100_000), settings=FAST)
    assert "\n" not in str(info.value)
    with pytest.raises(ParameterError, match="at least 2x2"):
        basin.compute(NAO, "ankle", grid=(1, 5), settings=FAST)


@pytest.mark.parametrize("strategy", ["mpc", "capture-point"])
def test_policy_basin_members_are_independent(strategy):
    # The policies keep per-member memories (the MPC's previous plan): each cell of the batched basin
    # must equal the same push run alone.
    pytest.importorskip("daqp")
    from biped_balance.control.strategies import strategy_law
    from biped_balance.model.pushes import Push
    from biped_balance.sim.policy_loop import run_closed_loop

    trunk = NAO.l1 + NAO.lc2
    m = basin.compute(
        NAO, strategy, axes=("impulse", "height"), ranges=((-1.2, 1.8), (trunk, 0.5)), grid=(3, 2), settings=FAST
    )
    assert m.outcome[0, 1] == Outcome.RECOVERED  # the middle impulse (0.3 N·s) at the trunk's CoM
    for j, height in enumerate(m.y_values):
        for i, impulse in enumerate(m.x_values):
            alone = run_closed_loop(
                NAO,
                strategy_law(strategy, NAO, FAST),
                np.zeros((1, 4)),
                duration=FAST.duration,
                dt=FAST.dt,
                pushes=[Push("impulse", float(impulse), float(height))],
                criteria=FAST.criteria,
                band=FAST.band,
            )
            assert m.outcome[j, i] == outcome_codes(alone.event, alone.recovered)[0]
            assert_allclose(m.event_time[j, i], alone.event_time[0], rtol=0, atol=1e-12, equal_nan=True)

"""The explorer's computations against the library's own routes."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.strategies import LQR_STRATEGIES, strategy_controller
from biped_balance.explore.compute import Explorer, simulate_run
from biped_balance.explore.config import ExplorerConfig
from biped_balance.model.contact import balance_quantities
from biped_balance.model.pushes import Push
from biped_balance.sim.simulate import simulate
from biped_balance.studies.search.push import push_limits


@pytest.fixture(scope="module")
def explorer():
    return Explorer()


def test_run_matches_the_reference_simulator():
    c = ExplorerConfig(impulse=0.8, lean_q2=0.05, duration=2.0)
    run = simulate_run(c)
    params, s = c.params(), c.settings()
    ref = simulate(
        params,
        strategy_controller(c.strategy, params, s),
        [c.lean_q1, c.lean_q2, 0.0, 0.0],
        duration=2.0,
        dt=s.dt,
        method="rk4",
        period=s.dt,  # the kernel holds the control over each step
        push=Push("impulse", 0.8, c.push_height),
        criteria=s.criteria,
    )
    n = min(ref.t.size, run.t.size)
    assert_allclose(run.t[:n], ref.t[:n], atol=1e-12)
    assert_allclose(run.x[:n], ref.x[:n], atol=1e-9)
    assert run.outcome == "recovered" and run.return_time is not None
    bq = balance_quantities(run.x, run.u, params, stance=s.criteria.stance, push_height=c.push_height)
    assert_allclose(run.zmp, bq.cop, atol=1e-12)
    assert_allclose(run.com, bq.com, atol=1e-12)
    # the stick figure's hip is l1 from the ankle, the head l2 from the hip
    assert_allclose(np.hypot(*run.hip.T), params.l1, rtol=1e-12)
    assert_allclose(np.hypot(*(run.head - run.hip).T), params.l2, rtol=1e-12)


def test_a_large_push_fails_with_its_event(explorer):
    r = explorer.compute(ExplorerConfig(impulse=4.0, strategy="ankle", duration=2.0))
    assert r.run.outcome in ("tip-toe", "tip-heel", "slip", "lift-off", "joint-range", "diverged")
    assert r.run.event_time is not None and r.run.t[-1] <= r.run.event_time + 1e-3
    assert r.run.return_time is None


def test_design_views_are_cached_and_right(explorer):
    c = ExplorerConfig(strategy="hip", duration=2.0)
    first = explorer.compute(c)
    again = explorer.compute(c.with_value("impulse", 0.3).with_value("lean_q1", 0.02))
    assert again.seconds["basin"] == 0.0 and again.bars is first.bars
    params, s = c.params(), c.settings()
    limits = push_limits(
        [params] * len(LQR_STRATEGIES),
        [strategy_controller(n, params, s) for n in LQR_STRATEGIES],
        [c.push_height],
        settings=s,
    )
    assert_allclose(first.bars.forward, [lim[0].impulse for lim in limits], rtol=0, atol=0)
    assert_allclose(first.bars.backward, [lim[1].impulse for lim in limits], rtol=0, atol=0)
    assert first.basin.strategy == "hip" and first.basin.axes == ("impulse", "height")
    assert '"strategy": "hip"' in first.design_json and "#define" in first.design_c
    changed = explorer.compute(c.with_value("r", 0.1))
    assert changed.seconds["basin"] > 0.0  # a new design recomputes


def test_csv_has_every_sample():
    run = simulate_run(ExplorerConfig(duration=1.0))
    lines = run.csv().strip().splitlines()
    assert lines[0].startswith("t,q1,q2,dq1,dq2,tau1,tau2")
    assert len(lines) == run.t.size + 1
    table = np.loadtxt(lines[1:], delimiter=",")
    assert_allclose(table[:, 1:5], run.x, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("name", ["mpc", "capture-point"])
def test_a_policy_strategy_runs_the_same_policy_as_the_library(explorer, name):
    # 2.2 N·s at the trunk's CoM: no fall under either policy (the clipped combined LQR tips over its toe)
    pytest.importorskip("daqp")
    import json

    from biped_balance.control.strategies import strategy_law
    from biped_balance.explore.compute import POLICY_BASIN_GRID
    from biped_balance.sim.policy_loop import simulate_policy

    c = ExplorerConfig(strategy=name, impulse=2.2, duration=2.0)
    c = c.with_value("height_ratio", (c.params().l1 + c.params().lc2) / (c.params().l1 + c.params().l2))
    r = explorer.compute(c)
    params, s = c.params(), c.settings()
    ref = simulate_policy(
        params,
        strategy_law(name, params, s),
        np.zeros(4),
        duration=2.0,
        dt=s.dt,
        push=Push("impulse", 2.2, c.push_height),
        criteria=s.criteria,
        band=s.band,
    )
    assert not ref.failed and r.run.outcome in ("recovered", "not-settled")  # no failure event
    assert_allclose(r.run.x, ref.x, rtol=0, atol=1e-9)
    assert_allclose(r.run.u, ref.u, rtol=0, atol=1e-9)
    assert r.basin.outcome.shape == POLICY_BASIN_GRID[::-1]
    assert json.loads(r.design_json)["kind"] == "policy" and "not fixed gains" in r.design_c

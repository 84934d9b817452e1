"""The policy loop against the compiled kernel on the same fixed-gain law."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from biped_balance.control.strategies import StrategySettings, strategy_controller
from biped_balance.model.params import preset
from biped_balance.model.pushes import Push
from biped_balance.sim.grid import SimulationError
from biped_balance.sim.kernel import run_batch
from biped_balance.sim.policy_loop import ControllerPolicy, run_policy_batch

NAO = preset("nao")


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_loop_matches_kernel(delay):
    from biped_balance.sim.kernel import Imperfections

    s = StrategySettings()
    controller = strategy_controller("combined", NAO, s)
    trunk = NAO.l1 + NAO.lc2
    impulses = [0.5, 1.5, 2.2, -0.8, -1.2]
    pushes = [Push("impulse", m, trunk) for m in impulses] + [Push("force", 30.0, trunk, duration=0.05, start=0.1)]
    kwargs = dict(duration=1.5, dt=2e-3, pushes=pushes, criteria=s.criteria, band=s.band, period=0.01, record=True)
    ref = run_batch(NAO, controller, np.zeros((6, 4)), imperfections=Imperfections(delay=delay), **kwargs)
    got = run_policy_batch(NAO, ControllerPolicy(controller), np.zeros((6, 4)), delay=delay, **kwargs)
    assert_array_equal(got.event, ref.event)
    assert ref.event.any() and not ref.event.all()  # both outcomes covered
    assert_allclose(got.event_time, ref.event_time, rtol=0, atol=1e-12)
    assert_allclose(got.return_time, ref.return_time, rtol=0, atol=1e-12)
    # The kernel's sin/cos/exp are polynomials good to ~1e-15; trajectories agree closely.
    assert_allclose(got.x, ref.x, rtol=0, atol=1e-9)
    assert_allclose(got.peak_torque, ref.peak_torque, rtol=1e-9, atol=1e-12)


def test_bad_input_is_refused():
    controller = strategy_controller("combined", NAO)
    with pytest.raises(SimulationError, match="x0"):
        run_policy_batch(NAO, ControllerPolicy(controller), np.zeros((2, 3)), duration=1.0, dt=0.01, period=0.01)
    with pytest.raises(SimulationError, match="delay"):
        run_policy_batch(
            NAO, ControllerPolicy(controller), np.zeros((2, 4)), duration=1.0, dt=0.01, period=0.01, delay=-1
        )


def test_simulate_policy_is_simulate_on_the_same_law():
    # One member of the policy loop as a Trajectory equals the single-run RK4 simulator on the same fixed gains
    # (held at the same period), cut at the same failure event.
    from biped_balance.model.events import FailureCriteria
    from biped_balance.sim.policy_loop import simulate_policy
    from biped_balance.sim.simulate import simulate

    controller = strategy_controller("combined", NAO, StrategySettings())
    trunk = NAO.l1 + NAO.lc2
    for impulse in (1.0, 2.5):  # recovers; tips over the toe
        kwargs = dict(duration=1.0, dt=2e-3, period=0.01, push=Push("impulse", impulse, trunk), band=0.01)
        ref = simulate(NAO, controller, np.zeros(4), method="rk4", criteria=FailureCriteria(), **kwargs)
        got = simulate_policy(NAO, ControllerPolicy(controller), np.zeros(4), criteria=FailureCriteria(), **kwargs)
        assert got.event == ref.event and got.t.shape == ref.t.shape
        assert_allclose(got.x, ref.x, rtol=0, atol=1e-9)
        assert_allclose(got.u, ref.u, rtol=0, atol=1e-9)
        assert got.settings["controller"]["name"] == "combined" and got.settings["period"] == 0.01
    assert ref.failed  # the second push fails: the cut is checked too


def test_closed_loop_runs_a_compiled_policy_in_the_kernel():
    # run_closed_loop (the studies' entry) sends the capture-point policy to the kernel, at its own period, with
    # the measurement delay; the kernel refuses an unknown law code and the policy still refuses noise.
    from biped_balance.control.strategies import strategy_law
    from biped_balance.sim.kernel import Imperfections
    from biped_balance.sim.policy_loop import run_closed_loop

    s = StrategySettings()
    policy = strategy_law("capture-point", NAO, s)
    trunk = NAO.l1 + NAO.lc2
    pushes = [Push("impulse", m, trunk) for m in (0.5, 2.0, 3.5)]
    kwargs = dict(duration=1.5, dt=s.dt, pushes=pushes, criteria=s.criteria, band=s.band)
    for delay in (0, 1):
        got = run_closed_loop(NAO, policy, np.zeros((3, 4)), imperfections=Imperfections(delay=delay), **kwargs)
        ref = run_policy_batch(
            NAO, policy, np.zeros((3, 4)), period=policy.period, delay=delay, compiled=False, **kwargs
        )
        assert got.infeasible is not None and ref.infeasible is None
        assert_array_equal(got.event, ref.event)
        assert_allclose(got.return_time, ref.return_time, rtol=0, atol=1e-12)
    assert got.event[0] == 0 and got.event[2] != 0
    with pytest.raises(SimulationError, match="law code"):
        run_batch(NAO, strategy_controller("combined", NAO), np.zeros((1, 4)), duration=0.1, dt=0.01, law=(7, []))
    with pytest.raises(SimulationError, match="noise"):
        run_closed_loop(NAO, policy, np.zeros((3, 4)), imperfections=Imperfections(angle_noise=0.01), **kwargs)

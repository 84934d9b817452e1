"""The CasADi recovery problem: its dynamics are the toolkit's, its constraints the failure events."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("casadi")

from biped_balance.model.contact import foot_wrench_terms
from biped_balance.model.dynamics import forward_dynamics, param_vector
from biped_balance.model.params import preset
from biped_balance.studies.bound.ocp import MAXIMIZE_ITER_FACTOR, RecoveryProblem, casadi
from biped_balance.studies.bound.recovery_model import (
    CONSTRAINTS,
    OcpSettings,
    constraint_values,
    mode_dynamics,
    unit_push_velocity,
)

NAO = preset("nao")


def _symbolic(mode: str):
    ca = casadi()
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    p = list(param_vector(NAO))
    xdot, tau = mode_dynamics(ca.vertsplit(x), ca.vertsplit(u), p, mode)
    g = constraint_values(ca.vertsplit(x), ca.vertsplit(u), p, mode, OcpSettings())
    return ca.Function("f", [x, u], [ca.vertcat(*xdot), ca.vertcat(*tau), ca.vertcat(*g)])


def test_casadi_dynamics_equal_the_toolkit_at_random_states() -> None:
    f = _symbolic("ankle+hip")
    rng = np.random.default_rng(12)
    for _ in range(50):
        x = rng.uniform([-1, -1, -6, -6], [1, 1, 6, 6])
        u = rng.uniform(-6, 6, 2)
        np.testing.assert_allclose(np.asarray(f(x, u)[0]).ravel(), forward_dynamics(x, u, NAO), rtol=1e-12, atol=1e-12)


def test_casadi_ground_constraints_equal_the_toolkit() -> None:
    f = _symbolic("ankle+hip")
    s = OcpSettings()
    rng = np.random.default_rng(3)
    heel, toe = s.support
    for _ in range(20):
        x = rng.uniform([-0.5, -0.5, -3, -3], [0.5, 0.5, 3, 3])
        u = rng.uniform(-6, 6, 2)
        ddq = forward_dynamics(x, u, NAO)[2:]
        foot = s.criteria.foot
        fx, fz, cop = foot_wrench_terms(
            *x, *ddq, u[0], 0.0, param_vector(NAO), (foot.sole_height, foot.mass, foot.com_x)
        )
        g = np.asarray(f(x, u)[2]).ravel()
        mu = s.criteria.friction_coefficient * (1 - s.friction_margin)
        expected = [
            fz - s.min_normal_force,
            mu * fz - fx,
            mu * fz + fx,
            cop + heel - s.cop_margin,
            toe - cop - s.cop_margin,
        ]
        np.testing.assert_allclose(g[:5], expected, rtol=1e-12, atol=1e-12)
    assert len(g) == len(CONSTRAINTS)


def test_hip_mode_has_a_passive_ankle() -> None:
    f = _symbolic("hip")
    x = np.array([0.1, -0.2, 0.5, 1.0])
    np.testing.assert_allclose(
        np.asarray(f(x, [3.0, 1.0])[0]).ravel(), forward_dynamics(x, [0.0, 1.0], NAO), atol=1e-12
    )


@pytest.fixture(scope="module")
def ankle_forward_optimum():
    nao = preset("nao")
    problem = RecoveryProblem(nao, "ankle", OcpSettings(horizon=1.0, dt=0.02, substeps=2, jit=False))
    v = unit_push_velocity(nao, "ankle", nao.l1 + nao.lc2)
    opt = problem.maximize(v, upper=10.0)
    assert opt.success, opt.status
    return problem, v, opt


def test_an_infeasible_push_stops_early_when_asked(ankle_forward_optimum) -> None:
    # 30 % above the maximised push: IPOPT takes ~100 iterations to call it infeasible; the watch
    # sees the multipliers diverge with the violation stalled and ends the solve much earlier.
    problem, v, opt = ankle_forward_optimum
    full = problem.solve(1.3 * opt.impulse, v, opt.warm)
    stopped = problem.solve(1.3 * opt.impulse, v, opt.warm, stop_infeasible=True)
    assert not full.success and not stopped.success
    assert stopped.status == "Stopped_Locally_Infeasible"
    assert stopped.iterations < full.iterations / 2
    assert stopped.violation > 1e-5


def test_the_watch_leaves_a_feasible_solve_unchanged(ankle_forward_optimum) -> None:
    problem, v, opt = ankle_forward_optimum
    plain = problem.solve(0.95 * opt.impulse, v, opt.warm)
    watched = problem.solve(0.95 * opt.impulse, v, opt.warm, stop_infeasible=True)
    assert plain.success and watched.success and watched.status == plain.status
    assert watched.iterations == plain.iterations
    np.testing.assert_array_equal(watched.warm["x"], plain.warm["x"])


def test_a_fixed_push_stops_at_max_iter_where_ipopt_would_and_a_maximisation_may_go_on() -> None:
    # IPOPT's own limit is MAXIMIZE_ITER_FACTOR * max_iter; the watch ends a fixed push at max_iter,
    # at the very iterate where IPOPT's limit would have (one problem built with max_iter 8, run
    # with the watch's limit off, against one built with max_iter 4: IPOPT's limit 8 against the watch's 8).
    nao = preset("nao")
    v = unit_push_velocity(nao, "ankle", nao.l1 + nao.lc2)
    small, large = (
        RecoveryProblem(nao, "ankle", OcpSettings(horizon=1.0, dt=0.02, substeps=2, jit=False, max_iter=k))
        for k in (4, 8)
    )
    by_ipopt = small._run((0.0, 10.0), v, (1.0, 1e-4), None, 0.1)
    by_watch = large._run((0.0, 10.0), v, (1.0, 1e-4), None, 0.1, False, 8)
    assert MAXIMIZE_ITER_FACTOR * 4 == 8
    assert by_ipopt.status == by_watch.status == "Maximum_Iterations_Exceeded"
    assert by_ipopt.iterations == by_watch.iterations == 8 and not by_watch.success
    np.testing.assert_array_equal(by_watch.warm["x"], by_ipopt.warm["x"])
    np.testing.assert_array_equal(by_watch.warm["lam_g"], by_ipopt.warm["lam_g"])
    # The public calls: a fixed push stops at max_iter (4), a maximisation only at twice that.
    assert small.solve(2.0, v).iterations == 4
    assert small.maximize(v, upper=10.0).iterations == 8


def test_a_ctrl_c_inside_the_iteration_callback_ends_the_solve_quietly(capfd, monkeypatch) -> None:
    # The interrupt is sent from inside the watch, so _interruptible's handler raises in the callback's
    # own Python code, as a real Ctrl-C sometimes does (CI, 2026-12-22: CasADi printed the callback's
    # traceback and the search went on to the next solve); the callback stops IPOPT instead.
    import os
    import signal

    nao = preset("nao")
    v = unit_push_velocity(nao, "ankle", nao.l1 + nao.lc2)
    problem = RecoveryProblem(nao, "ankle", OcpSettings(horizon=1.0, dt=0.02, substeps=2, jit=False, max_iter=50))
    watch = problem.watch
    calls: list[int] = []
    real = type(watch)._eval

    def interrupted(self, arg):
        calls.append(1)
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):  # Python code for the handler to land in
                np.asarray(arg[0]).ravel()
        return real(self, arg)

    monkeypatch.setattr(type(watch), "_eval", interrupted)
    capfd.readouterr()
    with pytest.raises(KeyboardInterrupt):
        problem.solve(2.0, v)
    err = capfd.readouterr().err
    assert len(calls) == 3, "the solve stopped at the interrupted iteration"
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    # without an interrupt noted, an error in the callback still reaches CasADi (which reports it)
    monkeypatch.setattr(type(watch), "_eval", lambda self, arg: 1 / 0)
    problem.solve(2.0, v)
    assert "ZeroDivisionError" in capfd.readouterr().err

"""Bounds by trajectory optimisation: closed forms, monotonicity, re-simulation (coarse grids, interpreted NLP)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("casadi")

from biped_balance.model.events import MAX_FRICTION, Event, FailureCriteria
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import ParameterError, preset
from biped_balance.studies.bound.ocp import RecoveryProblem
from biped_balance.studies.bound.recovery_model import CONSTRAINTS, OcpSettings, unit_push_velocity
from biped_balance.studies.bound.resimulation import resimulate
from biped_balance.studies.bound.study import (
    BoundSettings,
    bound_search,
    rigid_body_capture_limit,
    rigid_body_cop_limit,
)

NAO = preset("nao")
TRUNK = NAO.l1 + NAO.lc2
COARSE = {"horizon": 1.0, "dt": 0.02, "substeps": 2, "jit": False}


def _maximized(params, mode: str, direction: float, **ocp) -> tuple[float, tuple[str, ...]]:
    from biped_balance.studies.bound.study import active_constraints

    problem = RecoveryProblem(params, mode, OcpSettings(**(COARSE | ocp)))
    sol = problem.maximize(direction * unit_push_velocity(params, mode, TRUNK), upper=10.0)
    assert sol.success, sol.status
    return sol.impulse, tuple(a.name for a in active_constraints(sol))


def test_locked_hip_bound_equals_the_rigid_body_closed_form_when_torque_and_friction_are_slack() -> None:
    # Exact nonlinear closed form (rigid_body_cop_limit): sole at the ankle, massless foot, friction at its cap,
    # frictionless joints. The OCP approaches it from below as the horizon grows: measured
    # -2.0 % / -1.2 % at 1 s and 20 ms, -0.26 % / -0.07 % at 2 s and 10 ms.
    params = replace(NAO, c1=0.0, c2=0.0, v1=0.0, v2=0.0)
    foot = replace(NAO_FOOT, sole_height=1e-9, mass=0.0)
    slack = {
        "torque_limit": (1e3, 1e3),
        "velocity_limit": (1e3, 1e3),
        "criteria": FailureCriteria(foot=foot, friction_coefficient=MAX_FRICTION, joint_range=None),
        "cop_margin": 0.0,
        "friction_margin": 0.0,
    }
    exact = rigid_body_cop_limit(params, foot, height=TRUNK)
    for i, direction in enumerate((1.0, -1.0)):
        bound, active = _maximized(params, "ankle", direction, **slack)
        assert exact[i] * 0.97 <= bound <= exact[i] * 1.002
        assert active[0] == ("tip-toe" if direction > 0 else "tip-heel")
    # The linear rigid-body capture point is within 1.5 % of the exact form for NAO's foot.
    np.testing.assert_allclose(rigid_body_capture_limit(params, foot, height=TRUNK), exact, rtol=0.015)


def test_bound_is_monotone_in_the_torque_limit() -> None:
    weak, active = _maximized(NAO, "ankle", 1.0, torque_limit=(1.5, 6.046))
    strong, _ = _maximized(NAO, "ankle", 1.0, torque_limit=(3.0, 6.046))
    assert "torque-ankle" in active
    assert weak < strong


def test_bound_is_monotone_in_the_foot_length() -> None:
    short, _ = _maximized(NAO, "ankle", 1.0, criteria=FailureCriteria(foot=replace(NAO_FOOT, toe=0.07)))
    long, active = _maximized(NAO, "ankle", 1.0, criteria=FailureCriteria(foot=replace(NAO_FOOT, toe=0.10)))
    assert "tip-toe" in active
    assert short < long


@pytest.fixture(scope="module")
def ankle_backward():
    settings = BoundSettings(ocp=OcpSettings(**COARSE), resim_dt=0.01, tol=0.02)
    problem = RecoveryProblem(NAO, "ankle", settings.ocp)
    return settings, bound_search(problem, NAO, direction="backward", height=TRUNK, settings=settings)


def test_bound_search_brackets_the_maximised_impulse(ankle_backward) -> None:
    settings, rec = ankle_backward
    lo, hi = rec.bracket
    assert lo == rec.impulse < hi <= lo * (1 + settings.tol) + 1e-12
    # The maximised P* (a local optimum) lies in the bracket: its own trajectory is recoverable.
    assert lo <= rec.optimum < hi
    assert rec.active[0].name == "tip-heel"


def test_open_loop_resimulation_of_the_optimum_survives(ankle_backward) -> None:
    _, rec = ankle_backward
    m = rec.margins
    assert m.survived and m.tracks and m.event == "none"
    assert min(m.toe, m.heel) >= 0 and m.friction >= 0 and m.normal_force > 0
    assert m.deviation < 1e-3  # the optimiser's RK4 and the simulator's finer RK4 agree
    assert m.final < 1e-3  # at rest upright at the horizon
    assert rec.simulation.metrics.event is Event.NONE


def test_bound_search_brackets_the_largest_optimum_of_its_starts(ankle_backward) -> None:
    # Ankle+hip from the ankle optimum (hip torque = its holding torque) and from a cold start:
    # each start's P* is recorded, and the bracket is around the largest.
    from biped_balance.reports.bound import _with_hold_torque

    settings, ankle = ankle_backward
    settings = replace(settings, ocp=replace(settings.ocp, jit=True))  # compiled: the same iterates, half the time
    problem = RecoveryProblem(NAO, "ankle+hip", settings.ocp)
    starts = {"ankle optimum": {"x": _with_hold_torque(ankle)}, "cold": None}
    rec = bound_search(problem, NAO, direction="backward", height=TRUNK, settings=settings, starts=starts)
    names = [name for name, _ in rec.optima]
    values = np.array([p for _, p in rec.optima])
    assert names == ["ankle optimum", "cold"]
    assert np.all(np.isfinite(values)) and rec.optimum == values.max()
    assert rec.bracket[0] <= rec.optimum < rec.bracket[1]
    assert rec.impulse > ankle.impulse  # the hip adds to the ankle's bound
    assert rec.as_dict()["optima"] == dict(rec.optima)
    with pytest.raises(ParameterError, match="at least one start"):
        bound_search(problem, NAO, direction="backward", height=TRUNK, settings=settings, starts={})


def test_a_higher_optimum_that_does_not_resimulate_gives_way_to_one_that_does(ankle_backward, monkeypatch) -> None:
    # Two starts' maxima: the higher one's torques (zeroed here) do not bring the robot to rest on
    # the simulator; the lower one's (the real optimum) do. The bracket starts from the lower one.
    from biped_balance.studies.bound import study

    settings, rec = ankle_backward
    good = rec.solution
    bad = replace(good, impulse=1.2 * good.impulse, control=np.zeros_like(good.control))
    answers = iter([bad, good])
    monkeypatch.setattr(study._Search, "maximize", lambda self, warm: next(answers))
    problem = RecoveryProblem(NAO, "ankle", settings.ocp)
    found = bound_search(
        problem, NAO, direction="backward", height=TRUNK, settings=settings, starts={"high": None, "true": None}
    )
    assert dict(found.optima) == {"high": bad.impulse, "true": good.impulse}
    assert found.optimum == good.impulse and found.impulse >= good.impulse and found.verified


def test_bound_search_refuses_bad_input() -> None:
    settings = BoundSettings(ocp=OcpSettings(**COARSE))
    problem = RecoveryProblem(NAO, "ankle", settings.ocp)
    with pytest.raises(ParameterError, match="direction"):
        bound_search(problem, NAO, direction="up", height=TRUNK, settings=settings)
    with pytest.raises(ParameterError, match="height"):
        bound_search(problem, NAO, direction="forward", height=2.0, settings=settings)
    with pytest.raises(ParameterError, match="resim_dt"):
        BoundSettings(ocp=OcpSettings(**COARSE), resim_dt=0.003)


@pytest.mark.parametrize("mode", ["hip", "ankle+hip"])
def test_open_loop_resimulation_reproduces_the_hip_modes(mode: str) -> None:
    # The NLP's dynamics are the simulator's RK4 at dt / substeps: its optimal motion, re-simulated open
    # loop at that step, is the same motion (the passive ankle makes the plant open-loop unstable, so a
    # different integrator would drift; see studies/bound/study.py). The RK4 step is 5 ms, on knots 40 ms
    # apart over 0.8 s: hip converges in 47 IPOPT iterations (185 at 1 s, 20 ms knots and 0.15 N·s: 10 s).
    settings = BoundSettings(ocp=OcpSettings(**(COARSE | {"horizon": 0.8, "dt": 0.04, "substeps": 8})), resim_dt=5e-3)
    problem = RecoveryProblem(NAO, mode, settings.ocp)
    sol = problem.solve(0.1, -unit_push_velocity(NAO, mode, TRUNK))
    assert sol.success, sol.status
    traj, m = resimulate(NAO, mode, sol, settings.ocp, dt=settings.resim_dt)
    assert m.event == "none" and m.survived and m.tracks
    np.testing.assert_allclose(traj.x, sol.x_fine, atol=1e-6)
    np.testing.assert_allclose(sol.x[-1], 0.0, atol=1e-9)  # at rest upright at the horizon
    # the joint ranges hold at every RK4 step, not only at the holds' ends
    assert sol.path[..., CONSTRAINTS.index("range-hip-max")].min() >= -1e-9

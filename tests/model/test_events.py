"""Failure events and outcomes: one vocabulary, each event from a constructed state, first event stops a run."""

import json

import numpy as np
import pytest

from biped_balance.control.law import Controller
from biped_balance.io.files import jsonable
from biped_balance.model.dynamics import forward_dynamics, param_vector
from biped_balance.model.events import (
    KERNEL_OUTCOMES,
    Event,
    FailureCriteria,
    Outcome,
    failure_code,
    failure_codes,
    outcome_codes,
)
from biped_balance.model.params import ParameterError, preset
from biped_balance.sim.simulate import simulate

NAO = preset("nao")


def test_outcome_codes_share_the_event_codes():
    for event in Event:
        if event.failed:
            assert Outcome[event.name] == event and Outcome.of(event, True) == event
    assert Outcome.of(Event.NONE, True) is Outcome.RECOVERED
    assert Outcome.of(Event.NONE, False) is Outcome.NOT_SETTLED
    assert int(Outcome.NOT_SETTLED) not in {int(e) for e in Event}  # no event shares the not-settled code
    assert [int(o) for o in KERNEL_OUTCOMES] == list(range(8))
    codes = outcome_codes([0, 0, 3, 6], [True, False, False, False])
    assert [Outcome(int(c)).label for c in codes] == ["recovered", "not-settled", "slip", "diverged"]


def test_labels_print_and_serialise_as_names():
    assert str(Event.TIP_TOE) == "tip-toe" and f"{Event.LIFT_OFF:>9}" == " lift-off"
    assert Event.from_label("joint-range") is Event.JOINT_RANGE
    assert json.loads(json.dumps(jsonable({"e": Event.DIVERGED, "o": [Outcome.NOT_SETTLED]}))) == {
        "e": "diverged",
        "o": ["not-settled"],
    }
    with pytest.raises(ValueError, match="Event must be one of none, tip-toe"):
        Event.from_label("fell")


def test_scalar_failure_code_matches_the_array_version():
    rng = np.random.default_rng(4)
    x = rng.normal(0.0, [0.8, 0.8, 6.0, 6.0], (400, 4))
    u = rng.normal(0.0, 4.0, (400, 2))
    ddq = forward_dynamics(x, u, NAO)[:, 2:]
    crit = FailureCriteria()
    codes = failure_codes(x, u, ddq, NAO, crit)
    scalar = [failure_code(*x[i], *ddq[i], u[i, 0], 0.0, param_vector(NAO), crit.vector()) for i in range(400)]
    assert codes.tolist() == scalar
    assert len(set(scalar)) >= 4  # the draws reach several events


def _code(x, u, criteria=None, push_force=0.0):
    x, u = np.asarray(x, float), np.asarray(u, float)
    ddq = forward_dynamics(x, u, NAO)[2:]
    return Event(int(failure_codes(x, u, ddq, NAO, criteria or FailureCriteria(), push_force=push_force))).label


def test_each_failure_event_from_a_constructed_state():
    assert _code([0, 0, 0, 0], [0, 0]) == "none"
    assert _code([0, 0, 0, 0], [-6.0, 0]) == "tip-toe"  # leg pushed back: CoP to the toe
    assert _code([0, 0, 0, 0], [4.0, 0]) == "tip-heel"
    assert _code([0, 0, 0, 0], [-1.0, 0], FailureCriteria(friction_coefficient=0.01)) == "slip"
    assert _code([0, 0, 12.0, 0], [0, 0]) == "lift-off"  # centripetal pull beyond gravity
    assert _code([0, 1.55, 0, 0], [0, 0]) == "joint-range"  # beyond HipPitch, inside pi/2
    assert _code([1.6, 0, 0, 0], [0, 0], FailureCriteria(foot=None, joint_range=None)) == "diverged"
    assert _code([0, 0, 0, 0], [0, 0], FailureCriteria(foot=None)) == "none"


def test_a_simulation_stops_at_the_first_event():
    push_toe = Controller(K=np.zeros((2, 4)), u0=np.array([-5.5, 0.0]), torque_limit=np.full(2, np.inf), name="c")
    traj = simulate(NAO, push_toe, np.zeros(4), duration=1.0, dt=1e-3, criteria=FailureCriteria())
    assert traj.metrics.event is Event.TIP_TOE and traj.metrics.event_time == 0.0 and traj.t.size == 1
    slow = Controller(K=np.zeros((2, 4)), u0=np.zeros(2), torque_limit=np.full(2, np.inf), name="none")
    traj = simulate(NAO, slow, [0.05, 0, 0, 0], duration=3.0, dt=1e-3, criteria=FailureCriteria(), method="rk4")
    assert traj.metrics.failed and traj.metrics.event in set(Event) and 0 < traj.metrics.event_time < 3.0
    rk4_event = traj.metrics.event
    ivp = simulate(NAO, slow, [0.05, 0, 0, 0], duration=3.0, dt=1e-3, criteria=FailureCriteria())
    assert ivp.metrics.event == rk4_event
    assert ivp.metrics.event_time == pytest.approx(traj.metrics.event_time, abs=2e-3)


def test_criteria_validation():
    with pytest.raises(ParameterError, match="friction_coefficient"):
        FailureCriteria(friction_coefficient=0.0)
    with pytest.raises(ParameterError, match="joint_range"):
        FailureCriteria(joint_range=((0.1, 1.0), (-1.0, 1.0)))


def test_failure_criteria_round_trip_through_json() -> None:
    from dataclasses import replace

    from biped_balance.model.contact import Stance

    for crit in (
        FailureCriteria(),
        FailureCriteria(foot=None, joint_range=None, friction_coefficient=0.4),
        replace(FailureCriteria(), stance=Stance("step", 0.05), divergence_limit=1.0),
    ):
        back = FailureCriteria.from_dict(json.loads(json.dumps(jsonable(crit.as_dict()))))
        assert back == crit


@pytest.mark.parametrize("mu", [0.0, -0.1, 10.5, 1e308, float("nan")])
def test_a_friction_coefficient_outside_its_physical_range_is_refused(mu):
    from biped_balance.model.events import MAX_FRICTION, FailureCriteria

    FailureCriteria(friction_coefficient=MAX_FRICTION)  # the end is allowed
    with pytest.raises(ParameterError, match=r"friction_coefficient must be within \(0, 10\]"):
        FailureCriteria(friction_coefficient=mu)

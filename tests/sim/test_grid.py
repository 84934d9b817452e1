"""Time grids: step counts, sample times and the controller hold, with their refusals."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.sim.grid import MAX_STEPS, SimulationError, check_positive, hold_steps, step_count, time_grid


def test_simulation_error_is_a_value_error():
    assert issubclass(SimulationError, ValueError)


def test_check_positive_returns_a_float():
    out = check_positive("dt", 3)
    assert out == 3.0
    assert type(out) is float
    assert check_positive("dt", 1e-300) == 1e-300


@pytest.mark.parametrize("value", [0, 0.0, -1.0, math.inf, -math.inf, math.nan, "1.0", None])
def test_check_positive_refuses_and_names_the_field(value):
    with pytest.raises(SimulationError, match=r"^horizon must be finite and > 0"):
        check_positive("horizon", value)


@pytest.mark.parametrize(("duration", "dt", "n"), [(4.0, 2e-3, 2000), (1.0, 0.1, 10), (0.3, 0.1, 3), (0.04, 0.1, 0)])
def test_step_count_rounds_the_quotient(duration, dt, n):
    assert step_count(duration, dt) == n
    # independent route: the nearest integer to the quotient
    assert abs(step_count(duration, dt) - duration / dt) <= 0.5


def test_step_count_at_the_cap_and_one_past():
    assert step_count(10.0, 1.0, cap=10) == 10
    with pytest.raises(SimulationError, match=r"duration / dt = 11 s / 1 s = 11 steps; at most 10"):
        step_count(11.0, 1.0, cap=10)


def test_step_count_refuses_an_infinite_quotient_with_both_names():
    with pytest.raises(SimulationError, match=r"^T / h = .* at most 1e\+08"):
        step_count(1e308, 1e-300, names=("T", "h"))
    assert MAX_STEPS == 100_000_000


@pytest.mark.parametrize(("duration", "dt", "field"), [(0.0, 0.1, "T"), (1.0, -0.1, "h"), (math.nan, 0.1, "T")])
def test_step_count_refusal_names_the_bad_field(duration, dt, field):
    with pytest.raises(SimulationError, match=rf"^{field} must be finite and > 0"):
        step_count(duration, dt, names=("T", "h"))


def test_time_grid_matches_linspace():
    t = time_grid(0.5, 0.1)
    assert t.dtype == np.float64
    assert t.shape == (6,)
    assert_allclose(t, np.linspace(0.0, 0.5, 6), rtol=0, atol=1e-15)
    t = time_grid(4.0, 2e-3)
    assert t.shape == (2001,)
    assert t[0] == 0.0
    assert_allclose(t[-1], 4.0, rtol=1e-12, atol=0)
    assert_allclose(np.diff(t), 2e-3, rtol=1e-9, atol=0)


@pytest.mark.parametrize(("duration", "dt"), [(0.55, 0.1), (0.04, 0.1), (1.0, 0.3)])
def test_time_grid_refuses_a_non_multiple(duration, dt):
    with pytest.raises(SimulationError, match=r"^duration \(.* s\) must be a whole multiple of dt"):
        time_grid(duration, dt)


@pytest.mark.parametrize(
    ("duration", "dt", "field"), [(-1.0, 0.1, "duration"), (1.0, 0.0, "dt"), (1.0, math.inf, "dt")]
)
def test_time_grid_refuses_a_bad_value(duration, dt, field):
    with pytest.raises(SimulationError, match=rf"^{field} must be finite and > 0"):
        time_grid(duration, dt)


def test_time_grid_refuses_too_many_steps():
    with pytest.raises(SimulationError, match=r"^duration / dt = .* at most"):
        time_grid(1e9, 1e-3)


def test_hold_steps():
    assert hold_steps(None, 1e-3) is None
    assert hold_steps(0.01, 1e-3) == 10
    assert hold_steps(1e-3, 1e-3) == 1
    assert hold_steps(0.02, 2e-3) == round(0.02 / 2e-3)


@pytest.mark.parametrize(("period", "dt"), [(0.0105, 1e-3), (4e-4, 1e-3)])
def test_hold_steps_refuses_a_non_multiple(period, dt):
    with pytest.raises(SimulationError, match=r"^period \(.* s\) must be a whole multiple of dt"):
        hold_steps(period, dt)


@pytest.mark.parametrize(("period", "dt", "field"), [(0.0, 1e-3, "period"), (-0.01, 1e-3, "period"), (0.01, 0.0, "dt")])
def test_hold_steps_refuses_a_bad_value(period, dt, field):
    with pytest.raises(SimulationError, match=rf"^{field} must be finite and > 0"):
        hold_steps(period, dt)


def test_hold_steps_refuses_too_many_steps_naming_period():
    with pytest.raises(SimulationError, match=r"^period / dt = .* at most"):
        hold_steps(1e6, 1e-6)

"""The recovery problem's model on plain numbers: the lock, the push, the settings (no CasADi needed)."""

from __future__ import annotations

import numpy as np
import pytest

from biped_balance.model.dynamics import forward_dynamics, param_vector
from biped_balance.model.params import ParameterError, preset
from biped_balance.model.pushes import apply_impulse
from biped_balance.studies.bound.recovery_model import (
    CONSTRAINTS,
    MODES,
    OcpSettings,
    check_mode,
    constraint_values,
    locked_hip_terms,
    mode_dynamics,
    unit_push_velocity,
)

NAO = preset("nao")


def test_locked_hip_torque_holds_the_hip_in_the_two_link_model() -> None:
    rng = np.random.default_rng(5)
    p = param_vector(NAO)
    for _ in range(20):
        q1, dq1, tau1 = rng.uniform(-0.8, 0.8), rng.uniform(-3, 3), rng.uniform(-6, 6)
        ddq1, tau2 = locked_hip_terms(q1, dq1, tau1, p)
        full = forward_dynamics([q1, 0.0, dq1, 0.0], [tau1, tau2], NAO)
        np.testing.assert_allclose(full[2:], [ddq1, 0.0], atol=1e-12)


def test_numbers_and_symbols_take_the_same_path() -> None:
    # On floats the mode dynamics are the toolkit's forward dynamics, and every constraint holds upright at rest.
    x, u = [0.05, -0.1, 0.3, -0.2], [1.0, -0.5]
    xdot, tau = mode_dynamics(x, u, list(param_vector(NAO)), "ankle+hip")
    np.testing.assert_allclose(xdot, forward_dynamics(x, u, NAO), rtol=1e-12, atol=1e-12)
    assert tau == (1.0, -0.5)
    g = constraint_values([0.0] * 4, [0.0, 0.0], list(param_vector(NAO)), "ankle+hip", OcpSettings())
    assert len(g) == len(CONSTRAINTS) and min(g) > 0


def test_a_bad_mode_is_named() -> None:
    assert check_mode("hip") == "hip"
    with pytest.raises(ParameterError, match="mode must be one of ankle, hip, ankle\\+hip"):
        check_mode("knee")


def test_unit_push_velocity_is_the_impulse_jump() -> None:
    h = NAO.l1 + NAO.lc2
    for mode in ("hip", "ankle+hip"):
        np.testing.assert_allclose(
            0.7 * unit_push_velocity(NAO, mode, h), apply_impulse(np.zeros(4), h, 0.7, NAO), rtol=1e-14
        )
    locked = unit_push_velocity(NAO, "ankle", h)
    # Angular momentum about the ankle: P h = I_ankle dq1 for the rigid body.
    from biped_balance.model.dynamics import mass_matrix

    np.testing.assert_allclose(locked[2] * mass_matrix(np.zeros(2), NAO)[0, 0], h, rtol=1e-14)
    assert locked[1] == locked[3] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"horizon": 0.015}, "horizon"), ({"dt": -1.0}, "dt"), ({"torque_limit": (0.0, 1.0)}, "torque_limit")],
)
def test_settings_refuse_bad_values(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError, match=field):
        OcpSettings(**kwargs)


def test_modes() -> None:
    assert MODES == ("ankle", "hip", "ankle+hip")


@pytest.mark.parametrize(
    "change, message",
    [
        ({"horizon": 2000.0}, r"= 2e\+05 holds of 2 substeps; at most 1000 holds"),
        ({"dt": 1e-300}, r"horizon / dt = 2 s / 1e-300 s"),
        ({"horizon": 10.0, "substeps": 50}, r"10000 RK4 steps \(holds x substeps\)"),
    ],
)
def test_the_problem_size_is_capped_before_it_is_built(change, message):
    from biped_balance.studies.bound.recovery_model import OcpSettings

    OcpSettings(horizon=10.0, substeps=10)  # 1000 holds at 1 ms: the largest allowed
    with pytest.raises(ParameterError, match=message):
        OcpSettings(**change)

"""Open-loop replay of a torque history: margins, events and tracking, without the optimiser."""

from __future__ import annotations

import numpy as np

from biped_balance.model.params import preset
from biped_balance.studies.bound.recovery_model import OcpSettings, unit_push_velocity
from biped_balance.studies.bound.resimulation import open_loop_torque, replay

NAO = preset("nao")
OCP = OcpSettings(horizon=1.0)


def test_rest_under_zero_torque_stays_at_rest_and_tracks() -> None:
    n = OCP.steps
    traj, m = replay(
        NAO, "ankle+hip", np.zeros((n, 2)), np.zeros(4), OCP, dt=5e-3, reference=np.zeros((n + 1, 4)), every=2
    )
    assert m.event == "none" and m.survived and m.tracks
    assert m.deviation == 0.0 and m.final == 0.0
    np.testing.assert_allclose(traj.x, 0.0, atol=0.0)
    # At rest the body's weight acts at the ankle and the feet's at their CoM: CoP = m_f x_f / (m1 + m2 + m_f).
    foot = OCP.criteria.foot
    cop = foot.mass * foot.com_x / (NAO.m1 + NAO.m2 + foot.mass)
    np.testing.assert_allclose((m.toe, m.heel), (foot.toe - cop, foot.heel + cop), rtol=0, atol=1e-12)


def test_a_push_without_torque_falls_and_does_not_count() -> None:
    n = OCP.steps
    x0 = 1.0 * unit_push_velocity(NAO, "ankle+hip", NAO.l1 + NAO.lc2)
    _, m = replay(NAO, "ankle+hip", np.zeros((n, 2)), x0, OCP, dt=5e-3, reference=np.zeros((n + 1, 4)), every=2)
    assert m.event != "none" and not m.survived and m.final == np.inf and not m.tracks


def test_the_torque_history_is_held_and_the_modes_applied() -> None:
    control = np.array([[1.0, 2.0], [3.0, 4.0]])
    held = open_loop_torque(NAO, "ankle+hip", control, 0.01)
    np.testing.assert_array_equal(held(0.0, np.zeros(4)), [1.0, 2.0])
    np.testing.assert_array_equal(held(0.015, np.zeros(4)), [3.0, 4.0])
    np.testing.assert_array_equal(held(5.0, np.zeros(4)), [3.0, 4.0])  # past the end: the last hold
    assert open_loop_torque(NAO, "hip", control, 0.01)(0.0, np.zeros(4))[0] == 0.0  # passive ankle
    # Locked hip at rest upright: the holding torque balances the ankle torque's reaction on the trunk.
    locked = open_loop_torque(NAO, "ankle", control, 0.01)(0.0, np.zeros(4))
    assert locked[0] == 1.0 and locked[1] != 2.0

"""The MPC's condensed QP: the discrete LQR when unconstrained, first-order contact rows, delay, ZOH."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.analysis import zoh
from biped_balance.control.dlqr import dlqr
from biped_balance.control.mpc import build_mpc, linear_contact_rows, mpc_model
from biped_balance.control.mpc_policy import MPCSolver
from biped_balance.control.mpc_settings import MPCSettings
from biped_balance.model.contact import cop_from_foot_wrench
from biped_balance.model.dynamics import forward_dynamics
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import preset

pytest.importorskip("daqp")

NAO = preset("nao")
SHORT = MPCSettings(horizon=20, contact_correction=0)  # the purely linear MPC (no nonlinear bound shift)


@pytest.fixture(scope="module")
def mpc():
    return build_mpc(NAO, SHORT)


def test_unconstrained_mpc_is_the_discrete_lqr(mpc):
    # Reference: design.dlqr on the same prediction model (DARE + Hewer refinement), same Q, R per sample.
    design = dlqr(mpc_model(NAO, SHORT), SHORT.period, Q=np.diag(SHORT.Q), R=np.diag(SHORT.R))
    solver = MPCSolver(mpc)
    rng = np.random.default_rng(3)
    for x0 in rng.normal(scale=[2e-3, 2e-3, 1e-2, 1e-2], size=(20, 4)):
        expected = -design.K @ x0
        step = solver.solve_qp(x0)  # through DAQP, no shortcut
        assert step.status == 1 and step.feasible
        assert_allclose(step.u, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
        assert_allclose(solver.step(x0).u, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())


def test_contact_rows_are_the_first_order_foot_wrench():
    # Central differences of the nonlinear CoP (foot_wrench route) with the model's own accelerations.
    model = mpc_model(NAO, MPCSettings(friction="tangent"))
    cop_row, offset, _, _ = linear_contact_rows(model, NAO_FOOT)

    def cop(z):
        x, u = z[:4], z[4:]
        ddq = forward_dynamics(x, u, NAO)[2:]
        return float(cop_from_foot_wrench(x, u, ddq, NAO, NAO_FOOT))

    eps = 1e-6
    fd = np.array([(cop(eps * e) - cop(-eps * e)) / (2 * eps) for e in np.eye(6)])
    assert_allclose(cop(np.zeros(6)), offset, rtol=1e-12)
    assert_allclose(cop_row, fd, rtol=1e-6, atol=1e-9)


def test_delay_prediction_is_exact_on_the_linear_plant():
    # A one-period measurement delay, predicted with the applied input, gives the undelayed moves.
    now = build_mpc(NAO, SHORT)
    late = build_mpc(NAO, replace(SHORT, delay=1))
    a, b = MPCSolver(now), MPCSolver(late)
    previous = np.array([0.0, 0.0, 1.0, -0.2])  # x_{-1}, with u_{-1} = 0 (the solver's initial memory)
    x = now.Ad @ previous
    for _ in range(60):
        ua = a.step(x).u
        ub = b.step(previous).u
        assert_allclose(ub, ua, rtol=1e-8, atol=1e-10)
        previous, x = x, now.Ad @ x + now.Bd_torque @ ua


def test_zoh_of_the_mpc_is_the_library_zoh(mpc):
    Ad, Bd = zoh(mpc.model.A, mpc.model.B_torque, SHORT.period)
    assert_allclose(mpc.Ad, Ad, rtol=1e-14, atol=0)
    assert_allclose(mpc.Bd_torque, Bd, rtol=1e-14, atol=0)

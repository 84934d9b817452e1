"""The MPC's compiled step (numba, dual QP) against the numpy step with DAQP: step by step and in closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from biped_balance.control.mpc import build_mpc
from biped_balance.control.mpc_kernel import LAW_CODE, memory_size, mpc_kernel_data
from biped_balance.control.mpc_policy import MPCPolicy
from biped_balance.control.mpc_settings import MPCSettings
from biped_balance.control.strategies import StrategySettings
from biped_balance.model.dynamics import param_vector
from biped_balance.model.params import preset
from biped_balance.model.pushes import Push
from biped_balance.sim.kernel import compiled
from biped_balance.sim.policy_loop import run_policy_batch

pytest.importorskip("daqp")

NAO = preset("nao")
TRUNK = NAO.l1 + NAO.lc2


@pytest.fixture(scope="module", params=[0, 1], ids=["no-delay", "delay"])
def mpc(request):
    return build_mpc(NAO, MPCSettings(delay=request.param))


@pytest.mark.parametrize("start", [0.0, 0.2], ids=["push-at-0", "push-later"])
def test_each_step_matches_the_daqp_step(mpc, start):
    # Along a closed-loop trajectory after a hard push (the benchmark's case), the compiled step from the same
    # measured states and memory gives DAQP's plan: the whole input sequence within 1e-8 N·m on every step whose
    # QP DAQP solved without a soft violation, the same shortcut (no QP) on the others.  The trajectory's first QP
    # (warm-started from the rows the unconstrained optimum violates) at its first step, with no plan yet, and
    # after 0.2 s of steps without a QP, with one.
    s = StrategySettings()
    ref = MPCPolicy(mpc)
    run = run_policy_batch(
        NAO,
        ref,
        np.zeros((1, 4)),
        duration=1.0,
        dt=s.dt,
        period=mpc.settings.period,
        pushes=[Push("impulse", 2.4, TRUNK, start=start)],
        criteria=s.criteria,
        band=s.band,
        record=True,
        compiled=False,
    )
    assert run.x is not None
    hold = round(mpc.settings.period / s.dt)
    states = run.x[0, ::hold][:60]
    data = mpc_kernel_data(mpc)
    n = mpc.u_max.size
    mem = np.zeros((1, memory_size(data)))
    out = np.zeros((1, 2))
    status = np.zeros(1, dtype=np.int64)
    policy = MPCPolicy(mpc)
    policy.start(1)
    solved = 0
    for x in states:
        before = policy.qp_solves
        u = policy.torque(x[None].copy(), np.zeros(1, dtype=np.intp))
        compiled().mpc(data, param_vector(NAO), x[None].copy(), mem, out, status)
        plan = mem[0, 5 : 5 + n]
        assert (status[0] == 0) == (policy.qp_solves == before)
        if policy.feasible[0][-1]:
            assert status[0] >= 0
            assert_allclose(plan, policy._U_prev[0], rtol=0, atol=1e-8)
            assert_allclose(out[0], u[0], rtol=0, atol=1e-8)
            solved += policy.qp_solves > before
    assert solved >= 10


def test_compiled_loop_matches_the_numpy_loop(mpc):
    # run_policy_batch sends the MPC to the kernel (law code 2); compiled=False keeps the numpy loop with DAQP:
    # the same events and verdicts on pushes that recover and that fail, states within 1e-8 rad.
    s = StrategySettings()
    pushes = [Push("impulse", m, TRUNK) for m in (-1.4, -0.6, 1.0, 2.0, 2.6, 3.2)]
    kwargs = dict(
        duration=1.5, dt=s.dt, period=mpc.settings.period, pushes=pushes, criteria=s.criteria, band=s.band, record=True
    )
    policy = MPCPolicy(mpc)
    assert policy.kernel_law()[0] == LAW_CODE
    got = run_policy_batch(NAO, policy, np.zeros((len(pushes), 4)), **kwargs)
    ref_policy = MPCPolicy(mpc)
    ref = run_policy_batch(NAO, ref_policy, np.zeros((len(pushes), 4)), compiled=False, **kwargs)
    assert got.infeasible is not None and ref.infeasible is None  # which path ran
    assert_array_equal(got.event, ref.event)
    assert got.event.any() and not got.event.all()
    assert_array_equal(got.recovered, ref.recovered)
    assert_array_equal(got.event_time, ref.event_time)
    assert got.x is not None and ref.x is not None
    assert_allclose(got.x, ref.x, rtol=0, atol=1e-8)
    assert policy.infeasible == int(got.infeasible.sum())


def test_contact_wrench_is_accel_then_foot_wrench_at_random_states():
    # the compiled step's one-trig wrench against the library's two functions (numpy, libm) on the same states
    import numba

    from biped_balance.control.mpc_kernel import contact_wrench_terms
    from biped_balance.model.contact import foot_wrench_terms
    from biped_balance.model.dynamics import accel_terms
    from biped_balance.model.nao import NAO_FOOT as foot

    compiled()  # registers the library's functions for numba
    wrench = numba.njit(contact_wrench_terms)
    rng = np.random.default_rng(7)
    p = param_vector(NAO)
    for _ in range(200):
        q1, q2 = rng.uniform(-0.6, 0.6, 2)
        w1, w2 = rng.normal(scale=[2.0, 4.0])
        u1, u2 = rng.uniform(-6.0, 6.0, 2)
        got = wrench(q1, q2, w1, w2, u1, u2, p, foot.sole_height, foot.mass, foot.com_x)
        a1, a2 = accel_terms(q1, q2, w1, w2, u1, u2, p)
        want = foot_wrench_terms(q1, q2, w1, w2, a1, a2, u1, 0.0, p, (foot.sole_height, foot.mass, foot.com_x))
        assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_packed_contact_check_blocks_are_the_corrected_rows_copied(mpc):
    # the check after the contact correction reads these copies (contact order) instead of gathering by row: they
    # must be the corrected rows' entries exactly, so that the check compares the very same values
    from biped_balance.control import mpc_kernel as mk

    M = mpc_kernel_data(mpc)
    rows, ncon = int(M[mk._N_ROWS]), int(M[mk._N_CONTACT])
    r = mk._block(M, mk._O_CIDX, 6 * ncon).reshape(ncon, 6)[:, 0].astype(int)
    assert_array_equal(r, np.flatnonzero((mpc.kind <= 1) & (mpc.stage < mpc.settings.contact_correction)))
    CX = mk._block(M, mk._O_CX, 4 * rows).reshape(4, rows)
    assert_array_equal(mk._block(M, mk._O_CXC, 4 * ncon).reshape(4, ncon), CX[:, r])
    assert_array_equal(mk._block(M, mk._O_LOC, ncon), mk._block(M, mk._O_LO, rows)[r])
    assert_array_equal(mk._block(M, mk._O_HIC, ncon), mk._block(M, mk._O_HI, rows)[r])
    assert np.isfinite(mk._block(M, mk._O_LOC, ncon)).any()  # real bounds, not the check's -inf placeholders

"""The MPC's compiled step (numba, dual QP) against the numpy step with DAQP: step by step and in closed loop."""

from __future__ import annotations

import math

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


def test_wrench_tanh_terms_is_the_wrench_after_its_tanh():
    # the contact bound evaluates wrench_tanh_terms in interval arithmetic for contact_wrench_terms: the same
    # statements (source text) and, compiled, the same floats bit for bit from the same sin, cos and tanh
    import inspect

    import numba

    from biped_balance.control import mpc_kernel as mk
    from biped_balance.model.nao import NAO_FOOT as foot

    def tail(fn):
        lines = inspect.getsource(fn).splitlines()
        body = lines[next(i for i, s in enumerate(lines) if s.strip().startswith("s12 = ")) :]
        # the wrench's own sin, cos and tanh lines (its inputs in wrench_tanh_terms) left out
        return [s for s in body if not s.strip().startswith(("z1, z2 =", "e1 =", "e2 =", "t1 =", "t2 ="))]

    assert tail(mk.contact_wrench_terms) == tail(mk.wrench_tanh_terms)
    compiled()
    from biped_balance.model.vector_math import exp_neg_terms, sincos_terms

    tanh_wrench = numba.njit(mk.wrench_tanh_terms)

    @numba.njit(fastmath={"contract"}, error_model="numpy")
    def both(X, p, h, mf, fxc, out):  # type: ignore[no-untyped-def]
        for i in range(X.shape[0]):
            q1, q2, w1, w2, u1, u2 = X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5]
            out[i, 0], out[i, 1], out[i, 2] = mk.contact_wrench_terms(q1, q2, w1, w2, u1, u2, p, h, mf, fxc)
            s1, c1 = sincos_terms(q1)
            s2, c2 = sincos_terms(q2)
            e1 = exp_neg_terms(-2.0 * abs(p[12] * w1))
            e2 = exp_neg_terms(-2.0 * abs(p[12] * w2))
            t1 = math.copysign((1.0 - e1) / (1.0 + e1), p[12] * w1)
            t2 = math.copysign((1.0 - e2) / (1.0 + e2), p[12] * w2)
            out[i, 3], out[i, 4], out[i, 5] = tanh_wrench(s1, c1, s2, c2, w1, w2, t1, t2, u1, u2, p, h, mf, fxc)

    rng = np.random.default_rng(11)
    X = np.column_stack(
        [rng.uniform(-0.6, 0.6, (2000, 2)), rng.normal(scale=2.0, size=(2000, 2)), rng.uniform(-6, 6, (2000, 2))]
    )
    out = np.empty((2000, 6))
    both(X, param_vector(NAO), foot.sole_height, foot.mass, foot.com_x, out)
    assert_array_equal(out[:, :3], out[:, 3:])


def _skip_check():
    """A compiled replay that, per step, computes both the bound's verdict and the full correction.

    Per row of ``X`` (a trajectory's states; ``starts`` resets the memory): whether the bound applied, the
    largest ``|shift_c| / B_c``, whether the step skips the correction, the full check's failures (0: no QP),
    the step's status, and whether the step's move differs from the unconstrained optimum's where it skipped.
    """
    import numba

    from biped_balance.control import mpc_kernel as mk

    compiled()

    # compiled as compiled().mpc is (no fastmath), so that the unconstrained move is the step's to the bit
    @numba.njit
    def bound_row(M, p, X, t, mem, out):  # type: ignore[no-untyped-def]
        # row t of out from the memory before the step: the bound's verdict, the full check, the unconstrained move
        n, nu, ncon, rows = int(M[mk._N_U]), int(M[mk._NU]), int(M[mk._N_CONTACT]), int(M[mk._N_ROWS])
        sc, inputs = mk._block(M, mk._O_CONST, mk._N_SCALARS), mk._block(M, mk._O_INPUTS, nu)
        umax = mk._block(M, mk._O_UMAX, n)
        CX, LOM, HIM = mk._block(M, mk._O_CX, 4 * rows), mk._block(M, mk._O_LOM, rows), mk._block(M, mk._O_HIM, rows)
        y1, y2, y3, y4 = X[t, 0], X[t, 1], X[t, 2], X[t, 3]
        x_0, x_1, x_2, x_3 = y1, y2, y3, y4
        if int(M[mk._DELAY]) != 0:  # the step's delay prediction, as mpc_step_terms makes it
            Ad, Bt = mk._block(M, mk._O_AD, 16), mk._block(M, mk._O_BDT, 8)
            v1, v2 = mem[1], mem[2]
            x_0 = Ad[0] * y1 + Ad[1] * y2 + Ad[2] * y3 + Ad[3] * y4 + Bt[0] * v1 + Bt[1] * v2
            x_1 = Ad[4] * y1 + Ad[5] * y2 + Ad[6] * y3 + Ad[7] * y4 + Bt[2] * v1 + Bt[3] * v2
            x_2 = Ad[8] * y1 + Ad[9] * y2 + Ad[10] * y3 + Ad[11] * y4 + Bt[4] * v1 + Bt[5] * v2
            x_3 = Ad[12] * y1 + Ad[13] * y2 + Ad[14] * y3 + Ad[15] * y4 + Bt[6] * v1 + Bt[7] * v2
        U = mk._times_state(mk._block(M, mk._O_UNC, n * 4), x_0, x_1, x_2, x_3, n)
        guess = np.empty(n)
        if mem[0] == 0.0:
            for i in range(n):
                guess[i] = min(max(U[i], -umax[i]), umax[i])
        else:
            for i in range(n - nu):
                guess[i] = mem[mk._PLAN + nu + i]
            for i in range(nu):
                guess[n - nu + i] = mem[mk._PLAN + n - nu + i]
        xw = mk._predicted(M, x_0, x_1, x_2, x_3, guess, nu, inputs)
        lo_b, hi_b = np.empty(ncon), np.empty(ncon)
        have = mk._contact_bound(M, p, xw, guess, ncon, nu, inputs, lo_b, hi_b)
        lo, hi = mk._contact_shift(M, p, x_0, x_1, x_2, x_3, guess, ncon, n, nu, sc, inputs)
        worst = 0.0
        if have:
            for c in range(ncon):
                worst = max(worst, max(abs(lo[c]), abs(hi[c])) / lo_b[c])
        fails = 0
        for i in range(n):
            fails += 0 if abs(U[i]) <= umax[i] else 1
        for r in range(rows):
            v = CX[r] * x_0 + CX[rows + r] * x_1 + CX[2 * rows + r] * x_2 + CX[3 * rows + r] * x_3
            fails += 0 if (v <= HIM[r]) & (v >= LOM[r]) else 1
        skip = have and fails == 0 and mk._contact_fails(M, x_0, x_1, x_2, x_3, lo_b, hi_b, ncon) == 0
        full = fails + mk._contact_fails(M, x_0, x_1, x_2, x_3, lo, hi, ncon)
        U0, U1 = 0.0, 0.0
        for col in range(nu):
            if int(inputs[col]) == 0:
                U0 = U[col]
            else:
                U1 = U[col]
        out[t, 0] = 1.0 if have else 0.0
        out[t, 1] = worst
        out[t, 2] = 1.0 if skip else 0.0
        out[t, 3] = full
        out[t, 6], out[t, 7] = U0, U1

    # the step itself through the MPC's compiled rows (compiled once for the whole suite: calling
    # mpc_step_terms from here compiled it again, 26 s of this test)
    step = compiled().mpc

    def check(M, p, X, starts, mem, out):  # type: ignore[no-untyped-def]
        res = np.zeros((len(X), 8))
        memory, move, status = mem.reshape(1, -1), np.zeros((1, 2)), np.zeros(1, dtype=np.int64)
        for t in range(len(X)):
            if starts[t]:
                memory[:] = 0.0
            bound_row(M, p, X, t, memory[0], res)
            step(M, p, X[t : t + 1], memory, move, status)
            res[t, 4] = status[0]
            res[t, 5] = 1.0 if res[t, 2] == 1.0 and (move[0, 0] != res[t, 6] or move[0, 1] != res[t, 7]) else 0.0
        out[:] = res[:, :6]

    return check


@pytest.fixture(scope="module")
def skip_check():
    return _skip_check()


def _random_states(rng, k, scale):
    return rng.normal(size=(k, 4)) * np.array([scale, scale, 5 * scale, 5 * scale])


def test_contact_bound_bounds_every_correction_and_the_skip_is_the_full_step(mpc, skip_check):
    # Along closed-loop trajectories after pushes of every size (the benchmark's batch, shorter) and from random
    # states (fresh trajectories and continuations of random plans): wherever the bound applies, every corrected
    # contact row's computed shift is within it; wherever the step skips the correction, the full computation's
    # check passes too (no QP) and the step's move is the unconstrained optimum's, bit for bit.  The skip triggers
    # on most steps that need no QP.
    s = StrategySettings()
    policy = MPCPolicy(mpc)
    impulses = np.linspace(-1.4, 2.8, 12)
    run = run_policy_batch(
        NAO,
        policy,
        np.zeros((impulses.size, 4)),
        duration=2.0,
        dt=s.dt,
        period=mpc.settings.period,
        pushes=[Push("impulse", m, TRUNK) for m in impulses],
        criteria=s.criteria,
        band=s.band,
        record=True,
    )
    assert run.x is not None
    hold = round(mpc.settings.period / s.dt)
    xs = [run.x[i, ::hold][:-1] for i in range(impulses.size)]
    xs = [x[np.isfinite(x).all(axis=1)] for x in xs]
    rng = np.random.default_rng(3)
    sets = [
        (np.vstack(xs), np.concatenate([np.arange(len(x)) == 0 for x in xs])),
        *((_random_states(rng, 4000, scale), rng.random(4000) < 0.3) for scale in (0.003, 0.02, 0.1)),
    ]
    M, p = mpc_kernel_data(mpc), param_vector(NAO)
    rates = []
    for X, starts in sets:
        out = np.zeros((len(X), 6))
        skip_check(M, p, np.ascontiguousarray(X), starts, np.zeros(memory_size(M)), out)
        have, skip = out[:, 0] == 1.0, out[:, 2] == 1.0
        assert have.any()
        assert out[have, 1].max() <= 1.0  # |shift_c| <= B_c
        assert (out[skip, 3] == 0).all() and (out[skip, 4] == 0).all()  # skipped: no QP in the full check either
        assert out[:, 5].sum() == 0  # and the very move
        assert_array_equal(out[:, 3] == 0, out[:, 4] == 0)  # no QP exactly where the full check passes
        rates.append(skip.sum() / (out[:, 4] == 0).sum())
    # near upright, and along the trajectories without a delay (with one, most of these pushes topple NAO)
    assert rates[1] > 0.5 and (mpc.settings.delay != 0 or rates[0] > 0.6)


def test_contact_bound_holds_at_random_states_of_every_level():
    # The bound's table against the compiled wrench directly: random (state, torque) points spread over the
    # levels' boxes (corners included, velocities up to the largest box), each point's residuals (CoP; the force's
    # plus the cone's widening) within c + sum Z_i D_i + sum tau_j D_Tj of the level its largest scaled entry picks.
    import numba

    from biped_balance.control import mpc_bound as mb
    from biped_balance.control import mpc_kernel as mk
    from biped_balance.control.mpc import linear_contact_rows
    from biped_balance.model.nao import NAO_FOOT as foot

    compiled()
    mpc = build_mpc(NAO, MPCSettings())
    cop_row, cop_offset, fx_row, fz0 = linear_contact_rows(mpc.model, mpc.foot)
    scales = mb.bound_scales(float(np.max(mpc.u_max)))
    p = param_vector(NAO)
    table = mb.contact_bound_table(
        p.tolist(),
        (foot.sole_height, foot.mass, foot.com_x),
        cop_row.tolist(),
        cop_offset,
        fx_row.tolist(),
        fz0,
        mpc.friction_limit,
        scales,
        mk.wrench_tanh_terms,
        mk._LEVELS,
    )
    assert np.isfinite(table[3:]).all() and np.all(np.diff(table[3:, :, 1:7], axis=0) <= 0)  # nested boxes
    crow = np.concatenate([cop_row, fx_row])

    @numba.njit(fastmath={"contract"}, error_model="numpy")
    def residuals(Z, p, h, mf, fxc, crow, off, fz0, flim, out):  # type: ignore[no-untyped-def]
        for i in range(Z.shape[0]):
            fx, fz, cop = mk.contact_wrench_terms(Z[i, 0], Z[i, 1], Z[i, 2], Z[i, 3], Z[i, 4], Z[i, 5], p, h, mf, fxc)
            lin_cop = 0.0
            lin_fx = 0.0
            for j in range(6):
                lin_cop += crow[j] * Z[i, j]
                lin_fx += crow[6 + j] * Z[i, j]
            out[i, 0] = abs(cop - (lin_cop + off))
            out[i, 1] = abs(fx - lin_fx) + abs(flim * (fz - fz0))

    rng = np.random.default_rng(5)
    k = 60_000
    level = rng.integers(3, mk._LEVELS, k)
    unit = rng.uniform(-1.0, 1.0, (k, 6))
    corner = rng.random(k) < 0.3
    unit[corner] = np.sign(unit[corner])
    Z = unit * scales * np.ldexp(1.0, -level)[:, None]
    out = np.empty((k, 2))
    residuals(Z, p, foot.sole_height, foot.mass, foot.com_x, crow, cop_offset, fz0, mpc.friction_limit, out)
    a = np.abs(Z)
    t = np.max(a / scales, axis=1)
    lv = np.clip(-np.frexp(t)[1], 0, mk._LEVELS - 1)
    assert np.all(t <= np.ldexp(1.0, -lv))
    tau = np.minimum(1.0, p[12] * (1 + mb.SLACK) * a[:, 2:4] + 2.0**-47)
    for kind in (0, 1):
        T = table[lv, kind]
        bound = T[:, 0] + np.sum(T[:, 1:7] * a, axis=1) + np.sum(T[:, 7:9] * tau, axis=1)
        assert np.all(out[:, kind] <= bound)
        assert np.median(out[:, kind] / bound) > 1e-3  # and not vacuous


def test_norm_weights_prove_the_rows_and_moves_pass(mpc):
    # where sum a_i |x_i| <= 1 every plain row at the unconstrained optimum and every move is within its bound,
    # as the step's loops compute them (the step then skips those loops); random states around that edge
    from biped_balance.control import mpc_kernel as mk

    M = mpc_kernel_data(mpc)
    rows, n = int(M[mk._N_ROWS]), int(M[mk._N_U])
    a = mk._block(M, mk._O_BINV, 13)[9:13]
    CX = mk._block(M, mk._O_CX, 4 * rows).reshape(4, rows)
    LOM, HIM = mk._block(M, mk._O_LOM, rows), mk._block(M, mk._O_HIM, rows)
    UNC, umax = mk._block(M, mk._O_UNC, 4 * n).reshape(4, n), mk._block(M, mk._O_UMAX, n)
    rng = np.random.default_rng(9)
    X = rng.normal(size=(20000, 4)) * rng.uniform(0.0, 0.6, (20000, 1))
    X /= (np.abs(X) @ a)[:, None] * rng.uniform(0.98, 1.02, (20000, 1))  # sums spread around 1
    small = np.abs(X) @ a <= 1.0
    assert 0.2 < small.mean() < 0.8
    V = X[small] @ CX
    U = X[small] @ UNC
    assert np.all((V <= HIM) & (V >= LOM)) and np.all(np.abs(U) <= umax)
    # the margin is used: some rows come within 1 % of a bound
    assert np.max(np.abs(V[:, np.isfinite(HIM)]) / np.minimum(HIM, -LOM)[np.isfinite(HIM)]) > 0.99

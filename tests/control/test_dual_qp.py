"""The numba dual active-set QP solver against DAQP: random QPs and the MPC's own QPs in closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control import qp
from biped_balance.control.dual_qp import column_layout, prediction_layout, prepare_qp, row_spans, solve_dual_qp
from biped_balance.control.mpc import build_mpc
from biped_balance.control.mpc_kernel import mpc_dual_qp
from biped_balance.control.mpc_policy import MPCPolicy, MPCSolver
from biped_balance.control.mpc_settings import MPCSettings
from biped_balance.control.strategies import StrategySettings
from biped_balance.model.params import preset
from biped_balance.model.pushes import Push
from biped_balance.sim.policy_loop import run_policy_batch

pytest.importorskip("daqp")

NAO = preset("nao")


def test_random_qps_match_daqp_cold_and_warm():
    # 6 variables, a box and 15 unit-norm two-sided rows (one one-sided): the same status as DAQP, the same
    # minimiser to 1e-9; warm-started from the solution's active set after a change of f, the same again
    daqp = qp.import_daqp()
    rng = np.random.default_rng(0)
    solved = infeasible = 0
    for _ in range(200):
        n, m = 6, 15
        L = rng.normal(size=(n, n))
        H = L @ L.T + 0.5 * np.eye(n)
        G = rng.normal(size=(m, n))
        G /= np.linalg.norm(G, axis=1)[:, None]
        A = np.vstack([np.eye(n), G])
        lo = np.concatenate([-np.full(n, 2.0), rng.uniform(-2, 0, m)])
        hi = np.concatenate([np.full(n, 2.0), rng.uniform(-0.3, 2, m)])
        lo[n + 3] = -np.inf
        data = prepare_qp(H, A)
        f = rng.normal(size=n) * 3
        active = None
        for _ in range(2):  # cold, then warm-started from the cold solution's active set with another f
            got = solve_dual_qp(data, f, lo, hi, warm=active)
            ref, _, flag, _ = daqp.solve(H, f, A, hi, np.where(np.isfinite(lo), lo, -1e30))
            assert (got.status == 1) == (flag == 1)
            if flag == 1:
                solved += 1
                assert_allclose(got.x, ref, rtol=0, atol=1e-9)
            else:
                infeasible += 1
            active, f = got.active, f + rng.normal(size=n) * 0.3
    assert solved > 100 and infeasible > 10


class _Recording(MPCSolver):
    def solve_qp(self, x0, bounds=None):
        step = super().solve_qp(x0, bounds)
        self.log.append((id(self), np.array(x0), bounds, step))
        return step


class _RecordingPolicy(MPCPolicy):
    def start(self, batch):
        super().start(batch)
        self.log = []

    def make_solver(self):
        solver = _Recording(self.mpc)
        solver.log = self.log
        return solver


def test_the_mpc_qps_match_daqp_warm_started():
    # The very QPs the MPC solves in closed loop after pushes (benchmarks/mpc.py's, shorter): every one DAQP solves
    # without a soft violation (status 1, where the soft QP is the hard one), solved again warm-started from the
    # previous QP of the same trajectory: the whole input sequence within 1e-8 N·m of DAQP's, with the scan's A x by
    # columns and from the prediction layout (the compiled step's).
    s = StrategySettings()
    mpc = build_mpc(NAO, MPCSettings())
    policy = _RecordingPolicy(mpc)
    trunk = NAO.l1 + NAO.lc2
    pushes = [Push("impulse", m, trunk) for m in (2.0, 2.4, -1.2)]
    run_policy_batch(
        NAO,
        policy,
        np.zeros((3, 4)),
        duration=1.0,
        dt=s.dt,
        period=mpc.settings.period,
        pushes=pushes,
        criteria=s.criteria,
        band=s.band,
        compiled=False,  # the numpy loop with DAQP: the QPs it solves are logged
    )
    by_columns = prepare_qp(mpc.H, np.vstack([np.eye(mpc.u_max.size), mpc.G]))
    by_prediction = mpc_dual_qp(mpc)
    assert by_prediction.prediction.size and np.array_equal(by_prediction.A, by_columns.A)
    for data in (by_columns, by_prediction):
        active: dict[int, np.ndarray] = {}
        compared, warm_iterations, cold_iterations = 0, 0, 0
        for key, x0, bounds, step in policy.log:
            lower, upper = bounds if bounds is not None else mpc.row_bounds(x0[None])
            lo = np.concatenate([-mpc.u_max, np.ravel(lower)])
            hi = np.concatenate([mpc.u_max, np.ravel(upper)])
            got = solve_dual_qp(data, mpc.F @ x0, lo, hi, warm=active.get(key))
            cold = solve_dual_qp(data, mpc.F @ x0, lo, hi)
            if step.status == 1:
                assert got.status == 1 and cold.status == 1
                assert_allclose(got.x, step.U, rtol=0, atol=1e-8)
                assert_allclose(cold.x, step.U, rtol=0, atol=1e-8)
                compared += 1
                warm_iterations += got.iterations
                cold_iterations += cold.iterations
            active[key] = got.active
        assert compared >= 30
        assert warm_iterations < cold_iterations  # the warm start saves active-set changes


def test_bad_data_is_refused():
    with pytest.raises(ValueError, match="positive definite"):
        prepare_qp(-np.eye(2), np.eye(2))
    with pytest.raises(ValueError, match="entries"):
        solve_dual_qp(prepare_qp(np.eye(2), np.eye(2)), np.zeros(3), np.zeros(2), np.ones(2))


def test_row_spans_are_the_first_and_past_last_nonzero_columns():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(30, 9)) * (rng.random((30, 9)) < 0.3)
    A[4] = 0.0  # an empty row
    spans = row_spans(A)
    for r in range(A.shape[0]):
        nz = np.flatnonzero(A[r])
        assert tuple(spans[r]) == ((nz[0], nz[-1] + 1) if nz.size else (0, 0))


def test_a_span_that_misses_a_nonzero_entry_or_leaves_the_row_is_refused():
    import dataclasses

    qp = prepare_qp(np.eye(3), [[0.0, 1.0, 2.0], [1.0, 0.0, 0.0]])
    assert tuple(map(tuple, qp.span)) == ((1.0, 3.0), (0.0, 1.0))
    wide = dataclasses.replace(qp, span=np.array([[0.0, 3.0], [0.0, 3.0]]))  # wider is only slower
    assert wide.span[0, 0] == 0.0
    for bad in ([[2.0, 3.0], [0.0, 1.0]], [[1.0, 2.0], [0.0, 1.0]], [[1.0, 4.0], [0.0, 1.0]], [[1.0, 3.0]]):
        with pytest.raises(ValueError, match="span must"):
            dataclasses.replace(qp, span=np.array(bad))


def test_sparse_rows_give_the_dense_answer():
    # the violation scan over each row's span only: the same minimiser as the rows made dense by a tiny fill
    rng = np.random.default_rng(5)
    n = 12
    M = rng.normal(size=(n, n))
    H = M @ M.T + n * np.eye(n)
    A = np.tril(rng.normal(size=(3 * n, n)), k=0)[:, ::-1] * (rng.random((3 * n, n)) < 0.6)
    f = rng.normal(size=n)
    lo, hi = -np.abs(rng.normal(size=3 * n)) * 0.3, np.abs(rng.normal(size=3 * n)) * 0.3
    sparse = solve_dual_qp(prepare_qp(H, A), f, lo, hi)
    dense_qp = prepare_qp(H, A)
    dense_qp = type(dense_qp)(H=dense_qp.H, A=dense_qp.A, J=dense_qp.J, span=np.tile([0.0, n], (3 * n, 1)))
    dense = solve_dual_qp(dense_qp, f, lo, hi)
    assert sparse.status == dense.status == 1
    assert_allclose(sparse.x, dense.x, rtol=0, atol=1e-12)


@pytest.mark.parametrize("wide", [False, True], ids=["spans", "wider-spans"])
def test_the_column_layout_gives_each_rows_sum_in_ascending_columns(wide):
    # the scan's A x by columns (rows reordered, each column over its range) against each row's sum formed by
    # plain Python floats in ascending column order: equal to the last bit, with empty rows, one-entry rows,
    # rows of every span and spans wider than the nonzeros
    import numba

    from biped_balance.control import dual_qp

    dual_qp._compiled()
    rng = np.random.default_rng(11)
    rows, n = 40, 9
    A = rng.normal(size=(rows, n)) * (rng.random((rows, n)) < 0.4)
    A[3] = 0.0
    A[7] = 0.0
    A[7, 4] = 2.5
    span = row_spans(A)
    if wide:
        span = np.column_stack([np.maximum(span[:, 0] - 2, 0), np.minimum(span[:, 1] + 3, n)])
    AT, pos, cols = column_layout(A, span)
    assert AT.shape == (n, rows) and sorted(pos) == list(range(rows))
    for i in range(n):  # every nonzero of column i lies in its range
        inside = (cols[i, 0] <= pos) & (pos < cols[i, 1])
        assert np.all(inside[A[:, i] != 0.0])
    times = numba.njit(dual_qp._times_columns_source)
    for _ in range(20):
        x = rng.normal(size=n)
        out = np.empty(rows)
        times(AT, cols, x, out)
        got = out[pos.astype(np.int64)]
        for r in range(rows):
            want = 0.0
            for i in range(n):
                if A[r, i] != 0.0:
                    want = want + float(A[r, i]) * float(x[i])
            assert got[r] == want  # the same products added in the same order (no fused multiply-add here)


def test_the_prediction_layout_gives_the_rows_and_their_products():
    # the MPC's rows [I; G] as forms of the predicted states and inputs: the layout stands for the very rows (to
    # 1e-12, checked when the QP is made), its compiled product is A x to 1e-13 relative, and a layout of other rows
    # is refused
    from biped_balance.control import dual_qp

    dual_qp._compiled()
    mpc = build_mpc(NAO, MPCSettings())
    data = mpc_dual_qp(mpc)
    n, rows = mpc.u_max.size, mpc.G.shape[0]
    assert_allclose(data.A[n:], mpc.G, rtol=0, atol=0)
    rng = np.random.default_rng(2)
    out = np.empty(n + rows)
    for _ in range(20):
        x = rng.normal(size=n) * 3.0
        dual_qp._times_prediction(data.prediction, x, out)
        want = data.A @ x
        assert np.abs(out - want).max() <= 1e-13 * (np.abs(data.A) @ np.abs(x)).max()
        assert np.array_equal(out[:n], x)
    other = prediction_layout(
        mpc.Ad, mpc.Bd, mpc.row_x, mpc.row_u, mpc.row_state, mpc.stage, 1.001 * mpc.row_scale, boxes=n
    )
    with pytest.raises(ValueError, match="prediction must"):
        prepare_qp(mpc.H, data.A, prediction=other)
    with pytest.raises(ValueError, match="4 states"):
        prediction_layout(np.eye(3), np.ones((3, 1)), np.ones((1, 3)), np.ones((1, 1)), [1], [0], [1.0], boxes=1)

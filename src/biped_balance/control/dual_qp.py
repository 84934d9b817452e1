"""A dense dual active-set QP solver (Goldfarb–Idnani) in numba, warm-startable: the MPC's QP without DAQP.

Solves ``min 0.5 x' H x + f' x`` subject to ``lower <= A x <= upper`` with
``H`` positive definite and constant (factored once, :func:`prepare_qp`) and
the linear term and bounds new at every call, the form of the MPC's condensed
QP (:class:`biped_balance.control.mpc.MPC`: ``A = [I; G]``, the torque box
first).  The method is the dual active-set method of Goldfarb and Idnani ("A
numerically stable dual method for solving strictly convex quadratic
programs", Math. Programming 27, 1983), the family DAQP belongs to: start at
the unconstrained minimum (dual feasible), add the most violated constraint,
step along the primal-dual direction and drop an active constraint whenever
its multiplier reaches zero, until every row holds to ``tol``.  The
factorisation is updated, not recomputed: with ``H^-1 = J J'`` and the
active rows ``J' A_W' = [R; 0]`` (``R`` upper triangular), a row joins or
leaves by Givens rotations of the columns of ``J`` (Goldfarb and Idnani's
own scheme, as in quadprog), O(n²) a step.  The factorisation can be kept
between calls (``_core_source``: the MPC's compiled step keeps it per
trajectory), so that a warm start from the same rows costs nothing.

Warm start: the active set of the previous period's solution, its rows
added one by one (dependent ones skipped).  The equality QP on that set is
solved and rows with a negative multiplier dropped (most negative first)
until all are >= 0: a dual feasible start, from which the method proceeds
as from the unconstrained one.

Hard constraints only (no soft rows; the MPC's soft rows give the same
solution where no soft row is violated, DAQP's status 1), checked against
DAQP on random QPs and the benchmark's QPs (tests/control/test_dual_qp.py).
The MPC's compiled step (:mod:`biped_balance.control.mpc_kernel`) calls
its core in the batch kernel.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_balance.model.dynamics import FloatArray

__all__ = ["DenseQP", "QPResult", "column_layout", "prediction_layout", "prepare_qp", "row_spans", "solve_dual_qp"]

OPTIMAL, INFEASIBLE, ITERATION_LIMIT = 1, -1, -2


@dataclass(frozen=True, eq=False)
class DenseQP:
    """The constant data of a QP family: Hessian, rows and the inverse Cholesky factor.

    Attributes
    ----------
    H : ndarray (n, n)
        Positive definite Hessian.
    A : ndarray (rows, n)
        Constraint rows (bounds given per solve).
    J : ndarray (n, n)
        ``R^-1`` of ``H = R' R`` (upper triangular), so ``H^-1 = J J'``.
    span : ndarray (rows, 2)
        Each row's first and one-past-last nonzero column (as floats), so that
        the violation scan skips the zeros (a box row has one entry; an MPC's
        row at stage k only the moves up to k).
    prediction : ndarray
        Optional (empty: none): the rows as forms of a linear prediction
        (:func:`prediction_layout`), from which the violation scan forms ``A x``
        instead of the column layout; checked against ``A`` (to 1e-12 of its
        largest entry).
    AT, pos, cols : ndarray
        The rows laid out by columns for the violation scan, made from ``A``
        and ``span`` (:func:`column_layout`).
    """

    H: FloatArray
    A: FloatArray
    J: FloatArray
    span: FloatArray
    prediction: FloatArray = field(default_factory=lambda: np.zeros(0))
    AT: FloatArray = field(init=False, repr=False)
    pos: FloatArray = field(init=False, repr=False)
    cols: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # the compiled solver's scan reads A inside each span only (column_layout), unchecked: a span that
        # misses a nonzero entry gives a wrong answer, one past the row a wrong column range
        rows, n = np.shape(self.A)
        if np.shape(self.span) != (rows, 2):
            raise ValueError(f"span must be (rows, 2) = ({rows}, 2) (got {np.shape(self.span)})")
        need = row_spans(self.A)
        first, end = self.span[:, 0], self.span[:, 1]
        has = need[:, 1] > need[:, 0]
        if not (
            np.all((0 <= first) & (first <= end) & (end <= n))
            and np.all(first[has] <= need[has, 0])
            and np.all(end[has] >= need[has, 1])
        ):
            raise ValueError("span must cover every row's nonzero columns within [0, n] (use row_spans(A))")
        if self.prediction.size:
            got = _prediction_rows(self.prediction, n)
            if got.shape != (rows, n) or not np.all(np.abs(got - self.A) <= 1e-12 * max(np.abs(self.A).max(), 1.0)):
                raise ValueError("prediction must give the rows A (prediction_layout of the rows' forms)")
        AT, pos, cols = column_layout(self.A, self.span)
        object.__setattr__(self, "AT", AT)
        object.__setattr__(self, "pos", pos)
        object.__setattr__(self, "cols", cols)


@dataclass(frozen=True, eq=False)
class QPResult:
    """One solve of :func:`solve_dual_qp`.

    Attributes
    ----------
    x : ndarray (n,)
        The minimiser (the last iterate where not optimal).
    status : int
        1 optimal, -1 infeasible, -2 iteration limit.
    active : ndarray of int (k,)
        The active set, one-sided codes ``2 row + side`` (side 0 upper, 1 lower), for a warm start.
    iterations : int
        Active-set changes.
    """

    x: FloatArray
    status: int
    active: NDArray[np.int64]
    iterations: int


def prepare_qp(H: ArrayLike, A: ArrayLike, prediction: ArrayLike | None = None) -> DenseQP:
    """Factor the Hessian once for a family of QPs with these rows.

    Parameters
    ----------
    H : array_like, shape (n, n)
        Symmetric positive definite Hessian.
    A : array_like, shape (rows, n)
        Constraint rows.
    prediction : array_like, optional
        The same rows as forms of a linear prediction (:func:`prediction_layout`),
        for a cheaper violation scan.

    Returns
    -------
    DenseQP
        The data :func:`solve_dual_qp` takes.

    Raises
    ------
    ValueError
        ``H`` not positive definite or the shapes do not match.
    """
    H = np.ascontiguousarray(np.asarray(H, dtype=np.float64))
    A = np.ascontiguousarray(np.asarray(A, dtype=np.float64))
    if H.ndim != 2 or H.shape[0] != H.shape[1] or A.ndim != 2 or A.shape[1] != H.shape[0]:
        raise ValueError(f"H must be (n, n) and A (rows, n) (got {H.shape} and {A.shape})")
    try:
        L = np.linalg.cholesky(0.5 * (H + H.T))
    except np.linalg.LinAlgError:
        raise ValueError("H must be positive definite") from None
    J = np.ascontiguousarray(np.linalg.inv(L).T)  # R = L', J = R^-1 = L^-T
    pred = np.zeros(0) if prediction is None else np.ascontiguousarray(np.asarray(prediction, dtype=np.float64))
    return DenseQP(H=H, A=A, J=J, span=row_spans(A), prediction=pred)


def row_spans(A: ArrayLike) -> FloatArray:
    """Each row's first and one-past-last nonzero column, as floats (an all-zero row: ``(0, 0)``).

    Parameters
    ----------
    A : array_like, shape (rows, n)
        Constraint rows.

    Returns
    -------
    ndarray, shape (rows, 2)
        ``[first, end)`` per row.
    """
    nz = np.asarray(A, dtype=np.float64) != 0.0
    any_nz = nz.any(axis=1)
    first = np.where(any_nz, nz.argmax(axis=1), 0)
    end = np.where(any_nz, nz.shape[1] - nz[:, ::-1].argmax(axis=1), 0)
    return np.ascontiguousarray(np.column_stack([first, end]).astype(np.float64))


def column_layout(A: ArrayLike, span: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The rows of ``A`` laid out by columns, so that the violation scan's ``A x`` runs as vector operations.

    The scan needs ``A x`` at every iterate.  Row by row it is a sum per row
    (a chain of dependent adds, or partial sums the vectoriser will not form
    without reassociation); column by column it is ``ax += A[:, i] x_i`` over
    the rows, independent lanes.  The rows are reordered (by span end,
    descending, then span start) so that each column's nonzeros lie in one
    range of the new order; each row's sum is then formed over its columns in
    ascending order, whatever the reordering (the range's other entries are
    exact zeros, which add nothing for a finite ``x``).

    Parameters
    ----------
    A : array_like, shape (rows, n)
        Constraint rows.
    span : array_like, shape (rows, 2)
        Each row's nonzero columns ``[first, end)`` (:func:`row_spans` or wider).

    Returns
    -------
    AT : ndarray, shape (n, rows)
        ``A`` with its rows reordered, transposed: ``AT[i, k]`` is column ``i`` of the ``k``-th row in the new order.
    pos : ndarray, shape (rows,)
        Each row's place in the new order (as floats).
    cols : ndarray, shape (n, 2)
        Each column's range ``[first, end)`` of places holding its nonzeros (as floats; ``(0, 0)``: none).
    """
    A = np.asarray(A, dtype=np.float64)
    span = np.asarray(span, dtype=np.float64)
    rows, n = A.shape
    order = np.lexsort((span[:, 0], -span[:, 1]))
    pos = np.empty(rows)
    pos[order] = np.arange(rows)
    first, end = span[order, 0], span[order, 1]
    cols = np.zeros((n, 2))
    for i in range(n):
        inside = np.flatnonzero((first <= i) & (i < end))
        if inside.size:
            cols[i] = inside[0], inside[-1] + 1
    return np.ascontiguousarray(A[order].T), pos, cols


def prediction_layout(
    Ad: ArrayLike,
    Bd: ArrayLike,
    row_x: ArrayLike,
    row_u: ArrayLike,
    row_state: ArrayLike,
    row_stage: ArrayLike,
    scale: ArrayLike,
    boxes: int,
) -> FloatArray:
    """Rows ``[I; G]`` given as forms of a linear prediction, so that the violation scan forms ``A x`` cheaply.

    The variables ``x`` are the inputs ``u_0 ... u_{N-1}`` (``nu`` each) of the
    prediction ``X_0 = 0``, ``X_{m+1} = Ad X_m + Bd u_m``; the first ``boxes``
    rows are ``x_i`` (the box) and row ``r`` of ``G`` is
    ``scale_r (row_x_r X_{j_r} + row_u_r u_{k_r})``, the MPC's condensed rows
    (:class:`~biped_balance.control.mpc.MPC`).  The scan then costs the
    recursion and a few products per row (about 2 500 for the MPC's 320 rows,
    against 13 000 by columns), each row's value rounded differently from its
    dense sum (the same to about 1e-16 of the terms).  The rows' distinct forms
    are kept once: per predicted state the values of the distinct ``row_x``,
    per stage those of the distinct ``row_u``, a row then one sum and one product.

    Parameters
    ----------
    Ad : array_like, shape (4, 4)
        State transition (four states: the scan keeps them in registers).
    Bd : array_like, shape (4, nu)
        Input matrix.
    row_x : array_like, shape (rows, nx)
        Each row's form of its predicted state.
    row_u : array_like, shape (rows, nu)
        Each row's form of its stage's inputs (a zero row: none).
    row_state, row_stage : array_like of int, shape (rows,)
        Each row's predicted state ``j`` (0 ... N) and stage ``k`` (0 ... N - 1 where ``row_u`` is not zero).
    scale : array_like, shape (rows,)
        Each row's factor.
    boxes : int
        The identity rows before ``G`` (the variables' count).

    Returns
    -------
    ndarray
        Flat: ``nx, nu, N, rows, boxes, forms of x, forms of u``, then ``Ad``,
        ``Bd``, the distinct forms of ``x`` and of ``u`` (row-major), each row's
        scale, its place among the predicted states' form values and among the
        stages' (form by form, as floats; the stages' last place holds zero).
    """
    Ad = np.asarray(Ad, dtype=np.float64)
    Bd = np.asarray(Bd, dtype=np.float64)
    nx, nu = Bd.shape
    if nx != 4 or Ad.shape != (4, 4):
        raise ValueError(f"the prediction must have 4 states, Ad (4, 4) and Bd (4, nu) (got {Ad.shape}, {Bd.shape})")
    row_x = np.asarray(row_x, dtype=np.float64).reshape(-1, nx)
    row_u = np.asarray(row_u, dtype=np.float64).reshape(-1, nu)
    j = np.asarray(row_state, dtype=np.int64)
    k = np.asarray(row_stage, dtype=np.int64)
    has_u = np.any(row_u != 0.0, axis=1)
    steps = int(max(j.max(initial=0), k[has_u].max(initial=-1) + 1))
    fx, ax = np.unique(row_x, axis=0, return_inverse=True)
    fu, au = np.unique(row_u[has_u], axis=0, return_inverse=True)
    # places: form a of state j at a (N + 1) + j, form b of stage k at b N + k (by form, the stages in a row); a
    # row without a u form reads the zero after the stages' values
    at_x = ax.ravel() * (steps + 1) + j
    at_u = np.full(j.size, steps * fu.shape[0])
    at_u[has_u] = au.ravel() * steps + k[has_u]
    header = [nx, nu, steps, j.size, boxes, fx.shape[0], fu.shape[0]]
    parts = [header, Ad, Bd, fx, fu, scale, at_x, at_u]
    return np.concatenate([np.ravel(np.asarray(a, dtype=np.float64)) for a in parts])


def _prediction_parts_source(P):  # type: ignore[no-untyped-def]
    # prediction_layout's flat array split: its sizes nx, nu, N, rows, boxes, forms of x and of u, then its blocks
    nx, nu, steps, rows, boxes, nfx, nfu = int(P[0]), int(P[1]), int(P[2]), int(P[3]), int(P[4]), int(P[5]), int(P[6])
    o1 = 7 + nx * nx
    o2 = o1 + nx * nu
    o3 = o2 + nfx * nx
    o4 = o3 + nfu * nu
    o5 = o4 + rows
    o6 = o5 + rows
    blocks = (P[7:o1], P[o1:o2], P[o2:o3], P[o3:o4], P[o4:o5], P[o5:o6], P[o6 : o6 + rows])
    return (nx, nu, steps, rows, boxes, nfx, nfu), blocks


def _prediction_rows(P: FloatArray, n: int) -> FloatArray:
    # the dense rows [I; G] that prediction_layout's P stands for (numpy, all n unit inputs at once; for the check)
    (nx, nu, steps, _, boxes, nfx, nfu), (Ad, Bd, fx, fu, scale, at_x, at_u) = _prediction_parts_source(P)  # type: ignore[no-untyped-call]
    Ad, Bd, fx, fu = Ad.reshape(nx, nx), Bd.reshape(nx, nu), fx.reshape(nfx, nx), fu.reshape(nfu, nu)
    E = np.eye(n)
    X = np.zeros((steps + 1, nx, n))
    for m in range(steps):
        X[m + 1] = Ad @ X[m] + Bd @ E[m * nu : (m + 1) * nu]
    vx = np.einsum("ai,jin->ajn", fx, X).reshape(-1, n)
    vu = np.einsum("bl,mln->bmn", fu, E[: steps * nu].reshape(steps, nu, n)).reshape(-1, n)
    vu = np.vstack([vu, np.zeros((1, n))])
    G = scale[:, None] * (vx[at_x.astype(np.int64)] + vu[at_u.astype(np.int64)])
    return np.vstack([E[:boxes], G])


def _times_prediction_source(P, x, out):  # type: ignore[no-untyped-def]
    # out = A x in the rows' order from prediction_layout's P: the prediction recursion along x (four states in
    # registers), the form values per predicted state and per stage (loops over the stages, which vectorise),
    # then per row a sum and a product of two gathered values instead of its span's products
    (_, nu, steps, rows, boxes, nfx, nfu), (Ad, Bd, fx, fu, scale, at_x, at_u) = _prediction_parts(P)
    s1 = steps + 1
    # the states (4, N + 1) in an allocation of their own: the form values' loop stores into one array while it
    # loads from the other (in one, LLVM cannot rule out that a store feeds a later load and keeps it scalar)
    X = np.empty(4 * s1)
    work = np.empty(nfx * s1 + nfu * steps + 1)
    s_0, s_1, s_2, s_3 = 0.0, 0.0, 0.0, 0.0
    X[0], X[s1], X[2 * s1], X[3 * s1] = 0.0, 0.0, 0.0, 0.0
    for m in range(steps):
        b_0, b_1, b_2, b_3 = 0.0, 0.0, 0.0, 0.0  # the inputs' part first, off the chain from stage to stage
        for q in range(nu):
            uq = x[m * nu + q]
            b_0 += Bd[q] * uq
            b_1 += Bd[nu + q] * uq
            b_2 += Bd[2 * nu + q] * uq
            b_3 += Bd[3 * nu + q] * uq
        # each state's sum as two halves: a shorter chain of dependent products per stage
        t_0 = (Ad[0] * s_0 + Ad[1] * s_1) + (Ad[2] * s_2 + Ad[3] * s_3 + b_0)
        t_1 = (Ad[4] * s_0 + Ad[5] * s_1) + (Ad[6] * s_2 + Ad[7] * s_3 + b_1)
        t_2 = (Ad[8] * s_0 + Ad[9] * s_1) + (Ad[10] * s_2 + Ad[11] * s_3 + b_2)
        t_3 = (Ad[12] * s_0 + Ad[13] * s_1) + (Ad[14] * s_2 + Ad[15] * s_3 + b_3)
        s_0, s_1, s_2, s_3 = t_0, t_1, t_2, t_3
        X[m + 1], X[s1 + m + 1], X[2 * s1 + m + 1], X[3 * s1 + m + 1] = s_0, s_1, s_2, s_3
    vx = work[: nfx * s1]
    vu = work[nfx * s1 :]
    for a in range(nfx):
        f_0, f_1, f_2, f_3 = fx[4 * a], fx[4 * a + 1], fx[4 * a + 2], fx[4 * a + 3]
        o = vx[a * s1 : (a + 1) * s1]
        for m in range(s1):
            o[m] = f_0 * X[m] + f_1 * X[s1 + m] + f_2 * X[2 * s1 + m] + f_3 * X[3 * s1 + m]
    for b in range(nfu):
        for m in range(steps):
            v = 0.0
            for q in range(nu):
                v += fu[b * nu + q] * x[m * nu + q]
            vu[b * steps + m] = v
    vu[nfu * steps] = 0.0
    for i in range(boxes):
        out[i] = x[i]
    for r in range(rows):
        out[boxes + r] = scale[r] * (vx[int(at_x[r])] + vu[int(at_u[r])])


def _times_columns_source(AT, cols, x, out):  # type: ignore[no-untyped-def]
    # out = (A x) in column_layout's row order: out += A[:, i] x_i column by column, over each column's range
    for k in range(out.size):
        out[k] = 0.0
    for i in range(AT.shape[0]):
        c0, c1 = int(cols[i, 0]), int(cols[i, 1])
        a = AT[i, c0:c1]
        o = out[c0:c1]  # indexing from 0 (no negative-index wrap-around test per access: the loop vectorises)
        xi = x[i]
        for k in range(c1 - c0):
            o[k] += a[k] * xi


def _row_source(A, lower, upper, code, n):  # type: ignore[no-untyped-def]
    # one-sided row a' x <= b of code 2 row + side
    r = code // 2
    a = np.empty(n)
    if code % 2 == 0:
        for i in range(n):
            a[i] = A[r, i]
        return a, upper[r]
    for i in range(n):
        a[i] = -A[r, i]
    return a, -lower[r]


def _givens_source(Q, n, i, a, b):  # type: ignore[no-untyped-def]
    # the rotation of rows i, i + 1 of Q = J' that maps (a, b) to (hypot(a, b), 0); returns (c, s, hypot)
    h = np.hypot(a, b)
    if h == 0.0:
        return 1.0, 0.0, 0.0
    c, s = a / h, b / h
    for r in range(n):
        t1, t2 = Q[i, r], Q[i + 1, r]
        Q[i, r] = c * t1 + s * t2
        Q[i + 1, r] = c * t2 - s * t1
    return c, s, h


def _add_source(Q, R, d, nw, n):  # type: ignore[no-untyped-def]
    # a row with d = Q a joins: rotate d[nw:] onto d[nw] (rows of Q), R's new column d[:nw + 1]
    for i in range(n - 2, nw - 1, -1):
        _, _, h = _givens(Q, n, i, d[i], d[i + 1])
        d[i], d[i + 1] = h, 0.0
    for i in range(nw + 1):
        R[i, nw] = d[i]


def _drop_source(Q, R, at, nw, n):  # type: ignore[no-untyped-def]
    # the active row at `at` leaves: delete its column of R, restore the triangle by rotations (rows of R and Q)
    for k in range(at, nw - 1):
        for i in range(nw):
            R[i, k] = R[i, k + 1]
    for i in range(nw):
        R[i, nw - 1] = 0.0
    for i in range(at, nw - 1):
        c, s, h = _givens(Q, n, i, R[i, i], R[i + 1, i])
        R[i, i], R[i + 1, i] = h, 0.0
        for k in range(i + 1, nw - 1):
            t1, t2 = R[i, k], R[i + 1, k]
            R[i, k] = c * t1 + s * t2
            R[i + 1, k] = c * t2 - s * t1


def _multipliers_source(Q, R, f, bW, nw, n):  # type: ignore[no-untyped-def]
    # the equality QP on the active rows (Q A_W' = [R; 0], x = Q' y): y1 = R^-T b, y2 = -(Q f)2; lam = -R^-1 (y1 + g1)
    g = Q @ f
    y = np.empty(n)
    for i in range(nw):  # forward substitution R' y1 = b
        v = bW[i]
        for k in range(i):
            v -= R[k, i] * y[k]
        y[i] = v / R[i, i]
    for i in range(nw, n):
        y[i] = -g[i]
    lam = np.empty(nw)
    for i in range(nw - 1, -1, -1):  # back substitution R lam = -(y1 + g1)
        v = -(y[i] + g[i])
        for k in range(i + 1, nw):
            v -= R[i, k] * lam[k]
        lam[i] = v / R[i, i]
    return Q.T @ y, lam


def _bound_source(lower, upper, code):  # type: ignore[no-untyped-def]
    # the right-hand side of the one-sided row of code 2 row + side
    r = code // 2
    return upper[r] if code % 2 == 0 else -lower[r]


def _core_source(Q, R, W, nw, A, AT, pos, cols, pred, f, lower, upper, tol, iter_limit):  # type: ignore[no-untyped-def]
    # Goldfarb-Idnani from the factorisation Q A_W' = [R; 0] of the rows W[:nw] (Q = J' with H^-1 = Q'Q), both
    # updated in place by Givens rotations; returns (x, status, active-set size, iterations).  The scan's A x:
    # from pred (prediction_layout, rows in their order) where it is not empty, else AT, pos, cols
    # (column_layout(A, span))
    n = f.size
    rows = A.shape[0]
    by_prediction = pred.size > 0
    ax_cols = np.empty(rows)
    bW = np.empty(n + 1)
    for k in range(nw):
        bW[k] = _bound(lower, upper, W[k])
    x, lw = _multipliers(Q, R, f, bW, nw, n)
    while nw > 0:  # drop the most negative multiplier until dual feasible
        worst, at = 0.0, -1
        for k in range(nw):
            if lw[k] < worst:
                worst, at = lw[k], k
        if at < 0:
            break
        _drop(Q, R, at, nw, n)
        for k in range(at, nw - 1):
            W[k], bW[k] = W[k + 1], bW[k + 1]
        nw -= 1
        x, lw = _multipliers(Q, R, f, bW, nw, n)
    lam = np.zeros(n + 1)
    for k in range(nw):
        lam[k] = lw[k]
    iterations = 0
    d = np.empty(n)
    z = np.empty(n)
    rr = np.empty(n + 1)
    while True:
        # the most violated row (relative to 1 + |bound|)
        worst, p = 0.0, -1
        if by_prediction:
            _times_prediction(pred, x, ax_cols)
        else:
            _times_columns(AT, cols, x, ax_cols)
        for r in range(rows):  # in the rows' order (the first of equal violations wins, as row by row)
            ax = ax_cols[r if by_prediction else int(pos[r])]
            if ax - upper[r] > tol * (1.0 + abs(upper[r])) and ax - upper[r] > worst:
                worst, p = ax - upper[r], 2 * r
            if lower[r] - ax > tol * (1.0 + abs(lower[r])) and lower[r] - ax > worst:
                worst, p = lower[r] - ax, 2 * r + 1
        if p < 0:
            return x, OPTIMAL, nw, iterations
        a_p, b_p = _row(A, lower, upper, p, n)
        lam_p = 0.0
        while True:
            iterations += 1
            if iterations > iter_limit:
                return x, ITERATION_LIMIT, nw, iterations
            d[:] = Q @ a_p
            # z = Q2' d2 (the step in the primal), r = R^-1 d1 (in the multipliers)
            vv = 0.0
            for i in range(n):
                vv += d[i] * d[i]
                z[i] = 0.0
            for k in range(nw, n):
                dk = d[k]
                for i in range(n):
                    z[i] += Q[k, i] * dk
            for i in range(nw - 1, -1, -1):
                v = d[i]
                for k in range(i + 1, nw):
                    v -= R[i, k] * rr[k]
                rr[i] = v / R[i, i]
            az = a_p @ z
            t1, block = np.inf, -1
            for k in range(nw):
                if rr[k] > 0.0 and lam[k] / rr[k] < t1:
                    t1, block = lam[k] / rr[k], k
            full = az > 1e-13 * vv  # a_p not in the span of the active rows
            t2 = (a_p @ x - b_p) / az if full else np.inf
            if not full and block < 0:
                return x, INFEASIBLE, nw, iterations
            t = min(t1, t2)
            for i in range(n):
                x[i] -= t * z[i]
            for k in range(nw):
                lam[k] -= t * rr[k]
            lam_p += t
            if t2 <= t1:  # the row is met: it joins the active set
                _add(Q, R, d, nw, n)
                W[nw], bW[nw] = p, b_p
                lam[nw] = lam_p
                nw += 1
                break
            # a multiplier reached zero: its row leaves, then the step goes on
            _drop(Q, R, block, nw, n)
            for k in range(block, nw - 1):
                W[k], bW[k] = W[k + 1], bW[k + 1]
                lam[k] = lam[k + 1]
            nw -= 1


def _factor_source(Q, R, W, A, lower, upper, warm, n):  # type: ignore[no-untyped-def]
    # Q A_W' = [R; 0] for the warm start's rows (finite bounds, independent, at most n), into Q (= J' on entry),
    # R and W; returns their number
    rows = A.shape[0]
    d = np.empty(n)
    nw = 0
    for k in range(warm.size):
        code = warm[k]
        r = code // 2
        if 0 <= r < rows and nw < n and np.isfinite(upper[r] if code % 2 == 0 else lower[r]):
            a, _ = _row(A, lower, upper, code, n)
            d[:] = Q @ a
            tail = 0.0
            for i in range(nw, n):
                tail += d[i] * d[i]
            if tail <= 1e-20 * (a @ a):
                continue  # dependent on the rows already in
            _add(Q, R, d, nw, n)
            W[nw] = code
            nw += 1
    return nw


def _solve_source(J, JT, A, AT, pos, cols, pred, f, lower, upper, warm, tol, iter_limit):  # type: ignore[no-untyped-def]
    # a solve from the warm start's rows, the factorisation made afresh
    n = f.size
    Q = JT.copy()
    R = np.zeros((n, n))
    W = np.empty(n + 1, dtype=np.int64)
    nw = _factor(Q, R, W, A, lower, upper, warm, n)
    x, status, nw, iterations = _core(Q, R, W, nw, A, AT, pos, cols, pred, f, lower, upper, tol, iter_limit)
    return x, status, W[:nw].copy(), iterations


# The dispatchers, made on first use by _compiled(): the compiled functions call each other through these
# module globals, which numba resolves when it compiles (at the first call).
_row: Any = None
_givens: Any = None
_add: Any = None
_drop: Any = None
_multipliers: Any = None
_bound: Any = None
_times_columns: Any = None
_times_prediction: Any = None
_prediction_parts: Any = None
_core: Any = None
_factor: Any = None


@functools.cache
def _compiled() -> Any:
    global _row, _givens, _add, _drop, _multipliers, _bound, _times_columns, _times_prediction, _prediction_parts
    global _core, _factor
    # The small helpers called in inner loops (a rotation once per row of Q it turns) are inlined into their
    # callers (numba IR): a call of a compiled function with array arguments costs their reference counting,
    # about 50 ns, as much as a rotation of two 80-long rows.
    _row = numba.njit(cache=True, inline="always")(_row_source)
    _givens = numba.njit(cache=True, inline="always")(_givens_source)
    _add = numba.njit(cache=True)(_add_source)
    _drop = numba.njit(cache=True)(_drop_source)
    _multipliers = numba.njit(cache=True)(_multipliers_source)
    _bound = numba.njit(cache=True, inline="always")(_bound_source)
    _times_columns = numba.njit(cache=True)(_times_columns_source)
    _times_prediction = numba.njit(cache=True)(_times_prediction_source)
    _prediction_parts = numba.njit(cache=True, inline="always")(_prediction_parts_source)
    _core = numba.njit(cache=True)(_core_source)
    _factor = numba.njit(cache=True)(_factor_source)
    return numba.njit(cache=True)(_solve_source)


def solve_dual_qp(
    qp: DenseQP,
    f: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    warm: ArrayLike | None = None,
    tol: float = 1e-11,
    iter_limit: int = 2000,
) -> QPResult:
    """Solve ``min 0.5 x'Hx + f'x`` s.t. ``lower <= A x <= upper`` (compiled; first call compiles).

    Parameters
    ----------
    qp : DenseQP
        The factored Hessian and the rows (:func:`prepare_qp`).
    f : array_like, shape (n,)
        Linear term.
    lower, upper : array_like, shape (rows,)
        Row bounds (``-inf`` / ``inf``: none).
    warm : array_like of int, optional, keyword-only
        A previous solve's ``active`` set (warm start).
    tol : float, keyword-only
        Feasibility tolerance, relative to ``1 + |bound|``.
    iter_limit : int, keyword-only
        Most active-set changes.

    Returns
    -------
    QPResult
        The minimiser, status, active set and iteration count.
    """
    solve = _compiled()
    f = np.ascontiguousarray(np.asarray(f, dtype=np.float64).ravel())
    lo = np.ascontiguousarray(np.asarray(lower, dtype=np.float64).ravel())
    hi = np.ascontiguousarray(np.asarray(upper, dtype=np.float64).ravel())
    if f.size != qp.J.shape[0] or lo.size != qp.A.shape[0] or hi.size != qp.A.shape[0]:
        raise ValueError(f"f must have {qp.J.shape[0]} entries and the bounds {qp.A.shape[0]}")
    w = np.zeros(0, dtype=np.int64) if warm is None else np.asarray(warm, dtype=np.int64).ravel()
    JT = np.ascontiguousarray(qp.J.T)
    x, status, active, iterations = solve(
        qp.J, JT, qp.A, qp.AT, qp.pos, qp.cols, qp.prediction, f, lo, hi, w, float(tol), int(iter_limit)
    )
    return QPResult(x=np.asarray(x), status=int(status), active=np.asarray(active), iterations=int(iterations))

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
its multiplier reaches zero, until every row holds to ``tol``.  Each step's
direction is computed afresh from the active rows (``B = J' A_W'``,
``H^-1 = J J'``; least squares on ``B``), not by updating a factorisation: simple
and exact, O(n² |W|) a step, which suits the tens of variables of the MPC.

Warm start: the active set of the previous period's solution.  The equality
QP on that set is solved and rows with a negative multiplier dropped (most
negative first) until all are >= 0: a dual feasible start, from which the
method proceeds as from the unconstrained one.

Status so far: hard constraints only (no soft rows; the MPC's soft rows give
the same solution where no soft row is violated, DAQP's status 1), checked
against DAQP on the benchmark's QPs (tests/control/test_dual_qp.py).  Not yet
wired into :class:`~biped_balance.control.mpc_policy.MPCPolicy`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_balance.model.dynamics import FloatArray

__all__ = ["DenseQP", "QPResult", "prepare_qp", "solve_dual_qp"]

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
    """

    H: FloatArray
    A: FloatArray
    J: FloatArray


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


def prepare_qp(H: ArrayLike, A: ArrayLike) -> DenseQP:
    """Factor the Hessian once for a family of QPs with these rows.

    Parameters
    ----------
    H : array_like, shape (n, n)
        Symmetric positive definite Hessian.
    A : array_like, shape (rows, n)
        Constraint rows.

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
    return DenseQP(H=H, A=A, J=J)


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


def _direction_source(J, JT, A, lower, upper, W, nw, a_p, n):  # type: ignore[no-untyped-def]
    # z = H^-1 (a_p - A_W' r) and r = M^-1 A_W H^-1 a_p (M = A_W H^-1 A_W'), by least squares on B = J' A_W';
    # and |J' a_p|² (the scale of a_p' z)
    v = JT @ a_p
    if nw == 0:
        return J @ v, np.zeros(0), v @ v
    B = np.empty((n, nw))
    for k in range(nw):
        a, _ = _row(A, lower, upper, W[k], n)
        B[:, k] = JT @ a
    r = np.linalg.lstsq(B, v)[0]
    return J @ (v - B @ r), r, v @ v


def _equality_source(J, JT, f, A, lower, upper, W, nw, n):  # type: ignore[no-untyped-def]
    # x and the multipliers of the equality QP on the rows W[:nw]
    v = -(JT @ f)  # x = J (v - B lam)
    if nw == 0:
        return J @ v, np.zeros(0)
    B = np.empty((n, nw))
    b = np.empty(nw)
    for k in range(nw):
        a, b[k] = _row(A, lower, upper, W[k], n)
        B[:, k] = JT @ a
    # A_W x = b: B' (v - B lam) = b  ->  (B'B) lam = B' v - b
    lam = np.linalg.solve(B.T @ B, B.T @ v - b)
    return J @ (v - B @ lam), lam


def _solve_source(J, JT, A, f, lower, upper, warm, tol, iter_limit):  # type: ignore[no-untyped-def]
    n = f.size
    rows = A.shape[0]
    W = np.empty(n + 1, dtype=np.int64)
    lam = np.zeros(n + 1)
    nw = 0
    for k in range(warm.size):  # the warm start's rows, those of finite bounds, at most n
        code = warm[k]
        r = code // 2
        if 0 <= r < rows and nw < n and np.isfinite(upper[r] if code % 2 == 0 else lower[r]):
            W[nw] = code
            nw += 1
    x, lw = _equality(J, JT, f, A, lower, upper, W, nw, n)
    while nw > 0:  # drop the most negative multiplier until dual feasible
        worst, at = 0.0, -1
        for k in range(nw):
            if lw[k] < worst:
                worst, at = lw[k], k
        if at < 0:
            break
        for k in range(at, nw - 1):
            W[k] = W[k + 1]
        nw -= 1
        x, lw = _equality(J, JT, f, A, lower, upper, W, nw, n)
    for k in range(nw):
        lam[k] = lw[k]
    iterations = 0
    while True:
        # the most violated row (relative to 1 + |bound|)
        worst, p = 0.0, -1
        for r in range(rows):
            ax = 0.0
            for i in range(n):
                ax += A[r, i] * x[i]
            if ax - upper[r] > tol * (1.0 + abs(upper[r])) and ax - upper[r] > worst:
                worst, p = ax - upper[r], 2 * r
            if lower[r] - ax > tol * (1.0 + abs(lower[r])) and lower[r] - ax > worst:
                worst, p = lower[r] - ax, 2 * r + 1
        if p < 0:
            return x, OPTIMAL, W[:nw].copy(), iterations
        a_p, b_p = _row(A, lower, upper, p, n)
        lam_p = 0.0
        while True:
            iterations += 1
            if iterations > iter_limit:
                return x, ITERATION_LIMIT, W[:nw].copy(), iterations
            z, r, vv = _direction(J, JT, A, lower, upper, W, nw, a_p, n)
            az = a_p @ z
            t1, block = np.inf, -1
            for k in range(nw):
                if r[k] > 0.0 and lam[k] / r[k] < t1:
                    t1, block = lam[k] / r[k], k
            full = az > 1e-13 * vv  # a_p not in the span of the active rows
            t2 = (a_p @ x - b_p) / az if full else np.inf
            if not full and block < 0:
                return x, INFEASIBLE, W[:nw].copy(), iterations
            t = min(t1, t2)
            x = x - t * z
            for k in range(nw):
                lam[k] -= t * r[k]
            lam_p += t
            if t2 <= t1:  # the row is met: it joins the active set
                W[nw] = p
                lam[nw] = lam_p
                nw += 1
                break
            # a multiplier reached zero: its row leaves, then the step goes on
            for k in range(block, nw - 1):
                W[k] = W[k + 1]
                lam[k] = lam[k + 1]
            nw -= 1


# The dispatchers, made on first use by _compiled(): the compiled functions call each other through these
# module globals, which numba resolves when it compiles (at the first call).
_row: Any = None
_direction: Any = None
_equality: Any = None


@functools.cache
def _compiled() -> Any:
    global _row, _direction, _equality
    _row = numba.njit(cache=True)(_row_source)
    _direction = numba.njit(cache=True)(_direction_source)
    _equality = numba.njit(cache=True)(_equality_source)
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
    x, status, active, iterations = solve(qp.J, JT, qp.A, f, lo, hi, w, float(tol), int(iter_limit))
    return QPResult(x=np.asarray(x), status=int(status), active=np.asarray(active), iterations=int(iterations))

"""The MPC's control step in scalar and array code, for the compiled batch loop (no Python per step).

:class:`~biped_balance.control.mpc_policy.MPCPolicy` runs the MPC in the
numpy policy loop and solves its QP with DAQP.  This module is the same step
written for numba: :func:`mpc_kernel_data` packs everything constant per
design once (the prediction matrices, the condensed Hessian's inverse
Cholesky factor for the dual solver, the constraint rows, the contact rows'
linearisation) into one flat array, and :func:`mpc_step_terms` makes one
control step of one trajectory from it: the delay prediction, the input
guess (the previous plan shifted, or the clipped unconstrained optimum), the
row bounds with the nonlinear contact correction along the guess, the
unconstrained shortcut (near upright settled by a norm test, and the contact
rows by a proven bound on their correction, :mod:`biped_balance.control.mpc_bound`,
so that most steps without a QP compute no correction) and, where a row binds, the QP solved by the dual
active-set method of :mod:`biped_balance.control.dual_qp`, warm-started from
the trajectory's last active set.  The step keeps its memory (previous move,
previous plan, active set) in a per-trajectory float row (:func:`memory_size`).

The steps mirror :meth:`MPCPolicy.torque <biped_balance.control.mpc_policy.MPCPolicy.torque>`
line by line (first QP of a trajectory: the bounds corrected along the
uncorrected QP's plan; a failed solve: the clipped discrete LQR move and no
plan for the next guess).  Soft rows: the dual solver takes hard rows only.
Where the hard QP is feasible DAQP's soft problem has the same solution (its
L1 weight is exact); where it is not, DAQP relaxes the rows and this step
falls back to the clipped discrete LQR move and counts the step as
infeasible (the kernel's ``infeasible`` count), so those trajectories can be
listed.

The functions are compiled into the batch kernel
(:func:`biped_balance.sim.kernel.run_batch`, law code 2).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from biped_balance.control.dual_qp import (
    DenseQP,
    _core_source,
    _factor_source,
    _times_prediction_source,
    prediction_layout,
    prepare_qp,
)
from biped_balance.control.mpc import MPC, linear_contact_rows
from biped_balance.control.mpc_bound import SLACK, TERMS, bound_scales, contact_bound_table
from biped_balance.model.dynamics import FloatArray, param_vector
from biped_balance.model.vector_math import exp_neg_terms, sincos_terms

__all__ = [
    "LAW_CODE",
    "contact_wrench_terms",
    "memory_size",
    "memory_terms",
    "mpc_dual_qp",
    "mpc_kernel_data",
    "mpc_step_terms",
    "wrench_tanh_terms",
]

LAW_CODE = 2
"""The kernel's code of the MPC law (1: the capture point; 0: affine state feedback)."""

# Header of the packed data: sizes, then the offset of each block (floats).
_N_U, _N_ROWS, _HORIZON, _NU, _CC, _DELAY, _N_CONTACT, _N_PAIRS = range(8)
(
    _O_AD,
    _O_BDT,
    _O_UNC,
    _O_GU,
    _O_F,
    _O_A,
    _O_GX,
    _O_LO,
    _O_HI,
    _O_UMAX,
    _O_J,
    _O_JT,
    _O_K,
    _O_INPUTS,
    _O_CROW,
    _O_CONST,
    _O_CIDX,
    _O_CX,
    _O_LOM,
    _O_HIM,
    _O_PAIRS,
    _O_PRED,
    _O_CXC,
    _O_LOC,
    _O_HIC,
    _O_BINV,
    _O_BTAB,
    _O_BPAR,
) = range(8, 36)
_HEADER = 36
# _O_CONST block: cop_offset, fz0, friction limit, sole height, foot mass, foot com x, torque limits (2)
_N_SCALARS = 8


def mpc_dual_qp(mpc: MPC) -> DenseQP:
    """The MPC's QP for the dual solver: the Hessian, the rows ``[I; G]`` and their prediction layout.

    The violation scan forms ``A x`` from the rows' forms of the predicted
    states and inputs (:func:`~biped_balance.control.dual_qp.prediction_layout`),
    not from the dense rows.

    Parameters
    ----------
    mpc : MPC
        The MPC whose condensed QP it is.

    Returns
    -------
    DenseQP
        For :func:`~biped_balance.control.dual_qp.solve_dual_qp`; :func:`mpc_kernel_data` packs it for the step.
    """
    n = mpc.u_max.size
    pred = prediction_layout(mpc.Ad, mpc.Bd, mpc.row_x, mpc.row_u, mpc.row_state, mpc.stage, mpc.row_scale, boxes=n)
    return prepare_qp(mpc.H, np.vstack([np.eye(n), mpc.G]), prediction=pred)


def mpc_kernel_data(mpc: MPC) -> FloatArray:
    """Everything constant per design, packed into one flat array for :func:`mpc_step_terms`.

    Parameters
    ----------
    mpc : MPC
        A built MPC (:func:`~biped_balance.control.mpc.build_mpc`).

    Returns
    -------
    ndarray, shape (size,)
        Header (sizes and block offsets), then the blocks: ``Ad`` (4, 4),
        ``Bd_torque`` (4, 2), the unconstrained optimum per unit ``x0``
        transposed (4, n), ``G`` times it (rows, 4), ``F`` transposed (4, n),
        the dual solver's rows ``[I; G]`` (n + rows, n), ``Gx`` transposed
        (4, rows), the row bounds (rows,) twice, ``u_max`` (n,),
        ``J`` and ``J'`` (n, n) with ``H^-1 = J J'``, ``K`` (2, 4), the inputs
        (nu,), the contact rows' linearisation (12,), scalars (8,), per
        corrected contact row its row index, kind, stage, predicted state,
        scale and pair (6 each), ``G`` times the unconstrained optimum plus ``Gx``
        transposed (4, rows: the rows at the unconstrained optimum per unit ``x0``),
        the row bounds with the corrected rows' set to ``-inf``, ``inf`` (rows,
        twice), and the
        distinct (stage, predicted state) pairs of the corrected rows (pairs, 2),
        and the dual solver's rows as forms of the prediction for its violation
        scan (:func:`~biped_balance.control.dual_qp.prediction_layout`), then the corrected contact rows' part of the
        fourth-last block and of the row bounds, in their order (4, contact),
        (contact,) twice; then the contact bound's block (13: the box scales'
        inverses (6), ``alpha (1 + slack)``, the pairs' last stage and predicted
        state, the norm test's weights (4), :func:`_norm_weights`), its table
        (levels, 2, 9; :func:`~biped_balance.control.mpc_bound.contact_bound_table`)
        and the parameter vector it holds for (16).
    """
    s = mpc.settings
    n, rows, nu = mpc.u_max.size, mpc.G.shape[0], mpc.inputs.size
    qp = mpc_dual_qp(mpc)
    cop_row, cop_offset, fx_row, fz0 = linear_contact_rows(mpc.model, mpc.foot)
    contact = np.flatnonzero((mpc.kind <= 1) & (mpc.stage < s.contact_correction))
    # the row bounds for the unconstrained check with the corrected contact rows left out (checked after
    # their correction): no bound, so that the check of every row runs as one vector loop
    params = param_vector(mpc.params)
    scales = bound_scales(float(np.max(mpc.u_max)))
    lower_plain, upper_plain = mpc.lower.copy(), mpc.upper.copy()
    lower_plain[contact], upper_plain[contact] = -np.inf, np.inf
    # the contact rows of one (stage k, predicted state j) pair share its state, torques and wrench
    pairs, pair = np.unique(np.column_stack([mpc.stage[contact], mpc.row_state[contact]]), axis=0, return_inverse=True)
    pairs = pairs.reshape(-1, 2)
    cidx = np.column_stack(
        [contact, mpc.kind[contact], mpc.stage[contact], mpc.row_state[contact], mpc.row_scale[contact], pair.ravel()]
    ).astype(np.float64)
    blocks = [
        mpc.Ad,
        mpc.Bd_torque,
        np.ascontiguousarray(mpc.unconstrained.T),  # the products with x0 by columns (_times_state)
        mpc.G @ mpc.unconstrained,
        np.ascontiguousarray(mpc.F.T),
        qp.A,
        np.ascontiguousarray(mpc.Gx.T),
        mpc.lower,
        mpc.upper,
        mpc.u_max,
        qp.J,
        np.ascontiguousarray(qp.J.T),
        mpc.K,
        mpc.inputs.astype(np.float64),
        np.concatenate([cop_row, fx_row]),
        np.array(
            [
                cop_offset,
                fz0,
                mpc.friction_limit,
                mpc.foot.sole_height,
                mpc.foot.mass,
                mpc.foot.com_x,
                *s.torque_limit,
            ]
        ),
        cidx,
        np.ascontiguousarray((mpc.G @ mpc.unconstrained + mpc.Gx).T),
        lower_plain,
        upper_plain,
        pairs,
        qp.prediction,
        # the corrected contact rows' columns of the CX block and their bounds, in their own (contact) order:
        # their check after the correction then reads contiguous entries and vectorises (no gather by row)
        np.ascontiguousarray((mpc.G @ mpc.unconstrained + mpc.Gx)[contact].T),
        mpc.lower[contact],
        mpc.upper[contact],
        # the contact bound (control.mpc_bound): the box scales' inverses, alpha (1 + slack) and the pairs' last
        # stage and predicted state; its table per level; the parameter vector it holds for
        np.concatenate(
            [
                1.0 / scales,
                [float(params[12]) * (1.0 + SLACK), pairs[:, 0].max(), pairs[:, 1].max()],
                _norm_weights(
                    mpc.G @ mpc.unconstrained + mpc.Gx, lower_plain, upper_plain, mpc.unconstrained, mpc.u_max
                ),
            ]
        ),
        contact_bound_table(
            params.tolist(),
            (mpc.foot.sole_height, mpc.foot.mass, mpc.foot.com_x),
            cop_row.tolist(),
            float(cop_offset),
            fx_row.tolist(),
            float(fz0),
            float(mpc.friction_limit),
            scales.tolist(),
            wrench_tanh_terms,
            _LEVELS,
        ),
        params,
    ]
    if TERMS != _TERMS:
        raise AssertionError("mpc_bound.TERMS and the step's _TERMS differ")
    header = np.zeros(_HEADER)
    header[[_N_U, _N_ROWS, _HORIZON, _NU, _CC, _DELAY, _N_CONTACT, _N_PAIRS]] = (
        n,
        rows,
        s.horizon,
        nu,
        s.contact_correction,
        s.delay,
        contact.size,
        pairs.shape[0],
    )
    offset = _HEADER
    for i, block in enumerate(blocks):
        header[_O_AD + i] = offset
        offset += np.asarray(block).size
    return np.concatenate([header, *(np.ravel(np.asarray(b, dtype=np.float64)) for b in blocks)])


def _norm_weights(
    CX: FloatArray, lower: FloatArray, upper: FloatArray, UNC: FloatArray, umax: FloatArray
) -> FloatArray:
    """Weights ``a`` (4,) with ``sum_i a_i |x_i| <= 1`` proving that every row and move at ``x0`` passes its check.

    Row ``r``'s value ``v_r = CX_r x0`` is at most ``sum_i |CX_ri| |x_i|`` and its margin is
    ``m_r = min(upper_r, -lower_r)`` (infinite for the corrected contact rows' plain bounds); with
    ``a_i = max_r |CX_ri| / m_r`` (moves alike: ``|U_i| <= umax_i``), ``sum_i a_i |x_i| <= 1`` gives
    ``|v_r| <= m_r``.  The float evaluations of ``v_r`` (4 products, ``gamma_4`` relative to
    ``sum_i |CX_ri| |x_i|``) and of the test (likewise) are covered by ``a`` times ``1 + 1e-9``: a computed
    test ``<= 1`` means each computed ``|v_r| < m_r``, so the step's row loop and box loop would count no
    failure.  A row whose bounds do not hold 0 (``m_r <= 0``) makes the weights infinite (the test never
    passes; ``inf * 0`` is NaN, which fails it too).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        margin = np.minimum(upper, -lower)
        a = np.max(np.abs(CX) / np.where(margin > 0, margin, 0.0)[:, None], axis=0)
        b = np.max(np.abs(UNC) / np.where(umax > 0, umax, 0.0)[:, None], axis=0)
    w = np.maximum(a, b) * (1.0 + SLACK)
    return np.where(np.isnan(w), np.inf, w)


_PLAN = 5  # where the previous plan starts in a memory row
_LEVELS = 40  # the contact bound's box levels (control.mpc_bound), kept here: the kernel's cache keys on this source
_TERMS = 9  # its terms per level and kind (mpc_bound.TERMS)
_TAU_ERR = 2.0**-47  # the computed tanh(alpha w) is at most alpha |w| (1 + 5u) + 2**-48 (control.mpc_bound)


def memory_terms(n: int) -> int:
    """Floats of one trajectory's memory for ``n`` QP variables, ``6 + 2 n + 2 n²`` (see :func:`memory_size`).

    Parameters
    ----------
    n : int
        QP variables.

    Returns
    -------
    int
        Floats per trajectory.
    """
    return 6 + 2 * n + 2 * n * n


def memory_size(data: FloatArray) -> int:
    """Length of one trajectory's memory row for :func:`mpc_step_terms`.

    Row layout: has a plan (0/1), previous move (2), active-set size, the
    dual solver's factorisation made (0/1), the previous plan (n), the
    active set's codes (n + 1), the factorisation ``Q`` (n, n) and ``R`` (n, n)
    of that set (kept between steps: a warm start from the same rows costs
    no refactorisation).

    Parameters
    ----------
    data : ndarray
        :func:`mpc_kernel_data`.

    Returns
    -------
    int
        Floats per trajectory.
    """
    return memory_terms(int(data[_N_U]))


def _block(M: Any, which: int, size: int) -> Any:
    o = int(M[which])
    return M[o : o + size]


def mpc_step_terms(M: Any, p: Any, y1: float, y2: float, y3: float, y4: float, mem: Any) -> Any:
    """One MPC control step of one trajectory (compiled into the batch loop; plain array code).

    Parameters
    ----------
    M : ndarray
        :func:`mpc_kernel_data`.
    p : sequence of float
        The 16 model parameters (:func:`~biped_balance.model.dynamics.param_vector` order).
    y1, y2, y3, y4 : float
        Measured state, rad and rad/s.
    mem : ndarray, shape (:func:`memory_size`,)
        The trajectory's memory (zeros at its start), updated in place.

    Returns
    -------
    u1, u2 : float
        The first move (ankle, hip), N·m, before the motor law.
    status : int
        0 no QP needed, 1 QP solved, < 0 the QP failed (infeasible or the
        iteration limit: the clipped discrete LQR move).
    """
    n, rows, nu = int(M[_N_U]), int(M[_N_ROWS]), int(M[_NU])
    delay, ncon = int(M[_DELAY]), int(M[_N_CONTACT])
    sc = _block(M, _O_CONST, _N_SCALARS)
    inputs = _block(M, _O_INPUTS, nu)
    # the start state: the measurement, or with a delay its prediction with the move applied meanwhile
    # (scalars, not an array: each of the step's allocations costs about 35 ns, a tenth of a no-QP step's
    # contact shift)
    x_0, x_1, x_2, x_3 = y1, y2, y3, y4
    if delay != 0:
        Ad = _block(M, _O_AD, 16)  # (4, 4) and (4, 2), row-major, indexed flat
        Bt = _block(M, _O_BDT, 8)
        v1, v2 = mem[1], mem[2]
        x_0 = Ad[0] * y1 + Ad[1] * y2 + Ad[2] * y3 + Ad[3] * y4 + Bt[0] * v1 + Bt[1] * v2
        x_1 = Ad[4] * y1 + Ad[5] * y2 + Ad[6] * y3 + Ad[7] * y4 + Bt[2] * v1 + Bt[3] * v2
        x_2 = Ad[8] * y1 + Ad[9] * y2 + Ad[10] * y3 + Ad[11] * y4 + Bt[4] * v1 + Bt[5] * v2
        x_3 = Ad[12] * y1 + Ad[13] * y2 + Ad[14] * y3 + Ad[15] * y4 + Bt[6] * v1 + Bt[7] * v2
    umax = _block(M, _O_UMAX, n)
    U = _times_state(_block(M, _O_UNC, n * 4), x_0, x_1, x_2, x_3, n)
    fresh = mem[0] == 0.0
    guess = np.empty(n)
    if fresh:
        for i in range(n):
            guess[i] = min(max(U[i], -umax[i]), umax[i])
    else:
        for i in range(n - nu):
            guess[i] = mem[_PLAN + nu + i]
        for i in range(nu):
            guess[n - nu + i] = mem[_PLAN + n - nu + i]
    # the predicted states along the guess (the contact correction's, shared with its bound)
    xw = _predicted(M, x_0, x_1, x_2, x_3, guess, nu, inputs)
    fails = 0  # moves outside the torque box (a count: a loop without an exit vectorises)
    # near upright a norm settles both checks below: every row and move is at most a_i |x_i| summed times its
    # margin (see _norm_weights), so where that sum is at most 1 each passes, and the loops would count nothing
    nw_ = _block(M, _O_BINV, 13)
    small = nw_[9] * abs(x_0) + nw_[10] * abs(x_1) + nw_[11] * abs(x_2) + nw_[12] * abs(x_3) <= 1.0
    if not small:
        for i in range(n):
            fails += 0 if abs(U[i]) <= umax[i] else 1
    ok = fails == 0
    if ok and not small:  # the rows at the unconstrained optimum: (G unc + Gx) x0 against the bounds
        CX = _block(M, _O_CX, 4 * rows)  # (4, rows), indexed flat (no reshape)
        LOM = _block(M, _O_LOM, rows)
        HIM = _block(M, _O_HIM, rows)
        # every row against its bound (the corrected contact rows' are infinite: they pass unless NaN), in one
        # loop without an exit (LLVM vectorises it), then the corrected contact rows against their shifted bounds
        for r in range(rows):
            v = CX[r] * x_0 + CX[rows + r] * x_1 + CX[2 * rows + r] * x_2 + CX[3 * rows + r] * x_3
            fails += 0 if (v <= HIM[r]) & (v >= LOM[r]) else 1
    skip = False
    if fails == 0:
        # the contact rows against the worst shift within the proven bound (control.mpc_bound): where they all
        # pass, so would they with the computed shifts, which are then needed for nothing
        bound = np.empty(2 * ncon)  # B, then -B (one allocation, about 35 ns)
        if _contact_bound(M, p, xw, guess, ncon, nu, inputs, bound[:ncon], bound[ncon:]):
            skip = _contact_fails(M, x_0, x_1, x_2, x_3, bound[:ncon], bound[ncon:], ncon) == 0
    status = 0
    if not skip:
        lo_c, hi_c = _shift_terms(M, p, xw, guess, ncon, nu, sc, inputs)
        if ok:
            fails += _contact_fails(M, x_0, x_1, x_2, x_3, lo_c, hi_c, ncon)
            ok = fails == 0
    if not skip and not ok:
        cidx = _block(M, _O_CIDX, 6 * ncon).reshape((ncon, 6))
        shift = _times_state(_block(M, _O_GX, rows * 4), x_0, x_1, x_2, x_3, rows)
        base_lo = _block(M, _O_LO, rows) - shift  # the uncorrected bounds
        base_hi = _block(M, _O_HI, rows) - shift
        lower = base_lo.copy()
        upper = base_hi.copy()
        for c in range(ncon):
            r = int(cidx[c, 0])
            lower[r] += lo_c[c]
            upper[r] += hi_c[c]
        A = _block(M, _O_A, (n + rows) * n).reshape((n + rows, n))
        # the scan's A x from the prediction layout (its size is the block's distance to the next); no column layout
        pred = M[int(M[_O_PRED]) : int(M[_O_CXC])]
        AT = M[:0].reshape((0, 0))
        pos = M[:0]
        cols = AT
        f = _times_state(_block(M, _O_F, n * 4), x_0, x_1, x_2, x_3, n)
        # the dual solver's factorisation of the last active set, kept in the memory (made at the first QP)
        oW = _PLAN + n
        Q = mem[oW + n + 1 : oW + n + 1 + n * n].reshape((n, n))
        R = mem[oW + n + 1 + n * n : oW + n + 1 + 2 * n * n].reshape((n, n))
        cold = mem[4] == 0.0  # the trajectory's first QP: no factorisation yet
        if cold:
            Q[:, :] = _block(M, _O_JT, n * n).reshape((n, n))
            R[:, :] = 0.0
            mem[3], mem[4] = 0.0, 1.0
        nw = int(mem[3])
        W = np.empty(n + 1, dtype=np.int64)
        for k in range(nw):
            W[k] = np.int64(mem[oW + k])
        lo_full = np.empty(n + rows)
        hi_full = np.empty(n + rows)
        for i in range(n):
            lo_full[i], hi_full[i] = -umax[i], umax[i]
        if fresh:  # no previous plan: correct the rows along the uncorrected QP's plan
            for r in range(rows):
                lo_full[n + r], hi_full[n + r] = base_lo[r], base_hi[r]
            if cold:
                nw = _violated_start(Q, R, W, A, pred, U, lo_full, hi_full, n)
                cold = False
            x, st, nw, _ = _core_source(Q, R, W, nw, A, AT, pos, cols, pred, f, lo_full, hi_full, 1e-11, 2000)  # type: ignore[no-untyped-call]
            if st == 1:
                for i in range(n):
                    guess[i] = min(max(x[i], -umax[i]), umax[i])
            lower, upper = _corrected(M, p, x_0, x_1, x_2, x_3, guess, base_lo, base_hi, cidx, ncon, n, nu, sc, inputs)
        for r in range(rows):
            lo_full[n + r], hi_full[n + r] = lower[r], upper[r]
        if cold:
            nw = _violated_start(Q, R, W, A, pred, U, lo_full, hi_full, n)
        x, st, nw, _ = _core_source(Q, R, W, nw, A, AT, pos, cols, pred, f, lo_full, hi_full, 1e-11, 2000)  # type: ignore[no-untyped-call]
        mem[3] = nw
        for k in range(nw):
            mem[oW + k] = float(W[k])
        status = 1 if st == 1 else int(st)
        if st == 1:
            for i in range(n):
                U[i] = min(max(x[i], -umax[i]), umax[i])
    u_0, u_1 = 0.0, 0.0
    if status >= 0:
        for col in range(nu):
            if int(inputs[col]) == 0:
                u_0 = U[col]
            else:
                u_1 = U[col]
        mem[0] = 1.0
        for i in range(n):
            mem[_PLAN + i] = U[i]
    else:  # the discrete LQR's move, clipped; no plan for the next guess
        K = _block(M, _O_K, 8)  # (2, 4), row-major
        v = -(K[0] * x_0 + K[1] * x_1 + K[2] * x_2 + K[3] * x_3)
        u_0 = min(max(v, -sc[6]), sc[6])
        v = -(K[4] * x_0 + K[5] * x_1 + K[6] * x_2 + K[7] * x_3)
        u_1 = min(max(v, -sc[7]), sc[7])
        mem[0] = 0.0
    mem[1], mem[2] = u_0, u_1
    return u_0, u_1, status


def _violated_start(Q: Any, R: Any, W: Any, A: Any, pred: Any, U: Any, lower: Any, upper: Any, n: int) -> int:
    """The first QP's warm start in a trajectory: the rows the unconstrained optimum ``U`` violates, factored.

    Those rows (in row order; dependent ones skipped) make a start the dual
    solver makes dual feasible by dropping negative multipliers, instead of
    adding the rows one by one from the unconstrained optimum: fewer
    iterations, each with a scan, on the trajectory's first QP.  The optimum is
    the same (a strictly convex QP), reached along other iterates.  Returns the
    rows' number.
    """
    ax = np.empty(lower.size)
    _times_prediction_source(pred, U, ax)  # type: ignore[no-untyped-call]
    codes = np.empty(lower.size, dtype=np.int64)
    c = 0
    for r in range(lower.size):
        if ax[r] > upper[r]:
            codes[c] = 2 * r
            c += 1
        elif ax[r] < lower[r]:
            codes[c] = 2 * r + 1
            c += 1
    return int(_factor_source(Q, R, W, A, lower, upper, codes[:c], n))  # type: ignore[no-untyped-call]


def _times_state(B: Any, x_0: float, x_1: float, x_2: float, x_3: float, m: int) -> Any:
    """``B x0`` for a (m, 4) matrix ``B`` stored transposed and flat (4 m,), in a plain loop (no BLAS call).

    Transposed, each column is contiguous: the loop vectorises (the same sum per entry as row-major).
    The state ``x0`` comes as its four entries (no array to allocate).
    """
    out = np.empty(m)
    for i in range(m):
        out[i] = B[i] * x_0 + B[m + i] * x_1 + B[2 * m + i] * x_2 + B[3 * m + i] * x_3
    return out


def _corrected(
    M: Any,
    p: Any,
    x_0: float,
    x_1: float,
    x_2: float,
    x_3: float,
    guess: Any,
    base_lo: Any,
    base_hi: Any,
    cidx: Any,
    ncon: int,
    n: int,
    nu: int,
    sc: Any,
    inputs: Any,
) -> Any:
    """The row bounds corrected along ``guess``: copies of ``base_lo``, ``base_hi`` with the contact shifts added."""
    lo_c, hi_c = _contact_shift(M, p, x_0, x_1, x_2, x_3, guess, ncon, n, nu, sc, inputs)
    lower = base_lo.copy()
    upper = base_hi.copy()
    for c in range(ncon):
        r = int(cidx[c, 0])
        lower[r] += lo_c[c]
        upper[r] += hi_c[c]
    return lower, upper


def _contact_fails(M: Any, x_0: float, x_1: float, x_2: float, x_3: float, lo: Any, hi: Any, ncon: int) -> int:
    """How many corrected contact rows the unconstrained optimum violates with the shifts ``lo``, ``hi``.

    The rows' values ``(G unc + Gx) x0`` from the copies packed in contact order (contiguous: the loop
    vectorises); a row passes where ``v - hi <= upper`` and ``v - lo >= lower``.  The step runs this same
    code with the computed shifts and with the bound's worst ones (``lo = B``, ``hi = -B``).
    """
    CXC = _block(M, _O_CXC, 4 * ncon)  # CX's and the bounds' entries of the corrected rows, copied in order
    LOC = _block(M, _O_LOC, ncon)
    HIC = _block(M, _O_HIC, ncon)
    fails = 0
    for c in range(ncon):
        v = CXC[c] * x_0 + CXC[ncon + c] * x_1 + CXC[2 * ncon + c] * x_2 + CXC[3 * ncon + c] * x_3
        fails += 0 if (v - hi[c] <= HIC[c]) & (v - lo[c] >= LOC[c]) else 1
    return fails


def _contact_bound(M: Any, p: Any, xw: Any, guess: Any, ncon: int, nu: int, inputs: Any, lo: Any, hi: Any) -> bool:
    """The proven bound ``B_c >= |shift_c|`` of each corrected contact row into ``lo`` (``B``) and ``hi`` (``-B``).

    :mod:`biped_balance.control.mpc_bound` derives it: ``Z_i``, the largest magnitude of each of
    ``(q1, q2, w1, w2)`` over the predicted states ``xw`` (:func:`_predicted`) and of each torque over the
    guess's corrected stages, picks the level ``k`` whose box holds them all (``max_i Z_i / s_i <= 2**-k``),
    and per kind (CoP, friction) ``R = c + sum_i Z_i D_i + sum_j tau_j D_Tj`` from that level's table
    (``tau_j = min(1, alpha' Z_wj + 2**-47)`` bounds the computed ``tanh(alpha w_j)``); ``B_c = R scale_c``.
    False (nothing written) where the member's parameters are not the table's or the states leave level 0's box.
    """
    par = _block(M, _O_BPAR, 16)
    same = 0
    for i in range(16):
        same += 1 if p[i] == par[i] else 0
    if same != 16:
        return False
    binv = _block(M, _O_BINV, 9)
    top, last = int(binv[7]), int(binv[8])  # the pairs' last stage and last predicted state
    z0, z1, z2, z3 = 0.0, 0.0, 0.0, 0.0
    for j in range(last + 1):
        z0 = max(z0, abs(xw[4 * j]))
        z1 = max(z1, abs(xw[4 * j + 1]))
        z2 = max(z2, abs(xw[4 * j + 2]))
        z3 = max(z3, abs(xw[4 * j + 3]))
    z4, z5 = 0.0, 0.0
    for col in range(nu):
        za = 0.0
        for k in range(top + 1):
            za = max(za, abs(guess[k * nu + col]))
        if int(inputs[col]) == 0:
            z4 = za
        else:
            z5 = za
    t = max(max(max(z0 * binv[0], z1 * binv[1]), max(z2 * binv[2], z3 * binv[3])), max(z4 * binv[4], z5 * binv[5]))
    if not t <= 1.0:  # outside level 0's box, or NaN
        return False
    if t == 0.0:
        level = _LEVELS - 1
    else:
        level = min(max(-math.frexp(t)[1], 0), _LEVELS - 1)  # t < 2**e, so t <= 2**-level
    tab = _block(M, _O_BTAB, _LEVELS * 2 * _TERMS)
    tau1 = min(1.0, binv[6] * z2 + _TAU_ERR)
    tau2 = min(1.0, binv[6] * z3 + _TAU_ERR)
    o = level * 2 * _TERMS
    r_cop = (
        tab[o]
        + tab[o + 1] * z0
        + tab[o + 2] * z1
        + tab[o + 3] * z2
        + tab[o + 4] * z3
        + tab[o + 5] * z4
        + tab[o + 6] * z5
        + tab[o + 7] * tau1
        + tab[o + 8] * tau2
    )
    o += _TERMS
    r_fric = (
        tab[o]
        + tab[o + 1] * z0
        + tab[o + 2] * z1
        + tab[o + 3] * z2
        + tab[o + 4] * z3
        + tab[o + 5] * z4
        + tab[o + 6] * z5
        + tab[o + 7] * tau1
        + tab[o + 8] * tau2
    )
    cidx = _block(M, _O_CIDX, 6 * ncon)
    for c in range(ncon):
        b = cidx[6 * c + 4] * (r_cop if cidx[6 * c + 1] == 0.0 else r_fric)
        lo[c] = b
        hi[c] = -b
    return True


def _contact_shift(
    M: Any,
    p: Any,
    x_0: float,
    x_1: float,
    x_2: float,
    x_3: float,
    guess: Any,
    ncon: int,
    n: int,
    nu: int,
    sc: Any,
    inputs: Any,
) -> Any:
    """The corrections (lower, upper) of the corrected contact rows along ``guess`` (as ``MPC._contact_residual``).

    :func:`_predicted`, then :func:`_shift_terms`.
    """
    xw = _predicted(M, x_0, x_1, x_2, x_3, guess, nu, inputs)
    return _shift_terms(M, p, xw, guess, ncon, nu, sc, inputs)


def _predicted(M: Any, x_0: float, x_1: float, x_2: float, x_3: float, guess: Any, nu: int, inputs: Any) -> Any:
    """The predicted states along ``guess`` up to the last the contact pairs read, in an allocation with room after.

    Flat ``(last + 1, 4)`` states (state ``j`` at ``4 j ... 4 j + 3``), then ``3 m`` floats for
    :func:`_shift_terms`'s residuals (one allocation, about 35 ns each).
    """
    Ad = _block(M, _O_AD, 16)
    Bt = _block(M, _O_BDT, 8)
    m = int(M[_N_PAIRS])
    # the predicted states x_j along guess by the model's recursion x_j = Ad x_j-1 + Bd u_j-1 (the rows'
    # Phi_j x0 + Gamma_j U in 24 products a stage instead of 4 j nu), up to the pairs' last
    last = int(M[int(M[_O_BINV]) + 8])
    # the input columns of the ankle and hip torques in a stage's moves (-1: not an input, zero torque)
    c1, c2 = -1, -1
    for col in range(nu):
        if int(inputs[col]) == 0:
            c1 = col
        else:
            c2 = col
    # the predicted states (last + 1, 4) and, after them, the pairs' residuals (3, m) in one allocation (about
    # 35 ns each): the wrench loop reads e, a separate array, so its stores into w still provably feed no load
    xw = np.empty(4 * (last + 1) + 3 * m)
    xs = xw  # state j at 4 j ... 4 j + 3 (flat: no reshape, no 2-d index arithmetic in the gather below)
    s0, s1, s2, s3 = x_0, x_1, x_2, x_3  # the start state carried in registers, each stage stored
    xs[0], xs[1], xs[2], xs[3] = s0, s1, s2, s3
    for j in range(1, last + 1):
        u1 = guess[(j - 1) * nu + c1] if c1 >= 0 else 0.0
        u2 = guess[(j - 1) * nu + c2] if c2 >= 0 else 0.0
        t0 = Ad[0] * s0 + Ad[1] * s1 + Ad[2] * s2 + Ad[3] * s3 + Bt[0] * u1 + Bt[1] * u2
        t1 = Ad[4] * s0 + Ad[5] * s1 + Ad[6] * s2 + Ad[7] * s3 + Bt[2] * u1 + Bt[3] * u2
        t2 = Ad[8] * s0 + Ad[9] * s1 + Ad[10] * s2 + Ad[11] * s3 + Bt[4] * u1 + Bt[5] * u2
        t3 = Ad[12] * s0 + Ad[13] * s1 + Ad[14] * s2 + Ad[15] * s3 + Bt[6] * u1 + Bt[7] * u2
        s0, s1, s2, s3 = t0, t1, t2, t3
        xs[4 * j], xs[4 * j + 1], xs[4 * j + 2], xs[4 * j + 3] = s0, s1, s2, s3
    return xw


def _shift_terms(M: Any, p: Any, xw: Any, guess: Any, ncon: int, nu: int, sc: Any, inputs: Any) -> Any:
    """The corrections (lower, upper) from the predicted states ``xw`` (:func:`_predicted`).

    Each distinct (stage, predicted state) pair's state and torques, then their wrenches
    (:func:`contact_wrench_terms`: one ``sin, cos`` per angle, no libm call; half the time of ``accel_terms``
    and ``foot_wrench_terms``), then the rows.
    """
    # the blocks indexed flat (row-major): a reshape costs about 15 ns, as much as a stage of the recursion
    cidx = _block(M, _O_CIDX, 6 * ncon)
    crow = _block(M, _O_CROW, 12)
    m = int(M[_N_PAIRS])
    pairs = _block(M, _O_PAIRS, 2 * m)
    cop_offset, fz0, flim = sc[0], sc[1], sc[2]
    last = (xw.size - 3 * m) // 4 - 1
    c1, c2 = -1, -1
    for col in range(nu):
        if int(inputs[col]) == 0:
            c1 = col
        else:
            c2 = col
    xs = xw
    e = np.empty((6, m))  # per pair: x (4), u (2)
    for a in range(m):
        o = 4 * int(pairs[2 * a + 1])
        e[0, a], e[1, a], e[2, a], e[3, a] = xs[o], xs[o + 1], xs[o + 2], xs[o + 3]
    # the torques in loops of their own, the test on the column outside (the same values as per pair)
    for col, row in ((c1, 4), (c2, 5)):
        if col >= 0:
            for a in range(m):
                e[row, a] = guess[int(pairs[2 * a]) * nu + col]
        else:
            for a in range(m):
                e[row, a] = 0.0
    h, foot_mass, foot_x = sc[3], sc[4], sc[5]
    # per pair: the wrench, then the residuals of its CoP row and its force row (the nonlinear value less the
    # linearisation) and the force row's friction widening.  Into their own array: written into e while e is
    # read, LLVM cannot rule out that an iteration's stores feed a later one's loads (one array) and keeps the
    # loop scalar; so, with contact_wrench_terms inlined (the kernel registers it inline="always"), it runs 4
    # pairs a vector
    w = xw[4 * (last + 1) :].reshape((3, m))
    for a in range(m):
        fx, fz, cop = contact_wrench_terms(
            e[0, a], e[1, a], e[2, a], e[3, a], e[4, a], e[5, a], p, h, foot_mass, foot_x
        )
        lin_cop = (
            crow[0] * e[0, a]
            + crow[1] * e[1, a]
            + crow[2] * e[2, a]
            + crow[3] * e[3, a]
            + crow[4] * e[4, a]
            + crow[5] * e[5, a]
        )
        lin_fx = (
            crow[6] * e[0, a]
            + crow[7] * e[1, a]
            + crow[8] * e[2, a]
            + crow[9] * e[3, a]
            + crow[10] * e[4, a]
            + crow[11] * e[5, a]
        )
        w[0, a] = cop - (lin_cop + cop_offset)
        w[1, a] = fx - lin_fx
        w[2, a] = flim * (fz - fz0)
    lo = np.empty(ncon)
    hi = np.empty(ncon)
    for c in range(ncon):
        kind, scale, a = int(cidx[6 * c + 1]), cidx[6 * c + 4], int(cidx[6 * c + 5])
        if kind == 0:  # a CoP row
            residual, widen = w[0, a], 0.0
        else:  # a friction row
            residual, widen = w[1, a], w[2, a]
        lo[c] = (-residual - widen) * scale
        hi[c] = (-residual + widen) * scale
    return lo, hi


def contact_wrench_terms(
    q1: Any, q2: Any, w1: Any, w2: Any, u1: Any, u2: Any, p: Any, sole_height: Any, foot_mass: Any, foot_x: Any
) -> tuple[Any, Any, Any]:
    """Ground force and CoP at one state and torque, without libm calls (compiled code only).

    The same equations as :func:`~biped_balance.model.dynamics.accel_terms`
    followed by :func:`~biped_balance.model.contact.foot_wrench_terms` (no
    push), sharing one ``sin, cos`` per angle and evaluating them and the
    friction's tanh with :mod:`biped_balance.model.vector_math` (the MPC's
    contact rows evaluate it about 20 times per control step).

    Parameters
    ----------
    q1, q2 : float
        Leg and hip angles, rad.
    w1, w2 : float
        Joint velocities, rad/s.
    u1, u2 : float
        Ankle and hip motor torques, N·m.
    p : sequence of float
        The 16 model parameters (:func:`~biped_balance.model.dynamics.param_vector` order).
    sole_height : float
        Ankle height above the sole, m.
    foot_mass : float
        Mass of the feet, kg.
    foot_x : float
        The feet's CoM ahead of the ankle, m.

    Returns
    -------
    Fx, Fz, cop : float
        Ground reaction force on the feet, N, and the CoP x-coordinate, m.
    """
    m1, m2, l1, lc1, lc2, J1, J2 = p[0], p[1], p[2], p[4], p[5], p[6], p[7]
    cf1, cf2, v1, v2, alpha, g, Ja1, Ja2 = p[8], p[9], p[10], p[11], p[12], p[13], p[14], p[15]
    s1, c1 = sincos_terms(q1)
    s2, c2 = sincos_terms(q2)
    s12 = s1 * c2 + c1 * s2
    c12 = c1 * c2 - s1 * s2
    coupling = m2 * l1 * lc2 * c2
    trunk = J2 + m2 * lc2 * lc2
    M12 = trunk + coupling
    M11 = J1 + m1 * lc1 * lc1 + trunk + m2 * l1 * l1 + 2.0 * coupling + Ja1
    M22 = trunk + Ja2
    hs = m2 * l1 * lc2 * s2
    tg = g * m2 * lc2 * s12
    b1 = -hs * (2.0 * w1 * w2 + w2 * w2) - g * (m1 * lc1 + m2 * l1) * s1 - tg
    b2 = hs * w1 * w1 - tg
    z1, z2 = alpha * w1, alpha * w2
    e1 = exp_neg_terms(-2.0 * abs(z1))
    e2 = exp_neg_terms(-2.0 * abs(z2))
    t1 = math.copysign((1.0 - e1) / (1.0 + e1), z1)
    t2 = math.copysign((1.0 - e2) / (1.0 + e2), z2)
    r1 = u1 - cf1 * t1 - v1 * w1 - b1
    r2 = u2 - cf2 * t2 - v2 * w2 - b2
    det = M11 * M22 - M12 * M12
    a1 = (M22 * r1 - M12 * r2) / det
    a2 = (M11 * r2 - M12 * r1) / det
    w12, a12 = w1 + w2, a1 + a2
    leg_x, leg_z = c1 * a1 - s1 * w1 * w1, -s1 * a1 - c1 * w1 * w1
    fx = m1 * lc1 * leg_x + m2 * (l1 * leg_x + lc2 * (c12 * a12 - s12 * w12 * w12))
    fz = m1 * lc1 * leg_z + m2 * (l1 * leg_z + lc2 * (-s12 * a12 - c12 * w12 * w12)) + (m1 + m2 + foot_mass) * g
    tau_net = u1 - cf1 * t1 - v1 * w1 - Ja1 * a1
    return fx, fz, (-sole_height * fx + foot_mass * g * foot_x - tau_net) / fz


def wrench_tanh_terms(
    s1: Any,
    c1: Any,
    s2: Any,
    c2: Any,
    w1: Any,
    w2: Any,
    t1: Any,
    t2: Any,
    u1: Any,
    u2: Any,
    p: Any,
    sole_height: Any,
    foot_mass: Any,
    foot_x: Any,
) -> tuple[Any, Any, Any]:
    """:func:`contact_wrench_terms` from the angles' ``sin, cos`` and the friction's ``tanh(alpha w)``: arithmetic.

    The statements of :func:`contact_wrench_terms` after its ``sin, cos`` and ``tanh``, the same text
    (``tests/control/test_mpc_kernel.py`` compares the sources, and the compiled results bit for bit):
    only ``+ - * /``, so that the contact bound (:mod:`biped_balance.control.mpc_bound`) evaluates the
    step's very operations in interval arithmetic with derivatives and float error bounds.  The step
    itself keeps :func:`contact_wrench_terms` whole: calling this from it (both inlined) changed the
    compiled roundings of the wrench loop by an ulp.

    Parameters
    ----------
    s1, c1, s2, c2 : float
        ``sin, cos`` of the leg and hip angles.
    w1, w2 : float
        Joint velocities, rad/s.
    t1, t2 : float
        ``tanh(alpha w1)``, ``tanh(alpha w2)`` (the Coulomb friction's smoothing).
    u1, u2 : float
        Ankle and hip motor torques, N·m.
    p : sequence of float
        The 16 model parameters (:func:`~biped_balance.model.dynamics.param_vector` order).
    sole_height, foot_mass, foot_x : float
        As :func:`contact_wrench_terms`.

    Returns
    -------
    Fx, Fz, cop : float
        As :func:`contact_wrench_terms`.
    """
    m1, m2, l1, lc1, lc2, J1, J2 = p[0], p[1], p[2], p[4], p[5], p[6], p[7]
    cf1, cf2, v1, v2, g, Ja1, Ja2 = p[8], p[9], p[10], p[11], p[13], p[14], p[15]
    s12 = s1 * c2 + c1 * s2
    c12 = c1 * c2 - s1 * s2
    coupling = m2 * l1 * lc2 * c2
    trunk = J2 + m2 * lc2 * lc2
    M12 = trunk + coupling
    M11 = J1 + m1 * lc1 * lc1 + trunk + m2 * l1 * l1 + 2.0 * coupling + Ja1
    M22 = trunk + Ja2
    hs = m2 * l1 * lc2 * s2
    tg = g * m2 * lc2 * s12
    b1 = -hs * (2.0 * w1 * w2 + w2 * w2) - g * (m1 * lc1 + m2 * l1) * s1 - tg
    b2 = hs * w1 * w1 - tg
    r1 = u1 - cf1 * t1 - v1 * w1 - b1
    r2 = u2 - cf2 * t2 - v2 * w2 - b2
    det = M11 * M22 - M12 * M12
    a1 = (M22 * r1 - M12 * r2) / det
    a2 = (M11 * r2 - M12 * r1) / det
    w12, a12 = w1 + w2, a1 + a2
    leg_x, leg_z = c1 * a1 - s1 * w1 * w1, -s1 * a1 - c1 * w1 * w1
    fx = m1 * lc1 * leg_x + m2 * (l1 * leg_x + lc2 * (c12 * a12 - s12 * w12 * w12))
    fz = m1 * lc1 * leg_z + m2 * (l1 * leg_z + lc2 * (-s12 * a12 - c12 * w12 * w12)) + (m1 + m2 + foot_mass) * g
    tau_net = u1 - cf1 * t1 - v1 * w1 - Ja1 * a1
    return fx, fz, (-sole_height * fx + foot_mass * g * foot_x - tau_net) / fz

"""Compiled batch closed loop (numba): the fast path of basin maps, strategies and sweeps.

Fixed-step RK4 with the control held over each step (or over a longer
controller period, zero-order hold), pushes, the failure events of
:mod:`biped_balance.model.events`, and optional sensor/actuator imperfections
(:class:`Imperfections`).

Layout: members run in blocks of ``_LANES`` side by side (structure of
arrays), ``prange`` over blocks, so that LLVM vectorises each RK4 step across
the members of a block (AVX2 / AVX-512).  For that the step contains no libm
calls: sin, cos and exp are evaluated by polynomials with a stated error bound
(see :mod:`biped_balance.model.vector_math`), the two tanh of the friction and the determinant
share one division, and the event test reuses the first stage's terms and
selects its code without branches.  A block stops when all its members have
ended.  The library's elementwise functions
(:func:`biped_balance.model.dynamics.accel_terms`,
`biped_balance.model.events.failure_code`, ...) stay the reference: the tests
bound the kernel's difference to them (1e-13 relative accelerations,
identical event codes, 1e-12 rad against :func:`~biped_balance.sim.simulate.simulate_batch`).
The control law (:func:`biped_balance.control.law.limit_terms`) and the impulse
(:func:`biped_balance.model.pushes.push_terms`) are the library's own, compiled in.

Compiled code is cached on disk (numba ``cache=True``) in a directory keyed
on the source of every compiled-in function, so the second run starts at once
and a changed function is never served stale (the first compile takes about
a minute).

Modes: metrics only (event, event time, return time, peak torques; O(batch)
memory) and full trajectories.  Members are independent, each lane runs the
same vector code and the arithmetic is IEEE (multiply-adds may be fused), so
results are bit-identical between runs, chunk sizes and recording or not.

The control is held over each RK4 step (evaluated at the step start), as on a
robot; :func:`biped_balance.sim.simulate.simulate_batch` evaluates it at every
stage instead, so the two agree to O(dt), not bit for bit.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_balance.control import dual_qp as _dual_qp
from biped_balance.control import mpc_kernel as _mpc_kernel
from biped_balance.control.law import Controller, limit_terms
from biped_balance.control.momentum import N_CONSTANTS as _N_LAW
from biped_balance.control.momentum import momentum_terms, qp2_terms
from biped_balance.control.mpc_kernel import memory_terms, mpc_step_terms
from biped_balance.model.contact import foot_wrench_terms
from biped_balance.model.dynamics import FloatArray, accel_terms, bias_terms, mass_terms, param_vector, smooth_sign
from biped_balance.model.events import Event, FailureCriteria
from biped_balance.model.params import TwoLinkParams
from biped_balance.model.pushes import Push, push_terms
from biped_balance.model.vector_math import exp_neg_terms, sincos_terms
from biped_balance.sim.grid import SimulationError, hold_steps, time_grid
from biped_balance.sim.result import Trajectory, cut

__all__ = ["BatchMetrics", "Compiled", "Imperfections", "compiled", "lane_table", "run_batch"]

import numba
from numba.core import types
from numba.extending import intrinsic, register_jitable

# The library's elementwise functions compiled in as they are (control law, impulses, and the
# capture-point policy's law with the dynamics and foot wrench it evaluates).
_JITABLE = (
    mass_terms,
    limit_terms,
    push_terms,
    smooth_sign,
    bias_terms,
    accel_terms,
    foot_wrench_terms,
    qp2_terms,
    momentum_terms,
    _dual_qp._row_source,
    _dual_qp._givens_source,
    _dual_qp._add_source,
    _dual_qp._drop_source,
    _dual_qp._multipliers_source,
    _dual_qp._bound_source,
    _dual_qp._times_columns_source,
    _dual_qp._times_prediction_source,
    _dual_qp._prediction_parts_source,
    _dual_qp._core_source,
    _dual_qp._factor_source,
    _dual_qp._solve_source,
    _mpc_kernel._contact_shift,
    _mpc_kernel._predicted,
    _mpc_kernel._shift_terms,
    _mpc_kernel._contact_bound,
    _mpc_kernel._contact_fails,
    _mpc_kernel.contact_wrench_terms,
    sincos_terms,
    exp_neg_terms,
    _mpc_kernel._corrected,
    _mpc_kernel._times_state,
    _mpc_kernel._violated_start,
    _mpc_kernel._block,
    _mpc_kernel.memory_terms,
    _mpc_kernel.mpc_step_terms,
)


def _cache_dir() -> str:
    """A numba cache directory named after the source of everything compiled in.

    numba validates its cache against this file's time stamp only, but the
    kernel also compiles the functions above from other modules, with those
    modules' constants frozen in: keying the directory on the whole source of
    each such module makes any change to them (a function or a constant, such
    as a packed-data offset) a fresh compile instead of stale code.
    """
    modules = sorted({inspect.getsourcefile(fn) or "" for fn in _JITABLE})
    digest = hashlib.sha256("".join(Path(m).read_text() for m in modules if m).encode()).hexdigest()
    name = f"kernel-{digest[:16]}"
    bases = [os.environ.get("NUMBA_CACHE_DIR") or str(Path(__file__).with_name("__pycache__"))]
    bases.append(str(Path(tempfile.gettempdir()) / "biped-balance-numba"))  # read-only installs
    for base in bases:
        path = Path(base) / name
        try:
            path.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=path):  # a probe of its own: two processes start at once
                pass
        except OSError:
            continue
        return str(path)
    return str(Path(bases[-1]) / name)


# splitmix64 constants: a counter-based generator (no state, so no order dependence).
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


def _mix_source(z):  # type: ignore[no-untyped-def]
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


def _normal_source(seed, member, tick, channel):  # type: ignore[no-untyped-def]
    # Standard normal of the counter (seed, member, control tick, channel), Box-Muller.
    h = _mix(np.uint64(seed) + _GOLDEN)
    h = _mix(h ^ np.uint64(member))
    h = _mix(h ^ np.uint64(tick))
    h = _mix(h ^ np.uint64(2 * channel))
    g = _mix(h + _GOLDEN)
    # 53-bit uniforms in (0, 1) and [0, 1)
    r1 = (np.float64(h >> np.uint64(11)) + 0.5) * 2.0**-53
    r2 = np.float64(g >> np.uint64(11)) * 2.0**-53
    return math.sqrt(-2.0 * math.log(r1)) * math.cos(2.0 * math.pi * r2)


def _prefer_wide_vectors_typing(typingctx):  # type: ignore[no-untyped-def]
    # Let LLVM use 512-bit vectors in the calling function: on AVX-512 CPUs it otherwise
    # prefers 256 bits (a tuning default); 1.3x here.  No effect on narrower CPUs.
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        set.add(builder.function.attributes, '"prefer-vector-width"="512"')  # a string attribute
        return context.get_dummy_value()

    return types.none(), codegen


_prefer_wide_vectors = cast(Callable[[], None], intrinsic(_prefer_wide_vectors_typing))


def _accel_source(q1, q2, w1, w2, u1, u2, f, C, j):  # type: ignore[no-untyped-def]
    """Accelerations and the trigonometric terms at one state; column ``j`` of ``C`` holds the lane's constants.

    The same equations as :func:`biped_balance.model.dynamics.accel_terms` plus the push torques of
    :func:`biped_balance.model.pushes.push_terms`, with the three divisions (two tanh, one
    determinant) merged into one.
    """
    s1, c1 = _sincos(q1)
    s2, c2 = _sincos(q2)
    s12 = s1 * c2 + c1 * s2
    c12 = c1 * c2 - s1 * s2
    bc = C[_B, j] * c2
    m11 = C[_A11, j] + 2.0 * bc
    m22 = C[_M22, j]
    m12 = C[_M12, j] + bc
    h = C[_B, j] * s2
    trunk = C[_G2, j] * s12
    b1 = -h * (2.0 * w1 * w2 + w2 * w2) - C[_G1, j] * s1 - trunk
    b2 = h * w1 * w1 - trunk
    z1 = C[_ALPHA, j] * w1
    z2 = C[_ALPHA, j] * w2
    e1 = _exp_neg(-2.0 * abs(z1))
    e2 = _exp_neg(-2.0 * abs(z2))
    d1 = 1.0 + e1
    d2 = 1.0 + e2
    det = m11 * m22 - m12 * m12
    inv = 1.0 / (det * d1 * d2)
    t1 = math.copysign((1.0 - e1) * (d2 * det) * inv, z1)
    t2 = math.copysign((1.0 - e2) * (d1 * det) * inv, z2)
    ptrunk = C[_TRUNK, j] * c12 * f
    r1 = u1 + (C[_LEAD, j] * c1 * f + ptrunk) - C[_CF1, j] * t1 - C[_V1, j] * w1 - b1
    r2 = u2 + ptrunk - C[_CF2, j] * t2 - C[_V2, j] * w2 - b2
    idet = (d1 * d2) * inv
    return (m22 * r1 - m12 * r2) * idet, (m11 * r2 - m12 * r1) * idet, s1, c1, s12, c12, t1


# The event codes as float constants (numba folds module globals into the compiled code).
_TIP_TOE, _TIP_HEEL, _SLIP, _LIFT_OFF, _JOINT_RANGE, _DIVERGED = (
    float(e) for e in (Event.TIP_TOE, Event.TIP_HEEL, Event.SLIP, Event.LIFT_OFF, Event.JOINT_RANGE, Event.DIVERGED)
)


def _event_source(q1, q2, w1, w2, a1, a2, u1, f, s1, c1, s12, c12, t1, C, j, crit):  # type: ignore[no-untyped-def]
    """Event code as :func:`biped_balance.model.events.failure_code`, branch-free (a float)."""
    code = 0.0
    if crit[0] > 0:
        w12 = w1 + w2
        a12 = a1 + a2
        leg_x = c1 * a1 - s1 * w1 * w1
        leg_z = -s1 * a1 - c1 * w1 * w1
        fx = C[_MA, j] * leg_x + C[_MB, j] * (c12 * a12 - s12 * w12 * w12) - f
        fz = C[_MA, j] * leg_z + C[_MB, j] * (-s12 * a12 - c12 * w12 * w12) + C[_WEIGHT, j]
        # the ankle passes the motor torque less friction and the rotor's share (contact.foot_wrench_terms)
        tau = u1 - C[_CF1, j] * t1 - C[_V1, j] * w1 - C[_JA1, j] * a1
        cop = (-crit[3] * fx + C[_FOOT_MOMENT, j] - tau) / fz
        code = _TIP_HEEL if cop <= crit[1] else code
        code = _TIP_TOE if cop >= crit[2] else code
        code = _SLIP if abs(fx) > crit[12] * fz else code
        code = _LIFT_OFF if fz <= 0 else code
    if crit[6] > 0:
        code = _JOINT_RANGE if (q1 < crit[7] or q1 > crit[8] or q2 < crit[9] or q2 > crit[10]) else code
    return _DIVERGED if not (abs(q1) <= crit[11] and abs(q2) <= crit[11]) else code


# Lane constants (rows of a block's constant table) and lane variables (rows of its state).
(_A11, _B, _M22, _M12, _G1, _G2, _CF1, _CF2, _V1, _V2, _ALPHA, _MA, _MB, _WEIGHT, _FOOT_MOMENT, _LEAD, _TRUNK, _JA1) = (
    range(18)
)
_NMODEL = 18
_K = 18  # 8 gains, then u0 (2), then the 6 limits
_U0 = 26
_LIM = 28
_ISF, _MAG, _HEIGHT, _START, _STOP, _IMPULSE = 34, 35, 36, 37, 38, 39
_X0 = 40  # 4 rows
_NCONST = 44
(_Q1, _Q2, _W1, _W2, _U1, _U2, _CMD1, _CMD2, _ACT, _EV, _EVT, _LAST, _PK1, _PK2) = range(14)
_Y = 14  # measured state, 4 rows
_RAW1, _RAW2, _BAD = 18, 19, 20  # a policy's command before the motor law; its infeasible updates
_NVAR = 21
_LANES = 16  # members per block: two AVX-512 or four AVX2 vectors


def _lane_constants(P: FloatArray, crit: FloatArray) -> FloatArray:
    # per-member constants of the kernel, from param_vector rows (host side, numpy)
    m1, m2, l1, lc1, lc2, J1, J2 = P[:, 0], P[:, 1], P[:, 2], P[:, 4], P[:, 5], P[:, 6], P[:, 7]
    g, Ja1, Ja2 = P[:, 13], P[:, 14], P[:, 15]
    out = np.zeros((P.shape[0], _NMODEL))
    out[:, _M12] = J2 + m2 * lc2 * lc2  # M12 less the coupling term
    # M11 less the coupling term, and M22, with the armature on the diagonal (as dynamics.mass_terms;
    # added last, so that Ja = 0 changes no bit)
    out[:, _A11] = J1 + m1 * lc1 * lc1 + out[:, _M12] + m2 * l1 * l1 + Ja1
    out[:, _M22] = out[:, _M12] + Ja2
    out[:, _JA1] = Ja1
    out[:, _B] = m2 * l1 * lc2
    out[:, _G1] = g * (m1 * lc1 + m2 * l1)
    out[:, _G2] = g * m2 * lc2
    out[:, _CF1], out[:, _CF2], out[:, _V1], out[:, _V2], out[:, _ALPHA] = (
        P[:, 8],
        P[:, 9],
        P[:, 10],
        P[:, 11],
        P[:, 12],
    )
    out[:, _MA] = m1 * lc1 + m2 * l1
    out[:, _MB] = m2 * lc2
    out[:, _WEIGHT] = (m1 + m2 + crit[4]) * g
    out[:, _FOOT_MOMENT] = crit[4] * g * crit[5]
    return out


def _push_levers(height: float, l1: float) -> tuple[float, float]:
    # lead, trunk lever of a push at height (as in push_terms)
    on_leg = height <= l1
    s = height - l1 * (1.0 - on_leg)
    return s * on_leg + l1 * (1.0 - on_leg), s * (1.0 - on_leg)


def lane_table(params: TwoLinkParams, criteria: FailureCriteria, *, push_height: float = 0.0) -> FloatArray:
    """One lane's constant table (rows, 1) as the kernel builds it, for :attr:`Compiled.accel` and ``event``.

    The model, foot and push-lever rows of one member whose pushes act at
    ``push_height`` above the ankle, m; the gains and pushes are left 0.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    criteria : FailureCriteria
        The failure criteria (foot rows).
    push_height : float, keyword-only
        Height of the pushes above the ankle axis, m.

    Returns
    -------
    ndarray, shape (rows, 1)
        The lane's constants.
    """
    P = param_vector(params)[None]
    C = np.zeros((_NCONST, 1))
    C[:_NMODEL, 0] = _lane_constants(P, criteria.vector())[0]
    C[_LEAD, 0], C[_TRUNK, 0] = _push_levers(push_height, params.l1)
    return C


def _kernel_source(  # type: ignore[no-untyped-def]
    CONST,
    P,
    crit,
    dt,
    n_steps,
    hold,
    band,
    record,
    imp,
    delay,
    seed,
    first,
    law,
    G,
    MD,
    ev,
    evt,
    ret,
    peak,
    bad,
    xs,
    us,
):
    nb = CONST.shape[0]
    msize = memory_terms(int(MD[0])) if law == 2 else 1
    noisy = imp[0] != 0.0 or imp[1] != 0.0 or imp[2] != 0.0
    lagged = imp[3] != 1.0
    h2 = 0.5 * dt
    for blk in numba.prange((nb + _LANES - 1) // _LANES):
        _prefer_wide_vectors()
        base = blk * _LANES
        C = np.empty((_NCONST, _LANES))
        V = np.zeros((_NVAR, _LANES))
        hist = np.empty((delay + 1, 4, _LANES))
        mem = np.zeros((_LANES, msize))  # the MPC's memory per lane (law 2)
        for j in range(_LANES):
            m = min(base + j, nb - 1)  # padding lanes repeat the last member, inactive
            for r in range(_NCONST):
                C[r, j] = CONST[m, r]
            V[_Q1, j], V[_Q2, j], V[_W1, j], V[_W2, j] = C[_X0, j], C[_X0 + 1, j], C[_X0 + 2, j], C[_X0 + 3, j]
            V[_ACT, j] = 1.0 if base + j < nb else 0.0
            V[_EVT, j] = math.nan
            V[_LAST, j] = -1.0
        for step in range(n_steps + 1):
            t = step * dt
            fstep = float(step)
            hit = False
            for j in range(_LANES):
                hit |= C[_IMPULSE, j] == fstep
            if hit:  # impulse: velocity jump M^-1 J^T P (accelerations of a unit-time force P)
                for j in range(_LANES):
                    if C[_IMPULSE, j] == fstep and V[_ACT, j] != 0.0:
                        p = P[min(base + j, nb - 1)]
                        q1, q2 = V[_Q1, j], V[_Q2, j]
                        a1, a2 = push_terms(q1, q2, C[_HEIGHT, j], C[_MAG, j], p)
                        m11, m12, m22 = mass_terms(q2, p)
                        det = m11 * m22 - m12 * m12
                        V[_W1, j] += (m22 * a1 - m12 * a2) / det
                        V[_W2, j] += (m11 * a2 - m12 * a1) / det
            if step % hold == 0:
                tick = step // hold
                if delay > 0 or noisy:
                    for j in range(_LANES):
                        y1, y2, y3, y4 = V[_Q1, j], V[_Q2, j], V[_W1, j], V[_W2, j]
                        if delay > 0:
                            # ring of the last delay + 1 updates; before that, the t = 0 state
                            slot = tick % (delay + 1)
                            hist[slot, 0, j], hist[slot, 1, j], hist[slot, 2, j], hist[slot, 3, j] = y1, y2, y3, y4
                            if tick >= delay:
                                o = (tick - delay) % (delay + 1)
                                y1, y2, y3, y4 = hist[o, 0, j], hist[o, 1, j], hist[o, 2, j], hist[o, 3, j]
                            else:
                                y1, y2, y3, y4 = C[_X0, j], C[_X0 + 1, j], C[_X0 + 2, j], C[_X0 + 3, j]
                        if noisy:
                            g = first + base + j
                            y1 += imp[0] * _normal(seed, g, tick, 0)
                            y2 += imp[0] * _normal(seed, g, tick, 1)
                            y3 += imp[1] * _normal(seed, g, tick, 2)
                            y4 += imp[1] * _normal(seed, g, tick, 3)
                            V[_CMD1, j] = imp[2] * _normal(seed, g, tick, 4)
                            V[_CMD2, j] = imp[2] * _normal(seed, g, tick, 5)
                        V[_Y, j], V[_Y + 1, j], V[_Y + 2, j], V[_Y + 3, j] = y1, y2, y3, y4
                if law == 1:  # the capture-point policy (control.momentum), one lane at a time
                    for j in range(min(_LANES, nb - base)):
                        if V[_ACT, j] != 0.0:
                            if delay > 0 or noisy:
                                y1, y2, y3, y4 = V[_Y, j], V[_Y + 1, j], V[_Y + 2, j], V[_Y + 3, j]
                            else:
                                y1, y2, y3, y4 = V[_Q1, j], V[_Q2, j], V[_W1, j], V[_W2, j]
                            m = base + j
                            r1, r2, feasible = momentum_terms(y1, y2, y3, y4, P[m], G[m])
                            V[_RAW1, j], V[_RAW2, j] = r1, r2
                            V[_BAD, j] += 0.0 if feasible else 1.0
                elif law == 2:  # the constrained MPC (control.mpc_kernel), one lane at a time
                    for j in range(min(_LANES, nb - base)):
                        if V[_ACT, j] != 0.0:
                            if delay > 0 or noisy:
                                y1, y2, y3, y4 = V[_Y, j], V[_Y + 1, j], V[_Y + 2, j], V[_Y + 3, j]
                            else:
                                y1, y2, y3, y4 = V[_Q1, j], V[_Q2, j], V[_W1, j], V[_W2, j]
                            r1, r2, status = mpc_step_terms(MD, P[base + j], y1, y2, y3, y4, mem[j])
                            V[_RAW1, j], V[_RAW2, j] = r1, r2
                            V[_BAD, j] += 0.0 if status >= 0 else 1.0
                for j in range(_LANES):
                    if delay > 0 or noisy:
                        y1, y2, y3, y4 = V[_Y, j], V[_Y + 1, j], V[_Y + 2, j], V[_Y + 3, j]
                        n1, n2 = V[_CMD1, j], V[_CMD2, j]
                    else:
                        y1, y2, y3, y4 = V[_Q1, j], V[_Q2, j], V[_W1, j], V[_W2, j]
                        n1 = n2 = 0.0
                    if law != 0:
                        v1, v2 = V[_RAW1, j], V[_RAW2, j]
                    else:
                        v1 = C[_U0, j] - (C[_K, j] * y1 + C[_K + 1, j] * y2 + C[_K + 2, j] * y3 + C[_K + 3, j] * y4)
                        v2 = C[_U0 + 1, j] - (
                            C[_K + 4, j] * y1 + C[_K + 5, j] * y2 + C[_K + 6, j] * y3 + C[_K + 7, j] * y4
                        )
                    if noisy:
                        v1 += n1
                        v2 += n2
                    # the velocity limit models the motor: the true joint velocity
                    lim = (C[_LIM, j], C[_LIM + 1, j], C[_LIM + 2, j], C[_LIM + 3, j], C[_LIM + 4, j], C[_LIM + 5, j])
                    V[_CMD1, j], V[_CMD2, j] = limit_terms(v1, v2, V[_W1, j], V[_W2, j], lim)
            for j in range(_LANES):
                act = V[_ACT, j] != 0.0
                if lagged and step > 0:
                    # first-order motor, exact per step for a command held over it
                    n1 = V[_U1, j] + imp[3] * (V[_CMD1, j] - V[_U1, j])
                    n2 = V[_U2, j] + imp[3] * (V[_CMD2, j] - V[_U2, j])
                else:
                    n1, n2 = V[_CMD1, j], V[_CMD2, j]
                V[_U1, j] = n1 if act else V[_U1, j]
                V[_U2, j] = n2 if act else V[_U2, j]
            if record:
                for j in range(min(_LANES, nb - base)):
                    m = base + j
                    xs[m, step, 0], xs[m, step, 1], xs[m, step, 2], xs[m, step, 3] = (
                        V[_Q1, j],
                        V[_Q2, j],
                        V[_W1, j],
                        V[_W2, j],
                    )
                    us[m, step, 0], us[m, step, 1] = V[_U1, j], V[_U2, j]
            alive = False
            for j in range(_LANES):
                act = V[_ACT, j] != 0.0
                q1, q2, w1, w2, u1, u2 = V[_Q1, j], V[_Q2, j], V[_W1, j], V[_W2, j], V[_U1, j], V[_U2, j]
                isf = C[_ISF, j] != 0.0
                start, stop, mag = C[_START, j], C[_STOP, j], C[_MAG, j]
                f0 = mag if (isf & (start <= t) & (t < stop)) else 0.0
                fm = mag if (isf & (start <= t + h2) & (t + h2 < stop)) else 0.0
                fe = mag if (isf & (start <= t + dt) & (t + dt < stop)) else 0.0
                a1, a2, s1, co1, s12, c12, t1 = _accel(q1, q2, w1, w2, u1, u2, f0, C, j)
                code = _event(q1, q2, w1, w2, a1, a2, u1, f0, s1, co1, s12, c12, t1, C, j, crit)
                b1, b2, _, _, _, _, _ = _accel(q1 + h2 * w1, q2 + h2 * w2, w1 + h2 * a1, w2 + h2 * a2, u1, u2, fm, C, j)
                g1, g2, _, _, _, _, _ = _accel(
                    q1 + h2 * (w1 + h2 * a1), q2 + h2 * (w2 + h2 * a2), w1 + h2 * b1, w2 + h2 * b2, u1, u2, fm, C, j
                )
                d1, d2, _, _, _, _, _ = _accel(
                    q1 + dt * (w1 + h2 * b1), q2 + dt * (w2 + h2 * b2), w1 + dt * g1, w2 + dt * g2, u1, u2, fe, C, j
                )
                # RK4 on (q, w): position stages use the stage velocities w + (stage) * a
                nq1 = q1 + dt / 6.0 * (w1 + 2.0 * (w1 + h2 * a1) + 2.0 * (w1 + h2 * b1) + (w1 + dt * g1))
                nq2 = q2 + dt / 6.0 * (w2 + 2.0 * (w2 + h2 * a2) + 2.0 * (w2 + h2 * b2) + (w2 + dt * g2))
                nw1 = w1 + dt / 6.0 * (a1 + 2.0 * b1 + 2.0 * g1 + d1)
                nw2 = w2 + dt / 6.0 * (a2 + 2.0 * b2 + 2.0 * g2 + d2)
                finite = ((nq1 - nq1) + (nq2 - nq2) + (nw1 - nw1) + (nw2 - nw2)) == 0.0
                ok = act & (code == 0.0)
                move = ok & (step < n_steps)
                fell = act & (code != 0.0)
                blew = move & ~finite
                V[_EV, j] = code if fell else (_DIVERGED if blew else V[_EV, j])
                V[_EVT, j] = t if fell else ((step + 1) * dt if blew else V[_EVT, j])
                V[_ACT, j] = 0.0 if (fell | blew) else V[_ACT, j]
                # the failing step's torque counts: it acted at the sample of the event
                V[_PK1, j] = abs(u1) if (act & (abs(u1) > V[_PK1, j])) else V[_PK1, j]
                V[_PK2, j] = abs(u2) if (act & (abs(u2) > V[_PK2, j])) else V[_PK2, j]
                V[_LAST, j] = fstep if (ok & ((abs(q1) > band) | (abs(q2) > band))) else V[_LAST, j]
                keep = move & finite
                V[_Q1, j] = nq1 if keep else q1
                V[_Q2, j] = nq2 if keep else q2
                V[_W1, j] = nw1 if keep else w1
                V[_W2, j] = nw2 if keep else w2
                alive |= V[_ACT, j] != 0.0
            if not alive:  # every member of the block has ended: freeze the rest of the record
                if record:
                    for s in range(step + 1, n_steps + 1):
                        for j in range(min(_LANES, nb - base)):
                            m = base + j
                            for r in range(4):
                                xs[m, s, r] = xs[m, step, r]
                            us[m, s, 0], us[m, s, 1] = us[m, step, 0], us[m, step, 1]
                break
        for j in range(min(_LANES, nb - base)):
            m = base + j
            code = V[_EV, j]
            ev[m] = np.int64(code)
            evt[m] = V[_EVT, j]
            ret[m] = math.nan if (code != 0.0 or V[_LAST, j] == n_steps) else (V[_LAST, j] + 1.0) * dt
            peak[m, 0], peak[m, 1] = V[_PK1, j], V[_PK2, j]
            bad[m] = V[_BAD, j]


def _momentum_rows_source(x, p, g, out):  # type: ignore[no-untyped-def]
    # control.momentum.momentum_terms over the rows of x (batch, 4): torques into out, the infeasible count back
    count = 0
    for i in range(x.shape[0]):
        u1, u2, feasible = momentum_terms(x[i, 0], x[i, 1], x[i, 2], x[i, 3], p, g)
        out[i, 0], out[i, 1] = u1, u2
        count += 0 if feasible else 1
    return count


def _mpc_rows_source(M, p, x, mem, out, status):  # type: ignore[no-untyped-def]
    # control.mpc_kernel.mpc_step_terms for the rows of x (k, 4), row i with memory mem[i]
    for i in range(x.shape[0]):
        u1, u2, st = mpc_step_terms(M, p, x[i, 0], x[i, 1], x[i, 2], x[i, 3], mem[i])
        out[i, 0], out[i, 1] = u1, u2
        status[i] = st


@dataclass(frozen=True)
class Imperfections:
    """Sensor and actuator imperfections of the closed loop in :func:`run_batch`.

    At each control update (every ``period``) the controller sees the true
    state of ``delay`` updates earlier (the ``t = 0`` state, before any push,
    for the first ``delay`` updates) plus Gaussian noise, and commands
    ``-K x_meas + u0 + torque_noise N(0, 1)``, then the saturation and ankle
    bounds; the velocity limit uses the *true* joint velocity (it models the
    motor).  The applied torque follows a first-order lag, exactly discretised
    for a command held over each RK4 step,
    ``u_app += (1 - exp(-dt / torque_lag)) (u_cmd - u_app)``, held within the
    step and starting at the first command.

    The noise is counter-based: a hash of (``seed``, global member index,
    control tick, channel), so runs are bit-identical between runs and chunk
    sizes, and all-zero imperfections give the nominal run bit for bit.

    Attributes
    ----------
    angle_noise : float
        Standard deviation of the noise on the measured q1, q2, rad (>= 0).
    rate_noise : float
        Standard deviation on the measured dq1, dq2, rad/s (>= 0).
    torque_noise : float
        Standard deviation added to each commanded torque before saturation, N·m (>= 0).
    torque_lag : float
        First-order motor time constant, s (0: none).
    delay : int
        Measurement delay in control periods (>= 0).
    seed : int
        Noise seed, 0 <= seed < 2**63.
    """

    angle_noise: float = 0.0
    rate_noise: float = 0.0
    torque_noise: float = 0.0
    torque_lag: float = 0.0
    delay: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("angle_noise", "rate_noise", "torque_noise", "torque_lag"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise SimulationError(f"{name} must be a finite number >= 0 (got {value!r})")
            object.__setattr__(self, name, float(value))
        for name, top in (("delay", 10**6), ("seed", 2**63 - 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= value <= top:
                raise SimulationError(f"{name} must be an integer within 0 … {top} (got {value!r})")
            object.__setattr__(self, name, int(value))


@dataclass(frozen=True, eq=False)
class BatchMetrics:
    """Per-member results of :func:`run_batch`.

    Attributes
    ----------
    event : ndarray of int (batch,)
        Event code (an :class:`~biped_balance.model.events.Event` value; 0 none).
    event_time : ndarray (batch,)
        s; NaN without an event.
    return_time : ndarray (batch,)
        First time after which |q1|, |q2| stay within the band, s; NaN if not.
    peak_torque : ndarray (batch, 2)
        max |u| up to and including the sample of the event, N·m.
    t : ndarray (n,) or None
    x : ndarray (batch, n, 4) or None
        Full trajectories (``record=True``), frozen after an event.
    u : ndarray (batch, n, 2) or None
    infeasible : ndarray of int (batch,) or None
        A compiled policy's control updates without a feasible QP (``run_batch(..., law=...)``).
    """

    event: NDArray[np.int64]
    event_time: FloatArray
    return_time: FloatArray
    peak_torque: FloatArray
    t: FloatArray | None = None
    x: FloatArray | None = None
    u: FloatArray | None = None
    infeasible: NDArray[np.int64] | None = None

    @property
    def recovered(self) -> NDArray[np.bool_]:
        """No event and back within the band."""
        return np.equal(self.event, 0) & ~np.isnan(self.return_time)

    def member(self, i: int, *, band: float | None = None) -> Trajectory:
        """Member ``i`` of a recorded run (``record=True``) as a :class:`Trajectory`, cut at its event.

        Parameters
        ----------
        i : int
            Member index.
        band : float, optional, keyword-only
            Return band of its metrics, rad.

        Returns
        -------
        Trajectory
            The member's run, cut at its event.

        Raises
        ------
        SimulationError
            If the run kept no trajectories.
        """
        if self.t is None or self.x is None or self.u is None:
            raise SimulationError("member() needs the trajectories: run_batch(..., record=True)")
        return cut(self.t, self.x[i], self.u[i], int(self.event[i]), float(self.event_time[i]), band=band)


# Multiply-adds may fuse (FMA): IEEE otherwise, and every lane runs the same vector code, so
# results stay bit-identical between runs, chunk sizes and lane positions.
_FASTMATH = {"contract"}

# The dispatchers, made on first use by compiled(): the compiled functions call each other
# through these module globals, which numba resolves when it compiles (at the first call).
_mix: Any = None
_normal: Any = None
_sincos: Any = None
_exp_neg: Any = None
_accel: Any = None
_event: Any = None


@dataclass(frozen=True)
class Compiled:
    """The kernel's compiled functions (numba dispatchers; each compiles on its first call).

    Attributes
    ----------
    kernel
        The batch closed loop (see :func:`run_batch`).
    sincos, exp_neg
        The vectorisable ``sin, cos`` and ``exp`` on [-40, 0] (module docstring).
    accel
        Accelerations of one lane (:func:`biped_balance.model.dynamics.accel_terms` with pushes).
    event
        Event code of one lane (:func:`biped_balance.model.events.failure_code`), a float.
    momentum
        :func:`biped_balance.control.momentum.momentum_terms` over rows:
        ``momentum(x (k, 4), param_vector, constants, out (k, 2)) -> infeasible count``.
    mpc
        :func:`biped_balance.control.mpc_kernel.mpc_step_terms` over rows, each its own trajectory's next
        step: ``mpc(data, param_vector, x (k, 4), memory (k, size), out (k, 2), status (k,))``.
    """

    kernel: Any
    sincos: Any
    exp_neg: Any
    accel: Any
    event: Any
    momentum: Any
    mpc: Any


@functools.cache
def compiled() -> Compiled:
    """The compiled functions, made once per process with their on-disk cache (nothing at import)."""
    global _mix, _normal, _sincos, _exp_neg, _accel, _event
    _dual_qp._compiled()  # the dual solver's helpers, which its solve calls through module globals
    for fn in _JITABLE:
        # the contact wrench inlined into its caller's loop (numba IR): a call per pair keeps the loop scalar
        register_jitable(inline="always")(fn) if fn is _mpc_kernel.contact_wrench_terms else register_jitable(fn)
    previous = numba.config.CACHE_DIR  # type: ignore[attr-defined]
    # CACHE_DIR is read when a cached dispatcher is created; restored right after.
    numba.config.CACHE_DIR = _cache_dir()  # type: ignore[attr-defined]
    try:
        _mix = numba.njit(cache=True, inline="always")(_mix_source)
        _normal = numba.njit(cache=True)(_normal_source)
        _sincos = numba.njit(cache=True, inline="always", fastmath=_FASTMATH)(sincos_terms)
        _exp_neg = numba.njit(cache=True, inline="always", fastmath=_FASTMATH)(exp_neg_terms)
        _accel = numba.njit(cache=True, inline="always", fastmath=_FASTMATH)(_accel_source)
        _event = numba.njit(cache=True, inline="always", fastmath=_FASTMATH)(_event_source)
        kernel = numba.njit(parallel=True, cache=True, fastmath=_FASTMATH)(_kernel_source)
        # the policy's law over rows, for Policy.torque (the kernel inlines the same function)
        momentum = numba.njit(cache=True)(_momentum_rows_source)
        mpc = numba.njit(cache=True)(_mpc_rows_source)
    finally:
        numba.config.CACHE_DIR = previous  # type: ignore[attr-defined]
    return Compiled(
        kernel=kernel, sincos=_sincos, exp_neg=_exp_neg, accel=_accel, event=_event, momentum=momentum, mpc=mpc
    )


def _rows(values: list[FloatArray], width: int, nb: int) -> FloatArray:
    # One row per member (broadcast on the host: the kernel indexes plainly).
    rows = np.stack(values).reshape(len(values), width).astype(np.float64)
    return np.ascontiguousarray(np.broadcast_to(rows, (nb, width)))


def _member_table(
    plist: list[TwoLinkParams], clist: list[Controller], x0: FloatArray, crit: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The kernel's constant table (batch, _NCONST) without pushes, and the parameter rows (batch, fields)."""
    nb = x0.shape[0]
    P = _rows([param_vector(p) for p in plist], len(TwoLinkParams.field_names()), nb)
    K = _rows([c.K.ravel() for c in clist], 8, nb)
    U0 = _rows([c.u0 for c in clist], 2, nb)
    LIM = _rows([c.limit_vector() for c in clist], 6, nb)
    CONST = np.zeros((nb, _NCONST))
    CONST[:, :_NMODEL] = _lane_constants(P, crit)
    CONST[:, _K : _K + 8], CONST[:, _U0 : _U0 + 2], CONST[:, _LIM : _LIM + 6] = K, U0, LIM
    CONST[:, _X0 : _X0 + 4] = x0
    CONST[:, _IMPULSE] = -1.0
    return CONST, P


def _write_pushes(CONST: FloatArray, P: FloatArray, pushes: Sequence[Push | None], h: float, n: int) -> None:
    """Each member's push into its row of ``CONST``; an impulse lands on the step nearest its time."""
    for i, pu in enumerate(pushes):
        if pu is None or pu.magnitude == 0.0:
            continue
        row = CONST[i]
        row[_ISF], row[_MAG], row[_HEIGHT] = float(pu.kind == "force"), pu.magnitude, pu.height
        row[_START], row[_STOP] = pu.start, pu.start + pu.duration
        row[_LEAD], row[_TRUNK] = _push_levers(pu.height, P[i, 2])
        if pu.kind != "force":
            # the step whose time is nearest the impulse (ties to the later one)
            hits = [k for k in range(max(round(pu.start / h) - 1, 0), round(pu.start / h) + 2) if k < n]
            hits = [k for k in hits if k * h - 0.5 * h <= pu.start < k * h + 0.5 * h]
            row[_IMPULSE] = float(hits[0]) if hits else -1.0


def _run_chunks(
    CONST: FloatArray,
    P: FloatArray,
    crit: FloatArray,
    *,
    h: float,
    n: int,
    hold: int,
    band: float,
    record: bool,
    imp: Imperfections,
    chunk: int | None,
    law: int = 0,
    G: FloatArray | None = None,
    MD: FloatArray | None = None,
) -> tuple[NDArray[np.int64], FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The kernel over the members in chunks of ``chunk``: event, event/return time, peak torque, x, u, infeasible."""
    nb = CONST.shape[0]
    G = np.zeros((nb, 1)) if G is None else G
    MD = np.zeros(1) if MD is None else MD
    # numba types a read-only array apart from a writable one, and each type is a full compile of the
    # kernel (about a minute): the inputs go in writable (a copy only of read-only ones, such as an
    # unbroadcast np.broadcast_to view), so every call shares one compiled signature.
    CONST, P, crit, G, MD = (np.require(a, np.float64, ["C", "W"]) for a in (CONST, P, crit, G, MD))
    bad = np.zeros(nb)
    lag = -math.expm1(-h / imp.torque_lag) if imp.torque_lag > 0 else 1.0
    imp_vec = np.array([imp.angle_noise, imp.rate_noise, imp.torque_noise, lag])
    ev = np.zeros(nb, dtype=np.int64)
    evt = np.full(nb, np.nan)
    ret = np.full(nb, np.nan)
    peak = np.zeros((nb, 2))
    xs = np.zeros((nb, n, 4) if record else (1, 1, 4))
    us = np.zeros((nb, n, 2) if record else (1, 1, 2))
    size = nb if chunk is None else max(int(chunk), 1)
    kernel = compiled().kernel
    # the MPC's members dealt to the blocks in turn: neighbouring members (pushes, grid points) carry alike work,
    # so contiguous blocks left the threads unequal MPC work (about 10 and 12 ms on the benchmark's batch of 32).
    # Each member's arithmetic is its lane's alone, so the results are the same; the noise is keyed on the
    # member's index, so noisy runs keep the order.
    deal = law == 2 and imp_vec[0] == 0.0 and imp_vec[1] == 0.0 and imp_vec[2] == 0.0
    for lo in range(0, nb, size):
        k = min(lo + size, nb) - lo
        blocks = -(-k // _LANES)
        sl: slice | NDArray[np.intp] = slice(lo, lo + k)
        if deal and blocks > 1:
            sl = lo + np.argsort(np.arange(k) % blocks, kind="stable")
        outs = [a[sl] for a in (ev, evt, ret, peak, bad)] + [a[sl] if record else a for a in (xs, us)]
        kernel(
            CONST[sl],
            P[sl],
            crit,
            h,
            n - 1,
            hold,
            band,
            record,
            imp_vec,
            imp.delay,
            imp.seed,
            lo,
            law,
            G[sl],
            MD,
            *outs,
        )
        if not isinstance(sl, slice):  # fancy indexing copied: back into the members' rows
            for a, o in zip((ev, evt, ret, peak, bad, xs, us)[: 7 if record else 5], outs, strict=False):
                a[sl] = o
    return ev, evt, ret, peak, xs, us, bad


def run_batch(
    params: TwoLinkParams | list[TwoLinkParams],
    controller: Controller | list[Controller],
    x0: ArrayLike,
    *,
    duration: float,
    dt: float,
    pushes: Sequence[Push | None] | None = None,
    criteria: FailureCriteria | None = None,
    band: float = 0.01,
    period: float | None = None,
    record: bool = False,
    chunk: int | None = None,
    imperfections: Imperfections | None = None,
    law: tuple[int, ArrayLike] | None = None,
) -> BatchMetrics:
    """Run the compiled closed loop over a batch.

    Parameters
    ----------
    params : TwoLinkParams or list of TwoLinkParams
        One parameter set, or one per member.
    controller : Controller or list of Controller
        One controller, or one per member.
    x0 : array_like, shape (batch, 4)
        Initial states, rad and rad/s.
    duration, dt : float, keyword-only
        Horizon and RK4 step, s (``duration`` a multiple of ``dt``).
    pushes : list of Push or None, optional, keyword-only
        One per member.
    criteria : FailureCriteria, optional, keyword-only
        Default: divergence at pi/2 only.
    band : float, keyword-only
        Return band, rad.
    period : float, optional, keyword-only
        Controller period (a multiple of ``dt``), s; default: every step.
    record : bool, keyword-only
        Keep the full trajectories.
    chunk : int, optional, keyword-only
        Members per kernel call (memory bound for huge batches); results do
        not depend on it.
    imperfections : Imperfections, optional, keyword-only
        Sensor noise, measurement delay, torque noise and motor lag (see
        :class:`Imperfections`); default: none.
    law : tuple of (int, array_like), optional, keyword-only
        A compiled policy's law in place of ``u0 - K x``: its code and
        constants (one row, or one per member), as a policy's ``kernel_law()``
        gives them (1: :func:`biped_balance.control.momentum.momentum_terms`, one row of
        constants or one per member; 2: :func:`biped_balance.control.mpc_kernel.mpc_step_terms`, the
        flat :func:`~biped_balance.control.mpc_kernel.mpc_kernel_data` shared by all members);
        the controllers then give only the motor law's limits.  Default: the
        controllers' affine feedback.

    Returns
    -------
    BatchMetrics
        Per member: event, event time, return time and the other metrics
        (arrays of shape (batch,)), and with ``record`` the trajectories.
    """
    x0 = np.ascontiguousarray(np.asarray(x0, dtype=np.float64))
    if x0.ndim != 2 or x0.shape[1] != 4 or not np.all(np.isfinite(x0)):
        raise SimulationError(f"x0 must be a finite (batch, 4) array (got shape {x0.shape})")
    nb = x0.shape[0]
    t = time_grid(duration, dt)
    hold = hold_steps(period, dt) or 1
    plist = params if isinstance(params, list) else [params]
    clist = controller if isinstance(controller, list) else [controller]
    for name, seq in (("params", plist), ("controller", clist)):
        if len(seq) not in (1, nb):
            raise SimulationError(f"give one {name} or one per member ({nb}), got {len(seq)}")
    crit = (criteria or FailureCriteria(foot=None, joint_range=None)).vector()
    CONST, P = _member_table(plist, clist, x0, crit)
    n = t.size
    h = float(t[1])
    if pushes is not None:
        if len(pushes) != nb:
            raise SimulationError(f"pushes must give one entry per member ({nb}), got {len(pushes)}")
        _write_pushes(CONST, P, pushes, h, n)
    code, G, MD = 0, None, None
    if law is not None:
        code = int(law[0])
        if code == 1:
            G = np.ascontiguousarray(np.broadcast_to(np.atleast_2d(np.asarray(law[1], dtype=np.float64)), (nb, _N_LAW)))
        elif code == 2:
            MD = np.ascontiguousarray(np.asarray(law[1], dtype=np.float64).ravel())
        else:
            raise SimulationError(f"law code must be 1 (the capture-point policy) or 2 (the MPC) (got {code})")
    ev, evt, ret, peak, xs, us, bad = _run_chunks(
        CONST,
        P,
        crit,
        h=h,
        n=n,
        hold=hold,
        band=band,
        record=record,
        imp=imperfections or Imperfections(),
        chunk=chunk,
        law=code,
        G=G,
        MD=MD,
    )
    return BatchMetrics(
        event=ev,
        event_time=evt,
        return_time=ret,
        peak_torque=peak,
        t=t if record else None,
        x=xs if record else None,
        u=us if record else None,
        infeasible=bad.astype(np.int64) if law is not None else None,
    )

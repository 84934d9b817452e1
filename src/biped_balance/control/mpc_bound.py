"""A proven bound on the MPC's contact-row corrections, so that a step can skip computing them.

The compiled MPC step (:func:`biped_balance.control.mpc_kernel.mpc_step_terms`) corrects the bounds of
its first ``contact_correction`` stages' CoP and friction rows by the nonlinear residual of the
contact wrench along the guessed plan: per (stage ``k``, predicted state ``j``) pair the residuals

* ``w0 = cop(z) - (cop_row . z + cop_offset)``, ``w1 = Fx(z) - fx_row . z`` and the friction cone's
  widening ``w2 = mu (Fz(z) - Fz0)``, ``z = (q1, q2, w1, w2, u1, u2)`` the predicted state ``x_j`` and
  the guess's torques of stage ``k``;

a CoP row's bounds move by ``-w0 scale``, a friction row's by ``(-w1 -+ w2) scale``.  Where the
unconstrained optimum passes every row, the step needs no QP and the corrections are used for
nothing but that check.  The step therefore first bounds every correction's magnitude by ``B_c``
and checks the rows against the worst shift (``v + B_c <= upper``, ``v - B_c >= lower``, the
same check code); only where that fails does it compute the corrections (and check again).

**What is bounded.**  Let ``Z_i = max |z_i|`` over the pairs (the predicted states and the guess's
torques, the very floats the correction reads), ``t = max_i Z_i / s_i`` for the scales ``s`` below,
and level ``k`` the smallest with ``t <= 2**-k``: every pair lies in the box
``B_k = {|z_i| <= 2**-k s_i}``.  The wrench is :func:`~biped_balance.control.mpc_kernel.wrench_tanh_terms`,
a rational function ``f(sin q1, cos q1, sin q2, cos q2, w1, w2, T1, T2, u1, u2)`` of the angles'
``sin, cos`` and of the friction's ``T_j = tanh(alpha w_j)``, which the step computes
(:func:`~biped_balance.control.mpc_kernel.contact_wrench_terms`) with polynomial ``sin, cos`` and
``exp`` (:mod:`biped_balance.model.vector_math`).  Treat the computed ``T_j`` as variables of their own:
``|T_j| <= min(1, alpha |w_j| (1 + 5u) + 2**-48)`` (``u = 2**-53``): ``exp_neg_terms`` is within 4 ulp of
libm's ``exp`` on ``[-40, 0]`` (``tests/model/test_vector_math.py``; fdlibm-style reduction and a degree-13
Taylor polynomial, remainder below ``6e-18`` relative), so within ``1.25 * 2**-50`` relative of ``exp``;
``(1 - e) / (1 + e)`` has slope at most 2 in ``e`` and ``tanh(y / 2) <= y / 2``, so with the three roundings
``|T_j| <= alpha |w_j| (1 + 5u) + 3.25 * 2**-50``, and ``|T_j| <= 1`` (a rounded ratio of ``1 - e <= 1 + e``).
With ``F(z, T)`` the exact (real) function and ``L`` the linear row (``F(0, 0) = L(0)`` up to the
rounding of the packed constants, enclosed as ``r0``), the mean value theorem on the segment from 0 to
``(z, T)``, inside the box, gives

    ``|F(z, T) - L(z)| <= r0 + sum_i |z_i| max_{B_k} |dF/dz_i - row_i| + sum_j |T_j| max_{B_k} |dF/dT_j|``.

The maxima over the box are enclosed by evaluating ``wrench_tanh_terms`` itself in interval
arithmetic (outward rounded, :class:`_Bound`) with forward derivatives.  The same evaluation
carries a running bound on the step's float error (every ``+ - * /`` rounded to nearest, any
fused multiply-add no worse; ``sin, cos`` within ``2**-49`` of the true values: fdlibm's polynomials
are within ``2**-58``, the reduction and the evaluation within a few ulp, tested within 4 ulp of
libm's), added to ``r0`` with the
rounding of the linear rows' sums (``gamma_7 (sum |row_i| |z_i| + |offset|)``).  The tables keep,
per level, the constant and the 8 coefficients for the CoP rows and for the friction rows
(``w1`` and ``mu`` times ``Fz``'s), all times ``1 + 1e-9``: that slack covers the few further
roundings of the rows and of the bound's own evaluation (each below ``2**-53`` relative).  In the
step the bound is ``R = c + sum_i Z_i D_i + sum_j tau_j D_Tj`` and ``B_c = R scale_c``; since
``|shift_c| <= B_c`` and rounding is monotone, ``fl(v - shift_c) <= fl(v + B_c)`` and
``fl(v - shift_c) >= fl(v - B_c)``: where the check passes with ``B_c`` it passes with the shifts.
NaN or infinite states fail it (a comparison with NaN is false, no level above 1).

The tables hold for the parameter vector they were built with; the step compares it with the
member's (``p``) and skips nothing for another.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from biped_balance.model.dynamics import FloatArray

__all__ = ["SLACK", "TERMS", "bound_scales", "contact_bound_table"]

SLACK = 1e-9
"""Relative slack of every table entry (covers the roundings after the residuals)."""

TERMS = 9
"""Per level and kind: the constant, the 6 coefficients of ``Z_i`` and the 2 of ``tau_j``."""

_U = 2.0**-53
_SINCOS_ERR = 2.0**-49  # |sincos_terms(x) - (sin x, cos x)| for |x| <= pi/2 (5 ulp of 1 at most: tested 4 of libm)
_TANH_ERR = 2.0**-47  # tau_j = fl(alpha' Z_j) + this >= alpha |w_j| (1 + 5u) + 2**-48


def _gamma(n: int) -> float:
    return n * _U / (1.0 - n * _U)


def _down(x: float) -> float:
    return math.nextafter(x, -math.inf)


def _up(x: float) -> float:
    return math.nextafter(x, math.inf)


Interval = tuple[float, float]


def _iadd(a: Interval, b: Interval) -> Interval:
    return _down(a[0] + b[0]), _up(a[1] + b[1])


def _ineg(a: Interval) -> Interval:
    return -a[1], -a[0]


def _imul(a: Interval, b: Interval) -> Interval:
    ps = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    return _down(min(ps)), _up(max(ps))


def _iinv(b: Interval) -> Interval:
    if b[0] <= 0.0 <= b[1]:
        raise ZeroDivisionError("interval divisor contains 0")
    return _down(1.0 / b[1]), _up(1.0 / b[0])


def _mag(a: Interval) -> float:
    return max(abs(a[0]), abs(a[1]))


def _mig(a: Interval) -> float:
    return 0.0 if a[0] <= 0.0 <= a[1] else min(abs(a[0]), abs(a[1]))


def _err(x: float) -> float:
    # a float evaluation of a sum of a few non-negative terms, made an upper bound (relative 2**-40 >> its rounding)
    return x * (1.0 + 2.0**-40)


class _Bound:
    """An enclosure of an exact (real) quantity over a box, its derivatives, and the step's float error on it.

    ``v`` encloses the exact value, ``g`` the derivative along each of the 8 variables
    ``(q1, q2, w1, w2, u1, u2, T1, T2)``, and ``e`` bounds ``|computed - exact|`` for the float evaluation
    of the same operations (each rounded to nearest; a fused multiply-add is within the same bound).
    """

    __slots__ = ("e", "g", "v")

    def __init__(self, v: Interval, g: Sequence[Interval], e: float) -> None:
        self.v, self.g, self.e = v, list(g), e

    @staticmethod
    def point(x: float) -> _Bound:
        return _Bound((x, x), [(0.0, 0.0)] * 8, 0.0)

    @staticmethod
    def _of(x: Any) -> _Bound:
        return x if isinstance(x, _Bound) else _Bound.point(float(x))

    def __neg__(self) -> _Bound:
        return _Bound(_ineg(self.v), [_ineg(d) for d in self.g], self.e)

    def __add__(self, other: Any) -> _Bound:
        b = _Bound._of(other)
        v = _iadd(self.v, b.v)
        e = self.e + b.e
        return _Bound(v, [_iadd(x, y) for x, y in zip(self.g, b.g, strict=True)], _err(e + _U * (_mag(v) + e)))

    __radd__ = __add__

    def __sub__(self, other: Any) -> _Bound:
        return self + (-_Bound._of(other))

    def __rsub__(self, other: Any) -> _Bound:
        return _Bound._of(other) + (-self)

    def __mul__(self, other: Any) -> _Bound:
        b = _Bound._of(other)
        v = _imul(self.v, b.v)
        g = [_iadd(_imul(self.v, y), _imul(b.v, x)) for x, y in zip(self.g, b.g, strict=True)]
        e = _mag(self.v) * b.e + _mag(b.v) * self.e + self.e * b.e
        return _Bound(v, g, _err(e + _U * (_mag(v) + e)))

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> _Bound:
        b = _Bound._of(other)
        inv = _iinv(b.v)
        m = _mig(b.v)
        if b.e >= m:
            raise ZeroDivisionError("the computed divisor may be 0")
        v = _imul(self.v, inv)
        # (a / b)' = (a' - (a / b) b') / b
        g = [_imul(_iadd(x, _ineg(_imul(v, y))), inv) for x, y in zip(self.g, b.g, strict=True)]
        # |a^/b^ - a/b| <= e_a / |b^| + |a| e_b / (|b| |b^|)
        mh = m - b.e
        e = self.e / mh + _mag(self.v) * b.e / (m * mh)
        return _Bound(v, g, _err(e + _U * (_mag(v) + e)))

    def __rtruediv__(self, other: Any) -> _Bound:
        return _Bound._of(other) / self


def _variable(half: float, index: int, e: float = 0.0) -> _Bound:
    g = [(0.0, 0.0)] * 8
    g[index] = (1.0, 1.0)
    return _Bound((-half, half), g, e)


def _sincos(half: float, index: int) -> tuple[_Bound, _Bound]:
    """``sin q`` and ``cos q`` over ``|q| <= half < pi/2`` (libm's values widened by 2 ulp), as computed (error)."""
    if not half < 1.5:
        raise ValueError("the angle box must lie inside |q| < 1.5 rad")
    s_hi = _up(_up(math.sin(half)))
    sin_i = (-s_hi, s_hi)  # sin is odd and increasing on the box
    cos_i = (_down(_down(math.cos(half))), 1.0)  # even, largest at 0
    gs = [(0.0, 0.0)] * 8
    gc = [(0.0, 0.0)] * 8
    gs[index] = cos_i
    gc[index] = _ineg(sin_i)
    return _Bound(sin_i, gs, _SINCOS_ERR), _Bound(cos_i, gc, _SINCOS_ERR)


def bound_scales(u_max: float) -> FloatArray:
    """The box scales ``s`` of ``(q1, q2, w1, w2, u1, u2)``: rad, rad, rad/s, rad/s, N·m, N·m (level 0's box).

    Parameters
    ----------
    u_max : float
        The largest torque bound, N·m (the guess is clipped to it).

    Returns
    -------
    ndarray, shape (6,)
    """
    return np.array([1.0, 1.0, 8.0, 8.0, u_max, u_max])


def contact_bound_table(
    p: Sequence[float],
    foot: tuple[float, float, float],
    cop_row: Sequence[float],
    cop_offset: float,
    fx_row: Sequence[float],
    fz0: float,
    friction_limit: float,
    scales: Sequence[float],
    wrench: Any,
    levels: int,
) -> FloatArray:
    """The bound's coefficients per level: ``(levels, 2, TERMS)``, kind 0 the CoP rows', 1 the friction rows'.

    Row ``[k, kind]`` is ``(c, D_q1, D_q2, D_w1, D_w2, D_u1, D_u2, D_T1, D_T2)``: over the box ``B_k`` the
    residual (CoP) or ``|w1| + |w2|`` (friction) of any pair is at most
    ``c + sum_i Z_i D_i + sum_j tau_j D_Tj`` (see the module's text).  A level whose box the enclosure
    cannot handle (a divisor's interval containing 0) is ``inf``: nothing is skipped there.

    Parameters
    ----------
    p : sequence of float
        The 16 model parameters (:func:`~biped_balance.model.dynamics.param_vector` order).
    foot : (sole height, foot mass, foot CoM x)
        As the step's packed scalars.
    cop_row : sequence of float
        The CoP's linear row (6,), m per unit (:func:`~biped_balance.control.mpc.linear_contact_rows`).
    cop_offset : float
        The CoP at ``x = 0, u = 0``, m.
    fx_row : sequence of float
        The horizontal force's linear row (6,), N per unit.
    fz0 : float
        The static normal force, N.
    friction_limit : float
        The friction cone's ``mu`` (the widening's factor).
    scales : sequence of float
        :func:`bound_scales`.
    wrench : callable
        :func:`~biped_balance.control.mpc_kernel.wrench_tanh_terms` (the function the step evaluates).
    levels : int
        Box levels: level ``k`` is ``|z_i| <= 2**-k s_i``.

    Returns
    -------
    ndarray
    """
    alpha = float(p[12])
    g7 = _gamma(7)
    out = np.full((levels, 2, TERMS), np.inf)
    pb = [_Bound.point(float(x)) for x in p]
    fb = [_Bound.point(float(x)) for x in foot]
    zero = [_Bound.point(0.0) for _ in range(6)]
    fx_0, fz_0, cop_0 = wrench(
        _Bound.point(0.0), _Bound.point(1.0), _Bound.point(0.0), _Bound.point(1.0), *zero, pb, *fb
    )
    r0 = (_mag(_iadd(cop_0.v, (-cop_offset, -cop_offset))), _mag(fx_0.v), _mag(_iadd(fz_0.v, (-fz0, -fz0))))
    for k in range(levels):
        half = [math.ldexp(float(s), -k) * (1.0 + SLACK) for s in scales]
        tau = [min(1.0, alpha * half[2 + j] * (1.0 + 1e-6) + _TANH_ERR) for j in range(2)]
        try:
            s1, c1 = _sincos(half[0], 0)
            s2, c2 = _sincos(half[1], 1)
            w1, w2 = _variable(half[2], 2), _variable(half[3], 3)
            u1, u2 = _variable(half[4], 4), _variable(half[5], 5)
            t1, t2 = _variable(tau[0], 6), _variable(tau[1], 7)
            fx, fz, cop = wrench(s1, c1, s2, c2, w1, w2, t1, t2, u1, u2, pb, *fb)
        except (ZeroDivisionError, ValueError):
            continue
        cop_d = [_mag(_iadd(cop.g[i], (-cop_row[i], -cop_row[i]))) + g7 * abs(cop_row[i]) for i in range(6)]
        cop_d += [_mag(cop.g[6 + j]) for j in range(2)]
        fx_d = [_mag(_iadd(fx.g[i], (-fx_row[i], -fx_row[i]))) + g7 * abs(fx_row[i]) for i in range(6)]
        fx_d += [_mag(fx.g[6 + j]) for j in range(2)]
        fz_d = [_mag(fz.g[i]) for i in range(8)]
        cop_c = r0[0] + cop.e + g7 * abs(cop_offset)
        fric_c = r0[1] + fx.e + friction_limit * (r0[2] + fz.e)
        fric_d = [a + friction_limit * b for a, b in zip(fx_d, fz_d, strict=True)]
        out[k, 0] = [_err(x) * (1.0 + SLACK) for x in [cop_c, *cop_d]]
        out[k, 1] = [_err(x) * (1.0 + SLACK) for x in [fric_c, *fric_d]]
    return out

"""Online step location and timing adaptation by a small QP (Khadiv et al., IEEE T-RO 2020).

Reference: M. Khadiv, A. Herzog, S. A. A. Moosavian, L. Righetti, "Walking
control based on step timing adaptation", IEEE Transactions on Robotics
36(3), 2020, sec. III-IV.

Point-foot LIP on the stance ankle ``u_0``: the DCM ``xi`` obeys ``xi(t) =
u_0 + (xi(0) - u_0) e^{omega t}``; with the step timing variable ``tau =
e^{omega T}`` the DCM at touchdown, measured ``t`` into the step, is
``u_0 + (xi_meas - u_0) e^{-omega t} tau`` — linear in ``tau``.  The
next footstep ``u_T`` and the DCM offset ``b = xi(T) - u_T`` at touchdown
satisfy

``u_T + b = u_0 + (xi_meas - u_0) e^{-omega t} tau``  (the paper's eq. 9),

and the QP, per control cycle,

``min  a_u |u_T - u_nom|^2 + a_tau (tau - tau_nom)^2 + a_b |b - b_nom|^2``

subject to the step bounds in the stance foot's frame (forward
``[-step_length_back, step_length]``, lateral separation ``[min_width,
max_width]`` towards the swing side, from
:class:`~biped_balance.control.gait.footsteps.GaitLimits`) and
``e^{omega max(T_min, t)} <= tau <= e^{omega T_max}``.  The equality is
substituted for ``b``, leaving three unknowns ``(tau, u_T)``; DAQP
(:mod:`biped_balance.control.qp`) solves it.

With ``cop`` the stance foot's CoP is a decision variable too (Khadiv, Kleff, Herzog, Moosavian,
Schaal, Righetti, "Step timing adjustment: a step toward generating robust gaits", IEEE-RAS
Humanoids 2016): held at ``u_0 + delta`` until touchdown, with ``delta`` within the sole's box
``[-back, front] x [-side, side]`` in the stance frame, it moves the touchdown DCM to

``u_T + b = u_0 + (xi_meas - u_0) e^{-omega t} tau - q``,  ``q = delta (sigma - 1)``, ``sigma = e^{-omega t} tau``.

The product ``delta sigma`` is bilinear, but in the unknowns ``(tau, u_T, q)`` the dynamics are linear
and the box on ``delta`` becomes the linear ``-back (sigma - 1) <= q_x <= front (sigma - 1)`` (and
the same sideways, in the stance frame), since ``sigma >= 1``: the QP stays exact and convex, with
``a_q |q|^2`` added to the cost.  ``q`` is the DCM displacement the CoP produces by touchdown, m.

The nominal offset of a periodic gait of step length ``L``, width ``w`` and time ``T_nom`` (eq. 12):
``b_nom = (L / (tau_nom - 1), ± w / (tau_nom + 1))`` in the stance frame, the
lateral part pointing back towards the stance foot's side.

:func:`simulate_steps` walks the point-foot LIP with the adaptation (or with
the nominal steps, fixed) to compare recovery after a DCM offset.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from biped_balance.control.gait.footsteps import NAO_GAIT, GaitLimits, Side
from biped_balance.control.qp import import_daqp
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.params import ParameterError

__all__ = [
    "MAX_STEP_TIME_RANGE",
    "NominalStep",
    "StanceCop",
    "StepAdjustment",
    "SteppingRun",
    "adjust_step",
    "nominal_offset",
    "simulate_steps",
]

MAX_STEP_TIME_RANGE = (0.1, 10.0)
"""Range of the adaptation's longest step time ``T_max``, s: 0.1 s up to the 10 s of
:data:`biped_balance.model.lip.STEP_TIME_RANGE` (and never below the limits' shortest step)."""


def _finite(name: str, value: object) -> float:
    if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value)):
        raise ParameterError(f"{name} must be a finite number (got {value!r})")
    return float(value)


@dataclass(frozen=True)
class NominalStep:
    """The nominal gait the adaptation returns to.

    Attributes
    ----------
    length : float
        Forward step, m, within ``±`` the limits' step lengths.
    width : float
        Lateral ankle separation, m, within the limits' widths.
    time : float
        Step duration ``T_nom``, s (> 0).
    """

    length: float
    width: float
    time: float

    def __post_init__(self) -> None:
        for name in ("length", "width", "time"):
            _finite(name, getattr(self, name))
        if not self.time > 0:
            raise ParameterError(f"time must be > 0 s (got {self.time:g})")
        if not self.width > 0:
            raise ParameterError(f"width must be > 0 m (got {self.width:g})")


_DAQP_INF = 1e30
"""DAQP's infinite bound."""


@dataclass(frozen=True)
class StanceCop:
    """The stance foot's CoP as a decision variable of :func:`adjust_step` (module docstring).

    Attributes
    ----------
    front, back : float
        How far the CoP may go ahead of and behind the stance ankle, m (>= 0), in its frame.
    side : float
        How far it may go to either side, m (>= 0).
    weight : float
        ``a_q``, the cost of the DCM displacement ``q`` the CoP produces by touchdown, 1/m² like the
        other weights (> 0).
    """

    front: float
    back: float
    side: float
    weight: float = 1.0

    def __post_init__(self) -> None:
        for name in ("front", "back", "side", "weight"):
            if _finite(name, getattr(self, name)) < 0:
                raise ParameterError(f"{name} must be >= 0 (got {getattr(self, name)!r})")
        if not self.weight > 0:
            raise ParameterError(f"weight must be > 0 (got {self.weight!r})")


def nominal_offset(step: NominalStep, *, omega: float, swing: Side) -> FloatArray:
    """The periodic gait's DCM offset at touchdown, ``b_nom``, in the stance foot's frame (x forward).

    Parameters
    ----------
    step : NominalStep
        Length, width, time.
    omega : float, keyword-only
        1/s (> 0).
    swing : {"left", "right"}, keyword-only
        The swing foot.

    Returns
    -------
    ndarray (2,)
        ``(L / (tau - 1), -s w / (tau + 1))``, m, ``s = +1`` for a left swing foot.
    """
    tau = math.exp(omega * step.time)
    sign = 1.0 if swing == "left" else -1.0
    return np.array([step.length / (tau - 1.0), -sign * step.width / (tau + 1.0)])


@dataclass(frozen=True)
class StepAdjustment:
    """The QP's answer for one control cycle.

    Attributes
    ----------
    footstep : ndarray (2,)
        Next footstep ``u_T``, m (world frame).
    step_time : float
        ``T = log(tau) / omega``, s from the step's start.
    tau : float
        ``e^{omega T}``.
    offset : ndarray (2,)
        Predicted DCM offset at touchdown ``b``, m (world frame).
    exit_flag : int
        DAQP's exit flag (1: optimal).
    cost : float
        The QP's objective at the answer (to choose between regions, e.g. a cross-over or not).
    cop : ndarray (2,)
        The stance CoP's offset from the stance ankle until touchdown, ``delta``, m (world frame;
        zeros without :class:`StanceCop`).
    """

    footstep: FloatArray
    step_time: float
    tau: float
    offset: FloatArray
    exit_flag: int
    cost: float = math.nan
    cop: FloatArray = field(default_factory=lambda: np.zeros(2))


def _rotation(yaw: float) -> FloatArray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def adjust_step(
    dcm: ArrayLike,
    stance: ArrayLike,
    *,
    elapsed: float,
    omega: float,
    swing: Side,
    nominal: NominalStep,
    yaw: float = 0.0,
    limits: GaitLimits = NAO_GAIT,
    max_step_time: float = 0.8,
    weights: tuple[float, float, float] = (1.0, 1e-3, 1000.0),
    lateral: tuple[float, float] | None = None,
    cop: StanceCop | None = None,
) -> StepAdjustment:
    """Solve the step-adaptation QP (see the module docstring) for the measured DCM.

    Parameters
    ----------
    dcm : array_like (2,)
        Measured DCM ``xi_meas``, m.
    stance : array_like (2,)
        Stance ankle ``u_0``, m.
    elapsed : float, keyword-only
        Time since the step started, s, within [0, max_step_time].
    omega : float, keyword-only
        ``sqrt(g / z)``, 1/s, in (0, 100].
    swing : {"left", "right"}, keyword-only
        The swing foot (the side the lateral bound opens to).
    nominal : NominalStep, keyword-only
        The gait to return to: ``u_nom = u_0 + R(yaw) (L, ±w)``, ``tau_nom``, ``b_nom``.
    yaw : float, keyword-only
        Stance foot heading, rad.
    limits : GaitLimits, keyword-only
        Step bounds; NAO's by default (the shortest step ``limits.step_time``
        is ``T_min``).
    max_step_time : float, keyword-only
        ``T_max``, s, within :data:`MAX_STEP_TIME_RANGE` and >= ``limits.step_time``.
    weights : tuple of float, keyword-only
        ``(a_u, a_tau, a_b)``, each > 0.  The defaults are a choice: the offset
        weighted most, as in the paper's examples; ``tau`` is of order 10 for NAO
        (``omega T`` about 2.5), hence its small weight (with ``a_tau = 1`` the
        timing barely adapts and a 1 cm lateral DCM offset is not recovered).
    lateral : (float, float) or None, keyword-only
        The step's lateral range in the stance foot's frame, measured towards the swing side, m
        (low < high); None: ``[limits.min_width, limits.max_width]``.  A negative range is a
        cross-over (the swing foot landing past the stance ankle, e.g. ``[-l_x, 0]`` with
        :meth:`~biped_balance.model.lateral_lip.LateralStepLimits.cross_reach`).
    cop : StanceCop or None, keyword-only
        The stance CoP as a decision variable (module docstring): its box and weight; None: the
        point foot (the CoP held on the stance ankle).

    Returns
    -------
    StepAdjustment
        The next footstep, the step time, ``tau``, the predicted offset and, with ``cop``, the CoP
        offset from the stance ankle.

    Raises
    ------
    ParameterError
        For an input out of its range, or a QP DAQP finds infeasible.
    """
    xi = np.asarray(dcm, dtype=float)
    u0 = np.asarray(stance, dtype=float)
    if xi.shape != (2,) or u0.shape != (2,) or not (np.all(np.isfinite(xi)) and np.all(np.isfinite(u0))):
        raise ParameterError("dcm and stance must be finite (x, y) points, m")
    if not (isinstance(omega, (int, float)) and math.isfinite(omega) and 0 < omega <= 100):
        raise ParameterError(f"omega must be within (0, 100] 1/s (got {omega!r})")
    low, high = MAX_STEP_TIME_RANGE
    t_max = _finite("max_step_time", max_step_time)
    if not (high >= t_max >= max(low, limits.step_time)):
        raise ParameterError(
            f"max_step_time must be within [{max(low, limits.step_time):g}, {high:g}] s (got {max_step_time!r})"
        )
    t = _finite("elapsed", elapsed)
    if not 0 <= t <= t_max:
        raise ParameterError(f"elapsed must be within [0, max_step_time = {t_max:g}] s (got {elapsed!r})")
    if swing not in ("left", "right"):
        raise ParameterError(f"swing must be 'left' or 'right' (got {swing!r})")
    if len(weights) != 3 or not all(_finite("weights", w) > 0 for w in weights):
        raise ParameterError(f"weights must be three numbers > 0 (got {weights!r})")
    a_u, a_tau, a_b = (float(w) for w in weights)
    yaw = _finite("yaw", yaw)
    R = _rotation(yaw)
    sign = 1.0 if swing == "left" else -1.0
    u_nom = u0 + R @ np.array([nominal.length, sign * nominal.width])
    tau_nom = math.exp(omega * nominal.time)
    b_nom = R @ nominal_offset(nominal, omega=omega, swing=swing)
    g = (xi - u0) * math.exp(-omega * t)  # u_T + b = u_0 + g tau
    c = u0 - b_nom
    if cop is None:
        # unknowns z = (tau, u_x, u_y); b = u_0 + g tau - u
        #   a_u |u - u_nom|^2 + a_tau (tau - tau_nom)^2 + a_b |g tau - u + (u_0 - b_nom)|^2
        n = 3
        H = np.zeros((3, 3))
        H[0, 0] = a_tau + a_b * float(g @ g)
        H[0, 1:] = H[1:, 0] = -a_b * g
        H[1:, 1:] = (a_u + a_b) * np.eye(2)
        f = np.concatenate([[-a_tau * tau_nom + a_b * float(g @ c)], -a_u * u_nom - a_b * c])
    else:
        # unknowns z = (tau, u_x, u_y, q_x, q_y); b = u_0 + g tau - q - u = M z + c, M = [g, -I, -I]
        #   a_u |u - u_nom|^2 + a_tau (tau - tau_nom)^2 + a_b |M z + c|^2 + a_q |q|^2
        n = 5
        M = np.zeros((2, n))
        M[:, 0] = g
        M[:, 1:3] = M[:, 3:5] = -np.eye(2)
        H = a_b * M.T @ M
        H[0, 0] += a_tau
        H[1:3, 1:3] += a_u * np.eye(2)
        H[3:5, 3:5] += cop.weight * np.eye(2)
        f = a_b * M.T @ c
        f[0] -= a_tau * tau_nom
        f[1:3] -= a_u * u_nom
    H, f = 2.0 * H, 2.0 * f
    # bounds: tau (simple), then the step in the stance frame, R' (u - u_0)[, then the CoP box]
    tau_low = math.exp(omega * max(limits.step_time, t))
    tau_high = math.exp(omega * t_max)
    if lateral is None:
        lateral = (limits.min_width, limits.max_width)
    lo, hi = (_finite("lateral", v) for v in lateral)
    if not lo < hi:
        raise ParameterError(f"lateral must be a range (low < high), m (got {lateral!r})")
    lateral = (lo, hi) if sign > 0 else (-hi, -lo)
    offset0 = R.T @ u0
    rows = [np.concatenate([[0.0], R.T[0], np.zeros(n - 3)]), np.concatenate([[0.0], R.T[1], np.zeros(n - 3)])]
    upper = [tau_high, limits.step_length + offset0[0], lateral[1] + offset0[1]]
    lower = [tau_low, -limits.step_length_back + offset0[0], lateral[0] + offset0[1]]
    if cop is not None:
        e_t = math.exp(-omega * t)  # sigma = e_t tau
        for axis, (low_reach, high_reach) in enumerate(((cop.back, cop.front), (cop.side, cop.side))):
            q_row = np.concatenate([[0.0, 0.0, 0.0], R.T[axis]])
            # (R' q)_axis <= high (sigma - 1)  and  (R' q)_axis >= -low (sigma - 1)
            rows.append(q_row - np.concatenate([[high_reach * e_t], np.zeros(4)]))
            upper.append(-high_reach)
            lower.append(-_DAQP_INF)
            rows.append(q_row + np.concatenate([[low_reach * e_t], np.zeros(4)]))
            upper.append(_DAQP_INF)
            lower.append(low_reach)
    A = np.array(rows)
    daqp = import_daqp()
    z, _, flag, _ = daqp.solve(H, f, A, np.array(upper), np.array(lower), np.zeros(len(upper), dtype=np.int32))
    if flag < 1:
        raise ParameterError(f"the step-adjustment QP has no solution (DAQP exit flag {flag})")
    z = np.asarray(z, dtype=float)
    tau = float(z[0])
    u = z[1:3].copy()
    q = z[3:5].copy() if cop is not None else np.zeros(2)
    b = u0 + g * tau - q - u
    cost = (
        a_u * float((u - u_nom) @ (u - u_nom)) + a_tau * (tau - tau_nom) ** 2 + a_b * float((b - b_nom) @ (b - b_nom))
    )
    sigma = tau * math.exp(-omega * t)
    if cop is not None:
        cost += cop.weight * float(q @ q)
    cop_offset = q / (sigma - 1.0) if cop is not None and sigma - 1.0 > 1e-12 else np.zeros(2)
    return StepAdjustment(
        footstep=u,
        step_time=math.log(tau) / omega,
        tau=tau,
        offset=b,
        exit_flag=int(flag),
        cost=cost,
        cop=cop_offset,
    )


@dataclass(frozen=True, eq=False)
class SteppingRun:
    """A point-foot LIP walk of :func:`simulate_steps`.

    Attributes
    ----------
    footsteps : ndarray (s + 1, 2)
        The stance ankles in order, m (the first is the initial stance).
    step_times : ndarray (s,)
        Each step's duration, s.
    offsets : ndarray (s,)
        DCM offset from the new footstep at each touchdown, ``xi - u_T`` (x, y), norm, m.
    nominal_offsets : ndarray (s,)
        ``|b_nom|`` of the same steps, m.
    solve_times : ndarray (k,)
        Wall time of each QP solve, s (empty without adaptation).
    """

    footsteps: FloatArray
    step_times: FloatArray
    offsets: FloatArray
    nominal_offsets: FloatArray
    solve_times: FloatArray


def simulate_steps(
    *,
    steps: int,
    omega: float,
    nominal: NominalStep,
    push: ArrayLike = (0.0, 0.0),
    push_time: float = 0.1,
    adapt: bool = True,
    period: float = 0.01,
    limits: GaitLimits = NAO_GAIT,
    max_step_time: float = 0.8,
    weights: tuple[float, float, float] = (1.0, 1e-3, 1000.0),
) -> SteppingRun:
    """Walk a point-foot LIP ``steps`` steps, the DCM offset by ``push`` during the first step.

    Starts on the periodic gait (right foot stance at the origin, the DCM at
    its nominal offset, the left foot swinging); every ``period`` the DCM moves
    exactly (constant CoP on the stance ankle) and, with ``adapt``, the QP
    (:func:`adjust_step`) re-plans the next footstep and the step time; a
    step lands when its time is reached.  Without ``adapt`` every step lands
    at the nominal place and time.

    Parameters
    ----------
    steps : int, keyword-only
        Number of steps, 1 to 1000.
    omega : float, keyword-only
        1/s.
    nominal : NominalStep, keyword-only
        The gait.
    push : array_like (2,), keyword-only
        DCM jump, m (a push ``Δv`` moves the DCM by ``Δv / omega``).
    push_time : float, keyword-only
        When, s into the first step, within [0, nominal.time).
    adapt : bool, keyword-only
        Adapt the steps (True) or keep them fixed.
    period : float, keyword-only
        Control period, s, in (0, 0.1].
    limits : GaitLimits, keyword-only
        Step bounds.
    max_step_time : float, keyword-only
        ``T_max``, s.
    weights : tuple of float, keyword-only
        QP weights ``(a_u, a_tau, a_b)``.

    Returns
    -------
    SteppingRun
        Footsteps, step times, the touchdown offsets and the QP solve times.

    Raises
    ------
    ParameterError
        For an input out of range.
    """
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not 1 <= steps <= 1000:
        raise ParameterError(f"steps must be an integer within [1, 1000] (got {steps!r})")
    dt = _finite("period", period)
    if not 0 < dt <= 0.1:
        raise ParameterError(f"period must be within (0, 0.1] s (got {period!r})")
    kick = np.asarray(push, dtype=float)
    if kick.shape != (2,) or not np.all(np.isfinite(kick)) or np.abs(kick).max() > 10:
        raise ParameterError("push must be a finite (x, y) DCM jump within ±10 m")
    t_push = _finite("push_time", push_time)
    if not 0 <= t_push < nominal.time:
        raise ParameterError(f"push_time must be within [0, nominal.time = {nominal.time:g}) s (got {push_time!r})")
    stance = np.array([0.0, -nominal.width / 2])
    swing: Side = "left"
    # on the periodic gait: the DCM at the step's start is minus the offset mirrored (module docstring)
    tau_nom = math.exp(omega * nominal.time)
    xi = stance + np.array([nominal.length / (tau_nom - 1.0), nominal.width / (tau_nom + 1.0)])
    footsteps, step_times, offsets, nominal_offsets, solves = [stance.copy()], [], [], [], []
    pushed = False
    for k in range(steps):
        elapsed = 0.0
        sign = 1.0 if swing == "left" else -1.0
        target = stance + np.array([nominal.length, sign * nominal.width])
        duration = nominal.time
        while True:
            if not pushed and k == 0 and elapsed >= t_push - 1e-12:
                xi = xi + kick
                pushed = True
            if adapt:
                start = time.perf_counter()
                plan = adjust_step(
                    xi,
                    stance,
                    elapsed=min(elapsed, max_step_time),
                    omega=omega,
                    swing=swing,
                    nominal=nominal,
                    limits=limits,
                    max_step_time=max_step_time,
                    weights=weights,
                )
                solves.append(time.perf_counter() - start)
                target, duration = plan.footstep, plan.step_time
            h = min(dt, duration - elapsed)
            if h <= 1e-12:
                break
            xi = stance + (xi - stance) * math.exp(omega * h)
            elapsed += h
        offsets.append(float(np.linalg.norm(xi - target)))
        nominal_offsets.append(float(np.linalg.norm(nominal_offset(nominal, omega=omega, swing=swing))))
        step_times.append(elapsed)
        stance = np.asarray(target, dtype=float).copy()
        footsteps.append(stance.copy())
        swing = "right" if swing == "left" else "left"
    return SteppingRun(
        footsteps=np.array(footsteps),
        step_times=np.array(step_times),
        offsets=np.array(offsets),
        nominal_offsets=np.array(nominal_offsets),
        solve_times=np.array(solves),
    )

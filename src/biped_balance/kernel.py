"""Compiled batch closed loop (numba): the fast path of basin maps, strategies and sweeps.

One member per trajectory, ``prange`` over members, fixed-step RK4 with the
control held over each step (or over a longer controller period, zero-order
hold), pushes, and the failure events of :mod:`biped_balance.balance`.  The
dynamics, the control law, the push torques and the event test are the
library's own elementwise functions (:func:`biped_balance.dynamics.accel_terms`,
:func:`biped_balance.design.limit_terms`,
:func:`biped_balance.disturbance.push_terms`,
:func:`biped_balance.balance.failure_code`), compiled here with
``register_jitable``; nothing is re-implemented.

Compiled code is cached on disk (numba ``cache=True``) in a directory keyed
on the source of every compiled-in function, so the second run starts at once
and a changed function is never served stale.

Modes: metrics only (event, event time, return time, peak torques; O(batch)
memory) and full trajectories.  Members are independent and the arithmetic is
IEEE (no fastmath), so results are bit-identical between runs and between
chunk sizes.

The control is held over each RK4 step (evaluated at the step start), as on a
robot; :func:`biped_balance.simulate.simulate_batch` evaluates it at every
stage instead, so the two agree to O(dt), not bit for bit.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .balance import FailureCriteria, failure_code, foot_wrench_terms
from .design import Controller, limit_terms
from .disturbance import Push, push_terms
from .dynamics import FloatArray, accel_terms, bias_terms, mass_terms, param_vector, smooth_sign
from .params import TwoLinkParams

__all__ = ["BatchMetrics", "Imperfections", "run_batch"]

import numba
from numba.extending import register_jitable

# The library's elementwise functions, made callable from compiled code as they are.
_JITABLE = (smooth_sign, mass_terms, bias_terms, accel_terms, limit_terms, push_terms, foot_wrench_terms, failure_code)
for _fn in _JITABLE:
    register_jitable(_fn)


def _cache_dir() -> str:
    """A numba cache directory named after the source of everything compiled in.

    numba validates its cache against this file's time stamp only, but the
    kernel also compiles the functions above from other modules: keying the
    directory on their source makes any change to them a fresh compile
    instead of stale code.
    """
    digest = hashlib.sha256("".join(inspect.getsource(fn) for fn in _JITABLE).encode()).hexdigest()
    name = f"kernel-{digest[:16]}"
    bases = [os.environ.get("NUMBA_CACHE_DIR") or str(Path(__file__).with_name("__pycache__"))]
    bases.append(str(Path(tempfile.gettempdir()) / "biped-balance-numba"))  # read-only installs
    for base in bases:
        path = Path(base) / name
        try:
            path.mkdir(parents=True, exist_ok=True)
            probe = path / ".writable"
            probe.write_text("")
            probe.unlink()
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


def _deriv_source(q1, q2, w1, w2, u1, u2, force, height, p):  # type: ignore[no-untyped-def]
    if force != 0.0:
        e1, e2 = push_terms(q1, q2, height, force, p)
        return accel_terms(q1, q2, w1, w2, u1 + e1, u2 + e2, p)
    return accel_terms(q1, q2, w1, w2, u1, u2, p)


def _kernel_source(
    x0, P, K, U0, LIM, push, crit, dt, n_steps, hold, band, record, imp, delay, seed, first, ev, evt, ret, peak, xs, us
):  # type: ignore[no-untyped-def]
    nb = x0.shape[0]
    for b in numba.prange(nb):
        p = P[b]
        k = K[b]
        u0 = U0[b]
        lim = LIM[b]
        is_force, mag, height, start, stop = push[b, 0], push[b, 1], push[b, 2], push[b, 3], push[b, 4]
        q1, q2, w1, w2 = x0[b, 0], x0[b, 1], x0[b, 2], x0[b, 3]
        code = 0
        t_event = math.nan
        last_out = -1
        pk1 = 0.0
        pk2 = 0.0
        u1 = 0.0
        u2 = 0.0
        cmd1 = 0.0
        cmd2 = 0.0
        g = first + b
        noisy = imp[0] != 0.0 or imp[1] != 0.0 or imp[2] != 0.0
        lagged = imp[3] != 1.0
        hist = np.empty((delay + 1, 4))
        for step in range(n_steps + 1):
            t = step * dt
            if is_force == 0.0 and mag != 0.0 and t - 0.5 * dt <= start < t + 0.5 * dt:
                # impulse: velocity jump M^-1 J^T P (accelerations of a unit-time force P)
                a1, a2 = push_terms(q1, q2, height, mag, p)
                m11, m12, m22 = mass_terms(q2, p)
                det = m11 * m22 - m12 * m12
                w1 += (m22 * a1 - m12 * a2) / det
                w2 += (m11 * a2 - m12 * a1) / det
            if step % hold == 0:
                y1, y2, y3, y4 = q1, q2, w1, w2
                tick = step // hold
                if delay > 0:
                    # ring of the last delay + 1 updates; before that, the t = 0 state
                    hist[tick % (delay + 1), 0], hist[tick % (delay + 1), 1] = q1, q2
                    hist[tick % (delay + 1), 2], hist[tick % (delay + 1), 3] = w1, w2
                    if tick >= delay:
                        j = (tick - delay) % (delay + 1)
                        y1, y2, y3, y4 = hist[j, 0], hist[j, 1], hist[j, 2], hist[j, 3]
                    else:
                        y1, y2, y3, y4 = x0[b, 0], x0[b, 1], x0[b, 2], x0[b, 3]
                if noisy:
                    y1 += imp[0] * _normal(seed, g, tick, 0)
                    y2 += imp[0] * _normal(seed, g, tick, 1)
                    y3 += imp[1] * _normal(seed, g, tick, 2)
                    y4 += imp[1] * _normal(seed, g, tick, 3)
                v1 = u0[0] - (k[0] * y1 + k[1] * y2 + k[2] * y3 + k[3] * y4)
                v2 = u0[1] - (k[4] * y1 + k[5] * y2 + k[6] * y3 + k[7] * y4)
                if noisy:
                    v1 += imp[2] * _normal(seed, g, tick, 4)
                    v2 += imp[2] * _normal(seed, g, tick, 5)
                # the velocity limit models the motor: the true joint velocity
                cmd1, cmd2 = limit_terms(v1, v2, w1, w2, lim)
            if lagged and step > 0:
                # first-order motor, exact per step for a command held over it
                u1 += imp[3] * (cmd1 - u1)
                u2 += imp[3] * (cmd2 - u2)
            else:
                u1, u2 = cmd1, cmd2
            f0 = mag if (is_force != 0.0 and start <= t < stop) else 0.0
            a1, a2 = _deriv(q1, q2, w1, w2, u1, u2, f0, height, p)
            code = failure_code(q1, q2, w1, w2, a1, a2, u1, f0, p, crit)
            if record:
                xs[b, step, 0], xs[b, step, 1], xs[b, step, 2], xs[b, step, 3] = q1, q2, w1, w2
                us[b, step, 0], us[b, step, 1] = u1, u2
            if code != 0:
                t_event = t
                if record:
                    for j in range(step + 1, n_steps + 1):
                        xs[b, j, 0], xs[b, j, 1], xs[b, j, 2], xs[b, j, 3] = q1, q2, w1, w2
                        us[b, j, 0], us[b, j, 1] = u1, u2
                break
            if abs(u1) > pk1:
                pk1 = abs(u1)
            if abs(u2) > pk2:
                pk2 = abs(u2)
            if abs(q1) > band or abs(q2) > band:
                last_out = step
            if step == n_steps:
                break
            fm = mag if (is_force != 0.0 and start <= t + 0.5 * dt < stop) else 0.0
            fe = mag if (is_force != 0.0 and start <= t + dt < stop) else 0.0
            h2 = 0.5 * dt
            b1, b2 = _deriv(q1 + h2 * w1, q2 + h2 * w2, w1 + h2 * a1, w2 + h2 * a2, u1, u2, fm, height, p)
            c1, c2 = _deriv(
                q1 + h2 * (w1 + h2 * a1), q2 + h2 * (w2 + h2 * a2), w1 + h2 * b1, w2 + h2 * b2, u1, u2, fm, height, p
            )
            d1, d2 = _deriv(
                q1 + dt * (w1 + h2 * b1), q2 + dt * (w2 + h2 * b2), w1 + dt * c1, w2 + dt * c2, u1, u2, fe, height, p
            )
            # RK4 on (q, w): position stages use the stage velocities w + (stage) * a
            nq1 = q1 + dt / 6.0 * (w1 + 2.0 * (w1 + h2 * a1) + 2.0 * (w1 + h2 * b1) + (w1 + dt * c1))
            nq2 = q2 + dt / 6.0 * (w2 + 2.0 * (w2 + h2 * a2) + 2.0 * (w2 + h2 * b2) + (w2 + dt * c2))
            w1 = w1 + dt / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
            w2 = w2 + dt / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
            q1, q2 = nq1, nq2
            if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(w1) and math.isfinite(w2)):
                code = 6
                t_event = (step + 1) * dt
                break
        ev[b] = code
        evt[b] = t_event
        ret[b] = math.nan if (code != 0 or last_out == n_steps) else (last_out + 1) * dt
        peak[b, 0], peak[b, 1] = pk1, pk2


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
        from .simulate import SimulationError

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
        Failure code (index into :data:`biped_balance.balance.EVENTS`; 0 none).
    event_time : ndarray (batch,)
        s; NaN without an event.
    return_time : ndarray (batch,)
        First time after which |q1|, |q2| stay within the band, s; NaN if not.
    peak_torque : ndarray (batch, 2)
        max |u| before the event, N·m.
    t : ndarray (n,) or None
    x : ndarray (batch, n, 4) or None
        Full trajectories (``record=True``), frozen after an event.
    u : ndarray (batch, n, 2) or None
    """

    event: NDArray[np.int64]
    event_time: FloatArray
    return_time: FloatArray
    peak_torque: FloatArray
    t: FloatArray | None = None
    x: FloatArray | None = None
    u: FloatArray | None = None

    @property
    def recovered(self) -> NDArray[np.bool_]:
        """No event and back within the band."""
        return (self.event == 0) & ~np.isnan(self.return_time)


_previous_cache_dir = numba.config.CACHE_DIR  # type: ignore[attr-defined]
# CACHE_DIR is read when a cached dispatcher is created; restored right after.
numba.config.CACHE_DIR = _cache_dir()  # type: ignore[attr-defined]
try:
    _mix = numba.njit(cache=True, inline="always")(_mix_source)
    _normal = numba.njit(cache=True)(_normal_source)
    _deriv = numba.njit(cache=True, inline="always")(_deriv_source)
    _kernel = numba.njit(parallel=True, cache=True)(_kernel_source)
finally:
    numba.config.CACHE_DIR = _previous_cache_dir  # type: ignore[attr-defined]


def _rows(values: list[FloatArray], width: int, nb: int) -> FloatArray:
    # One row per member (broadcast on the host: the kernel indexes plainly).
    rows = np.stack(values).reshape(len(values), width).astype(np.float64)
    return np.ascontiguousarray(np.broadcast_to(rows, (nb, width)))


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
) -> BatchMetrics:
    """Run the compiled closed loop over a batch.

    Parameters
    ----------
    params, controller : one, or one per member
        A batch of parameter sets and their controllers is allowed.
    x0 : array_like (batch, 4)
    duration, dt : float
        Horizon and RK4 step, s (``duration`` a multiple of ``dt``).
    pushes : list of Push or None, optional
        One per member.
    criteria : FailureCriteria, optional
        Default: divergence at pi/2 only.
    band : float
        Return band, rad.
    period : float, optional
        Controller period (a multiple of ``dt``); default: every step.
    record : bool
        Keep the full trajectories.
    chunk : int, optional
        Members per kernel call (memory bound for huge batches); results do
        not depend on it.
    imperfections : Imperfections, optional
        Sensor noise, measurement delay, torque noise and motor lag (see
        :class:`Imperfections`); default: none.
    """
    from .simulate import SimulationError, _hold_steps, _time_grid

    x0 = np.ascontiguousarray(np.asarray(x0, dtype=np.float64))
    if x0.ndim != 2 or x0.shape[1] != 4 or not np.all(np.isfinite(x0)):
        raise SimulationError(f"x0 must be a finite (batch, 4) array (got shape {x0.shape})")
    nb = x0.shape[0]
    t = _time_grid(duration, dt)
    hold = _hold_steps(period, dt) or 1
    plist = params if isinstance(params, list) else [params]
    clist = controller if isinstance(controller, list) else [controller]
    for name, seq in (("params", plist), ("controller", clist)):
        if len(seq) not in (1, nb):
            raise SimulationError(f"give one {name} or one per member ({nb}), got {len(seq)}")
    P = _rows([param_vector(p) for p in plist], 14, nb)
    K = _rows([c.K.ravel() for c in clist], 8, nb)
    U0 = _rows([c.u0 for c in clist], 2, nb)
    LIM = _rows([c.limit_vector() for c in clist], 6, nb)
    push = np.zeros((nb, 5))
    if pushes is not None:
        if len(pushes) != nb:
            raise SimulationError(f"pushes must give one entry per member ({nb}), got {len(pushes)}")
        for i, pu in enumerate(pushes):
            if pu is not None:
                push[i] = (float(pu.kind == "force"), pu.magnitude, pu.height, pu.start, pu.start + pu.duration)
    crit = (criteria or FailureCriteria(foot=None, joint_range=None)).vector()
    n = t.size
    imp = imperfections or Imperfections()
    lag = -math.expm1(-float(t[1]) / imp.torque_lag) if imp.torque_lag > 0 else 1.0
    imp_vec = np.array([imp.angle_noise, imp.rate_noise, imp.torque_noise, lag])
    ev = np.zeros(nb, dtype=np.int64)
    evt = np.full(nb, np.nan)
    ret = np.full(nb, np.nan)
    peak = np.zeros((nb, 2))
    xs = np.zeros((nb, n, 4) if record else (1, 1, 4))
    us = np.zeros((nb, n, 2) if record else (1, 1, 2))
    size = nb if chunk is None else max(int(chunk), 1)
    for lo in range(0, nb, size):
        sl = slice(lo, min(lo + size, nb))
        _kernel(
            x0[sl],
            P[sl],
            K[sl],
            U0[sl],
            LIM[sl],
            push[sl],
            crit,
            float(t[1]),
            n - 1,
            hold,
            band,
            record,
            imp_vec,
            imp.delay,
            imp.seed,
            lo,
            ev[sl],
            evt[sl],
            ret[sl],
            peak[sl],
            xs[sl] if record else xs,
            us[sl] if record else us,
        )
    return BatchMetrics(
        event=ev,
        event_time=evt,
        return_time=ret,
        peak_torque=peak,
        t=t if record else None,
        x=xs if record else None,
        u=us if record else None,
    )

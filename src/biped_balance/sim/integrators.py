"""The integrators behind :mod:`biped_balance.sim.simulate`: batched RK4, the exact matrix exponential, adaptive
``solve_ivp``, the event cut of a sampled record, and pushes as per-member arrays.

Every function takes the plant as ``f(x, u) -> dx`` (the nonlinear equations or
the linearisation) and checks the failure criteria at the output samples.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.integrate
import scipy.linalg
from numpy.typing import NDArray

from biped_balance.control.analysis import closed_loop_matrix
from biped_balance.control.law import Controller
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.events import Event, FailureCriteria, failure_codes
from biped_balance.model.linearize import LinearModel
from biped_balance.model.params import TwoLinkParams
from biped_balance.model.pushes import Push, apply_impulse, generalized_force
from biped_balance.sim.grid import SimulationError

__all__ = ["Pushes", "expm_response", "first_event", "ivp_response", "rk4", "rk4_update"]


@dataclass(frozen=True, eq=False)
class Pushes:
    """Per-member pushes as arrays (batch,), so that every step stays vectorised."""

    is_force: NDArray[np.bool_]
    magnitude: FloatArray
    height: FloatArray
    start: FloatArray
    end: FloatArray

    @classmethod
    def build(cls, pushes: Sequence[Push | None], params: TwoLinkParams) -> Pushes | None:
        """The arrays of one push (or None) per member; None when no member is pushed.

        Raises :class:`~biped_balance.sim.grid.SimulationError` for a push above the body (``l1 + l2``).

        Parameters
        ----------
        pushes : sequence of Push or None
            One entry per member.
        params : TwoLinkParams
            Model constants (the body's height bounds the pushes).

        Returns
        -------
        Pushes or None
            The arrays, shape (batch,) each; None when no member is pushed.
        """
        if all(p is None for p in pushes):
            return None
        none = Push("impulse", 0.0, 0.0)
        items = [none if p is None else p for p in pushes]
        top = params.l1 + params.l2
        for p in items:
            if p.height > top:
                raise SimulationError(f"push height must be within 0 … l1 + l2 = {top:g} m (got {p.height})")
        return cls(
            is_force=np.array([p.kind == "force" for p in items]),
            magnitude=np.array([p.magnitude for p in items], dtype=np.float64),
            height=np.array([p.height for p in items], dtype=np.float64),
            start=np.array([p.start for p in items], dtype=np.float64),
            end=np.array([p.start + p.duration for p in items], dtype=np.float64),
        )

    def force(self, t: float) -> FloatArray:
        """Horizontal push force at time ``t`` per member, N.

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        ndarray, shape (batch,)
            Force per member, N.
        """
        return np.where(self.is_force & (self.start <= t) & (t < self.end), self.magnitude, 0.0)

    def generalized(self, x: FloatArray, force: FloatArray, params: TwoLinkParams) -> FloatArray:
        """Joint torques of the push forces, (batch, 2) N·m.

        Parameters
        ----------
        x : ndarray, shape (batch, 4)
            States, rad and rad/s.
        force : ndarray, shape (batch,)
            Push forces, N.
        params : TwoLinkParams
            Model constants.

        Returns
        -------
        ndarray, shape (batch, 2)
            Equivalent ankle and hip torques, N·m.
        """
        return generalized_force(x[..., :2], self.height, force, params)

    def kick(self, x: FloatArray, t0: float, t1: float, params: TwoLinkParams) -> FloatArray:
        """Apply the impulses due in [t0, t1) to the members' states.

        Parameters
        ----------
        x : ndarray, shape (batch, 4)
            States, rad and rad/s.
        t0, t1 : float
            The time window, s.
        params : TwoLinkParams
            Model constants.

        Returns
        -------
        ndarray, shape (batch, 4)
            The states after the impulses (``x`` itself when none is due).
        """
        due = ~self.is_force & (self.start >= t0) & (self.start < t1) & (self.magnitude != 0)
        if not due.any():
            return x
        out = x.copy()
        out[due] = apply_impulse(x[due], self.height[due], self.magnitude[due], params)
        return out


def rk4_update(
    x: FloatArray,
    k1: FloatArray,
    h: float,
    half: Callable[[FloatArray], FloatArray],
    full: Callable[[FloatArray], FloatArray],
) -> FloatArray:
    """One classical RK4 step of ``h`` s from ``x`` whose slope is ``k1``; ``half`` and ``full`` give the slope at a
    state half-way and at the end of the step.

    Parameters
    ----------
    x : ndarray, shape (..., 4)
        State at the start of the step, rad and rad/s.
    k1 : ndarray, shape (..., 4)
        Slope at ``x``.
    h : float
        Step, s.
    half : callable
        Slope at a state half-way through the step.
    full : callable
        Slope at a state at the end of the step.

    Returns
    -------
    ndarray, shape (..., 4)
        The state after the step.
    """
    k2 = half(x + 0.5 * h * k1)
    k3 = half(x + 0.5 * h * k2)
    k4 = full(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4(
    f: Callable[[FloatArray, FloatArray], FloatArray],
    controller: Controller,
    x0: FloatArray,
    t: FloatArray,
    *,
    hold: int | None,
    params: TwoLinkParams,
    criteria: FailureCriteria,
    pushes: Pushes | None,
) -> tuple[FloatArray, FloatArray, NDArray[np.int64], FloatArray]:
    """Fixed-step RK4 of the closed loop over a batch ``x0`` (batch, 4) on the grid ``t``, s.

    The control is evaluated at every stage, or held for ``hold`` steps (zero-order hold); impulses land on the
    sample nearest their time, force pulses act through their generalized torques.  Returns the states
    (batch, n, 4), torques (batch, n, 2), event codes (batch,) and event times (batch,; NaN without an event), s;
    a member's record is frozen after its event.

    Parameters
    ----------
    f : callable
        ``f(x, u)``, the state derivative of states (batch, 4) under torques (batch, 2).
    controller : Controller
        The law.
    x0 : ndarray, shape (batch, 4)
        Initial states, rad and rad/s.
    t : ndarray, shape (n,)
        The uniform grid, s.
    hold : int or None, keyword-only
        Steps per controller period; None: the law at every stage.
    params : TwoLinkParams, keyword-only
        Model constants.
    criteria : FailureCriteria, keyword-only
        What ends a member's run.
    pushes : Pushes or None, keyword-only
        One push per member, or none.

    Returns
    -------
    x : ndarray, shape (batch, n, 4)
        States, rad and rad/s.
    u : ndarray, shape (batch, n, 2)
        Torques, N·m.
    event : ndarray of int64, shape (batch,)
        Event codes.
    event_time : ndarray, shape (batch,)
        Event times, s (NaN: none).
    """
    dt = float(t[1] - t[0])
    batch = x0.shape[0]
    xs = np.empty((batch, t.size, 4))
    us = np.empty((batch, t.size, 2))
    code = np.zeros(batch, dtype=np.int64)
    when = np.full(batch, np.nan)
    x = x0.copy()
    active = np.ones(batch, dtype=bool)
    zero = np.zeros(batch)

    def deriv(z: FloatArray, u: FloatArray, force: FloatArray) -> FloatArray:
        if pushes is None:
            return f(z, u)
        return f(z, u + pushes.generalized(z, force, params))

    def law(z: FloatArray, held: FloatArray) -> FloatArray:
        return controller.torque(z) if hold is None else held

    u = controller.torque(x)
    for k in range(t.size):
        tk = float(t[k])
        if pushes is not None:
            x = pushes.kick(x, tk - 0.5 * dt, tk + 0.5 * dt, params)
        if hold is None or k % hold == 0:
            u = controller.torque(x)
        force = zero if pushes is None else pushes.force(tk)
        k1 = deriv(x, u, force)
        # Events at this sample, from the accelerations RK4 needs anyway.
        hit = active & (failure_codes(x, u, k1[:, 2:], params, criteria, push_force=force) > 0)
        if hit.any():
            code[hit] = failure_codes(x[hit], u[hit], k1[hit, 2:], params, criteria, push_force=force[hit])
            when[hit] = tk
            active &= ~hit
        xs[:, k], us[:, k] = x, u
        if k == t.size - 1:
            break
        if not active.any():
            # Everyone failed: the rest of the record is the frozen state.
            xs[:, k + 1 :], us[:, k + 1 :] = x[:, None], u[:, None]
            break
        mid = zero if pushes is None else pushes.force(tk + 0.5 * dt)
        end = zero if pushes is None else pushes.force(tk + dt)

        def half(z: FloatArray, held: FloatArray = u, force: FloatArray = mid) -> FloatArray:
            return deriv(z, law(z, held), force)

        def full(z: FloatArray, held: FloatArray = u, force: FloatArray = end) -> FloatArray:
            return deriv(z, law(z, held), force)

        x_new = rk4_update(x, k1, dt, half, full)
        finite = np.all(np.isfinite(x_new), axis=1)
        blown = active & ~finite  # overflow: the linear plant has no range
        code[blown], when[blown] = int(Event.DIVERGED), float(t[k + 1])
        active &= finite
        x = np.where(active[:, None], x_new, x)
    return xs, us, code, when


def expm_response(
    lin: LinearModel, controller: Controller, x0: FloatArray, t: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The affine linear closed loop sampled exactly (matrix exponential) on the grid ``t``: (t, x (n, 4)).

    The record is NaN from the first sample an unstable loop overflows.

    Parameters
    ----------
    lin : LinearModel
        The linear plant.
    controller : Controller
        The (unsaturated) law ``u0 - K x``.
    x0 : ndarray, shape (4,)
        Initial state, rad and rad/s.
    t : ndarray, shape (n,)
        The uniform grid, s.

    Returns
    -------
    t : ndarray, shape (n,)
        The grid, s.
    x : ndarray, shape (n, 4)
        States, rad and rad/s (NaN after an overflow).
    """
    # Augmented state [x, 1] makes the affine loop dx = Acl x + B u0 linear.
    aug = np.zeros((5, 5))
    aug[:4, :4] = closed_loop_matrix(lin, controller)
    aug[:4, 4] = lin.B_torque @ controller.u0
    step = scipy.linalg.expm(aug * float(t[1] - t[0]))
    z = np.full((t.size, 5), np.nan)
    z[0] = np.append(x0, 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(1, t.size):
            z[k] = step @ z[k - 1]
            if not np.all(np.isfinite(z[k])):
                break  # an unstable linear loop overflowed; the record is cut there
    return t, z[:, :4]


def first_event(
    f: Callable[[FloatArray, FloatArray], FloatArray],
    t: FloatArray,
    x: FloatArray,
    u: FloatArray,
    params: TwoLinkParams,
    criteria: FailureCriteria,
    pushes: Pushes | None,
) -> tuple[FloatArray, FloatArray, FloatArray, Event, float | None]:
    """Cut a sampled record at its first failure event (the same test RK4 applies per step).

    Parameters
    ----------
    f : callable
        ``f(x, u)``, the state derivative of states (n, 4) under torques (n, 2).
    t : ndarray, shape (n,)
        Sample times, s.
    x : ndarray, shape (n, 4)
        States, rad and rad/s.
    u : ndarray, shape (n, 2)
        Torques, N·m.
    params : TwoLinkParams
        Model constants.
    criteria : FailureCriteria
        What counts as a fall.
    pushes : Pushes or None
        The one member's push, or none.

    Returns
    -------
    t, x, u : ndarray
        The record up to and including the event's sample.
    event : Event
        The first event (``Event.NONE``: none).
    event_time : float or None
        Its time, s.
    """
    finite = np.all(np.isfinite(x), axis=1)
    force = np.zeros(t.size) if pushes is None else np.array([pushes.force(float(tk))[0] for tk in t])
    tau = u if pushes is None else u + generalized_force(x[:, :2], pushes.height[0], force, params)
    with np.errstate(all="ignore"):
        ddq = f(np.where(finite[:, None], x, 0.0), tau)[:, 2:]
        codes = failure_codes(np.where(finite[:, None], x, 0.0), u, ddq, params, criteria, push_force=force)
    codes = np.where(finite, codes, int(Event.DIVERGED))
    hits = np.flatnonzero(codes)
    if hits.size == 0:
        return t, x, u, Event.NONE, None
    first = int(hits[0])
    end = first + 1 if finite[first] else max(first, 1)
    return t[:end], x[:end], u[:end], Event(int(codes[first])), float(t[first])


def ivp_response(
    f: Callable[[FloatArray, FloatArray], FloatArray],
    controller: Controller,
    x0: FloatArray,
    t: FloatArray,
    *,
    rtol: float,
    atol: float,
    ivp_method: str,
    params: TwoLinkParams,
    pushes: Pushes | None,
    limit: float,
) -> tuple[FloatArray, FloatArray]:
    """Adaptive integration, piecewise between push switching times so no pulse is stepped over.

    Parameters
    ----------
    f : callable
        ``f(x, u)``, the state derivative of a state (4,) under torques (2,).
    controller : Controller
        The law.
    x0 : ndarray, shape (4,)
        Initial state, rad and rad/s.
    t : ndarray, shape (n,)
        Output times, s.
    rtol, atol : float, keyword-only
        solve_ivp tolerances.
    ivp_method : str, keyword-only
        solve_ivp method ("LSODA", "Radau", ...).
    params : TwoLinkParams, keyword-only
        Model constants.
    pushes : Pushes or None, keyword-only
        The one member's push, or none.
    limit : float, keyword-only
        |q| at which the integration stops (a fall), rad.

    Returns
    -------
    t : ndarray, shape (k,)
        Output times reached, s, with the fall's time last if it fell.
    x : ndarray, shape (k, 4)
        States, rad and rad/s.
    """
    edges = [float(t[0]), float(t[-1])]
    if pushes is not None:
        edges += [float(v) for v in (pushes.start[0], pushes.end[0]) if t[0] < v < t[-1]]
    edges = sorted(set(edges))
    xs, ts = [x0[None]], [t[:1]]
    state = x0
    for a, b in itertools.pairwise(edges):
        if pushes is not None:
            state = pushes.kick(state[None], a, a + 1e-12, params)[0] if a > 0 else state
        force = np.zeros(1) if pushes is None else pushes.force(0.5 * (a + b))

        def rhs(_t: float, z: FloatArray, force: FloatArray = force) -> FloatArray:
            u = controller.torque(z)
            if pushes is not None:
                u = u + pushes.generalized(z[None], force, params)[0]
            return f(z, u)

        def fall(_t: float, z: FloatArray) -> float:
            return float(limit - max(abs(z[0]), abs(z[1])))

        fall.terminal = True  # type: ignore[attr-defined]
        inside = t[(t > a) & (t <= b)]
        # Always end the segment at b, so the next one starts from the true state.
        stops = inside if inside.size and inside[-1] == b else np.append(inside, b)
        sol = scipy.integrate.solve_ivp(
            rhs, (a, b), state, method=ivp_method, t_eval=stops, rtol=rtol, atol=atol, events=fall
        )
        if sol.status < 0:
            raise SimulationError(f"solve_ivp failed: {sol.message}")
        times = np.asarray(sol.t, dtype=np.float64)  # a list when no sample was reached
        y = np.asarray(sol.y, dtype=np.float64).reshape(4, -1).T
        keep = np.isin(times, inside)
        ts.append(times[keep])
        xs.append(y[keep])
        if sol.status == 1:
            # Fell inside the segment: end the record with the crossing itself.
            ts.append(sol.t_events[0][:1])
            xs.append(sol.y_events[0][:1])
            break
        state = y[-1] if y.size else state
    return np.concatenate(ts), np.vstack(xs)

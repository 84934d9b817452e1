"""The push-direction bound on a coupled sagittal + frontal model (CasADi + IPOPT).

The per-plane bound curve (docs/polar.md) takes the sagittal ankle+hip bound
(:mod:`biped_balance.studies.bound.ocp`) and the lateral bound
(:mod:`biped_balance.studies.bound.lateral`) as independent.  In 3D the two
planes share the soles: the lateral weight shift moves the load between the
feet, and each foot's pitch torque (NAO has one AnklePitch motor per foot, each
with its own limit) and sagittal CoP depend on that foot's load.  This module
solves both planes together, with those couplings as constraints.

Model
-----
State ``[q1, q2, dq1, dq2, theta, dtheta]``: the sagittal two-link state
(:mod:`biped_balance.model.dynamics`) and the frontal parallelogram's
(:mod:`biped_balance.model.frontal`).  Torques ``[pitch_left, pitch_right, hip,
roll_ankle_left, roll_ankle_right, roll_hip_left, roll_hip_right]``: the two
AnklePitch motors separately, the lumped hip pitch torque, the four roll joints.
The sagittal dynamics take ``tau1 = pitch_left + pitch_right``; the frontal
dynamics are :func:`~biped_balance.model.frontal.reaction_terms`'.  A push ``P``
at ``phi`` (0 forward, 90° towards the left) starts the sagittal state at
``P cos(phi) v`` (:func:`~biped_balance.studies.bound.recovery_model.unit_push_velocity`,
at ``height``) and the frontal one at ``dtheta = P sin(phi) L / M`` (as
:func:`~biped_balance.studies.bound.lateral.lateral_bound`).

Coupling, per foot ``i`` (:func:`foot_terms`).  The frontal model gives the
loads ``fz_i`` and roll moments ``m_i``; the sagittal model gives the total
ground force ``(Fx, Fz)`` (:func:`~biped_balance.model.contact.foot_wrench_terms`).
Each foot carries

    F_i = Fz fz_i / (fz_L + fz_R),    Fx_i = Fx F_i / Fz,    Fy_i = fy_i Fz / (fz_L + fz_R),

the frontal model's split of the sagittal model's total.  Why a ratio: the
sagittal vertical acceleration of the CoM acts on the frontal chain as a change
of gravity, which scales every frontal force and moment by the same factor, so
each sole's lateral CoP ``-m_i / fz_i`` is the frontal model's own and its
constraint is lateral.py's unchanged.  The roll motion's own vertical
acceleration (order ``theta dtheta²``, at most 2 % of ``g`` on NAO's bound) is
left to the sagittal total.  ``Fx`` is split like the load: each leg's share of
the horizontal force depends on how the (lumped) hip pitch torque is split
between the two HipPitch motors, which is free; the load ratio is the split
that gives both soles the same friction ratio.  Foot ``i``'s pitch equilibrium
(its mass ``m_f / 2``, CoM ``x_f`` ahead of the ankle, sole ``h`` below, as
:mod:`biped_balance.model.contact`) gives its sagittal CoP::

    x_i F_i = -h Fx_i + (m_f / 2) g x_f - tau_net,i,
    tau_net,i = pitch_i - (c1 sgn(alpha dq1) + v1 dq1 + Ja1 ddq1) / 2,

each motor carrying half the lumped friction and rotor inertia.  Summed over
the feet this is the sagittal model's CoP.  Constraints at every RK4 point:
``F_i >= min_normal_force / 2``; ``x_i`` within the sole less ``cop_margin``;
the lateral CoP within the sole less ``margin``; friction
``Fx_i² + Fy_i² <= (mu' F_i)²``; both planes' joint ranges and velocity limits.
Bounds: each pitch motor within ``motor_limit`` (None: each within the lumped
limit, a free split), their sum within the lumped ankle limit, the hip and roll
limits.  At ``phi = 0`` the equal split is feasible, so the coupled bound is
the sagittal one; at 90° the pitch torques can cancel the feet's CoM offset,
so it is the lateral one (up to friction, which lateral.py leaves out).

Neglected: the geometric coupling of the 3D kinematics.  The two rotations do
not commute and each plane's pendulum is shortened by the other's tilt (a
factor ``cos q``), and the products of the two planes' rates (gyroscopic
terms) are left out.  Both are second order in the angles: at the diagonal
optima ``1 - cos`` of the peak tilts is reported in docs/polar.md ("The coupled
bound").

:func:`coupled_bound` maximises ``P`` and re-simulates the optimal torques with
the numpy models (:func:`~biped_balance.model.dynamics.forward_dynamics`,
:func:`~biped_balance.model.frontal.dynamics`, the same RK4 and holds), checking
every constraint strictly (no margins): a bound that does not re-simulate is not
:attr:`CoupledBound.verified`.

Needs the ``optimal`` extra (``pip install biped-balance[optimal]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_balance.model.dynamics import FloatArray, param_vector
from biped_balance.model.frontal import mass
from biped_balance.model.frontal_params import FrontalParams
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.studies.bound.compiled import ipopt_solver
from biped_balance.studies.bound.coupled_model import CoupledSettings, point_terms, resimulate, torque_bounds

# the package's own IPOPT wrapper and RK4 step (private to studies.bound): Ctrl-C must end the run, not fail the solve
from biped_balance.studies.bound.ocp import _hold_map, _interruptible, _rk4, casadi
from biped_balance.studies.bound.recovery_model import unit_push_velocity

__all__ = ["CoupledBound", "coupled_bound", "per_plane_start"]


@dataclass(frozen=True, eq=False)
class CoupledBound:
    """The optimal recovery from the largest push at ``phi`` on the coupled model, and its re-simulation.

    Attributes
    ----------
    phi : float
        Push direction, rad (0 forward, pi/2 towards the left).
    impulse : float
        Largest recoverable impulse, N·s: the maximisation's optimum if it converged and
        re-simulates, else the largest of the fixed-push solves below it that does (the
        maximisation's optimum when none does; then not :attr:`verified`).
    maximised : float
        The maximisation's optimum, N·s (>= ``impulse``; IPOPT's local answer, no certificate).
    t : ndarray, shape (N + 1,)
        Hold times, s.
    x : ndarray, shape (N + 1, 6)
        Optimal states ``[q1, q2, dq1, dq2, theta, dtheta]`` at the holds, rad and rad/s.
    tau : ndarray, shape (N, 7)
        Optimal torques ``[pitch_left, pitch_right, hip, roll ankle L, R, roll hip L, R]``, N·m.
    status : str
        IPOPT's return status of the solve that gave ``impulse``.
    iterations : int
        IPOPT iterations, all solves together.
    fixed_solves : int
        Fixed-push solves after the maximisation (0 when the maximisation verified).
    resimulated_final : ndarray, shape (6,)
        The re-simulation's state at the horizon.
    resimulated_failure : str
        The first of :data:`CHECKS` the re-simulation fails (``none``: every check passes).
    peak_tilt : tuple of 2 floats
        Largest ``|q1|`` and ``|theta|`` of the re-simulation, rad (the neglected geometric
        coupling is of order ``1 - cos`` of these).
    """

    phi: float
    impulse: float
    maximised: float
    t: FloatArray
    x: FloatArray
    tau: FloatArray
    status: str
    iterations: int
    fixed_solves: int
    resimulated_final: FloatArray
    resimulated_failure: str
    peak_tilt: tuple[float, float]

    @property
    def verified(self) -> bool:
        """True when IPOPT converged and the re-simulation passes every check of :data:`CHECKS`."""
        return self.status == "Solve_Succeeded" and self.resimulated_failure == "none"


def _start(params: TwoLinkParams, frontal: FrontalParams, phi: float, height: float) -> FloatArray:
    """The state jump of a unit (1 N·s) push at ``phi``, (6,)."""
    sag = math.cos(phi) * unit_push_velocity(params, "ankle+hip", height)
    return np.concatenate([sag, [0.0, math.sin(phi) * frontal.leg_length / mass(frontal)]])


def coupled_bound(
    params: TwoLinkParams,
    frontal: FrontalParams,
    phi: float,
    *,
    height: float,
    settings: CoupledSettings | None = None,
    guess: float = 0.1,
    warm: tuple[FloatArray, FloatArray, float] | None = None,
) -> CoupledBound:
    """The largest impulse at ``phi`` that any torque history within the limits recovers, on the coupled model.

    Parameters
    ----------
    params : TwoLinkParams
        The sagittal model.
    frontal : FrontalParams
        The frontal model (its ``hip_width`` the stance width).
    phi : float
        Push direction, rad: 0 forward, pi/2 towards the left (a push from the right).
    height : float, keyword-only
        Push height above the ankle for the sagittal part, m (``polar``: the trunk's CoM).
    settings : CoupledSettings or None, keyword-only
        Limits, discretisation and solver settings; None: the defaults.
    guess : float, keyword-only
        Impulse of the cold start, N·s (a small push is easy to recover from).
    warm : tuple (x, tau, impulse) or None, keyword-only
        Start from these states (N + 1, 6), torques (N, 7) and impulse instead (the settings'
        holds: :func:`per_plane_start`, or an earlier :class:`CoupledBound`'s); None: a cold
        start at ``guess``.

    Returns
    -------
    CoupledBound
        The impulse, the optimal trajectory and its re-simulation.

    Raises
    ------
    ParameterError
        ``phi`` or ``guess`` is not finite, ``height`` is not finite and > 0, or the two
        models' gravities differ.
    """
    if not math.isfinite(phi):
        raise ParameterError(f"phi must be finite, rad (got {phi!r})")
    if not (math.isfinite(height) and height > 0):
        raise ParameterError(f"height must be finite and > 0 m (got {height!r})")
    if not (math.isfinite(guess) and guess > 0):
        raise ParameterError(f"guess must be finite and > 0 N·s (got {guess!r})")
    if frontal.g != params.g:  # one robot, one gravity
        raise ParameterError(f"frontal.g must equal params.g = {params.g:g} m/s² (got {frontal.g!r})")
    s = settings or CoupledSettings()
    o = s.sagittal
    n, m = o.steps, o.substeps
    if warm is not None and (np.shape(warm[0]) != (n + 1, 6) or np.shape(warm[1]) != (n, 7)):
        raise ParameterError(f"warm must have {n + 1} states (6) and {n} torques (7), the settings' holds")
    ca = casadi()
    p = [float(v) for v in param_vector(params)]
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 7)

    def f(z: Any) -> Any:
        return ca.vertcat(*point_terms(ca.vertsplit(z), ca.vertsplit(u), p, frontal, s)[0])

    point = ca.Function("point", [x, u], [ca.vertcat(*point_terms(ca.vertsplit(x), ca.vertsplit(u), p, frontal, s)[1])])
    step = ca.Function("step", [x, u], [_rk4(f, o.dt / m, x)])
    hold = _hold_map(ca, point, step, 6, 7, m, n)
    X, U, P = ca.MX.sym("X", 6, n + 1), ca.MX.sym("U", 7, n), ca.MX.sym("P")
    nxt, path = hold(X[:, :n], U)
    lim = torque_bounds(frontal, s)
    scaled = U / lim[:, None]
    # A tiny smooth regulariser makes the optimum unique (and the split equal where nothing favours a foot).
    cost = -P + 1e-6 * (o.dt * ca.sumsqr(scaled) + ca.sumsqr(scaled[:, 1:] - scaled[:, :-1]))
    v = _start(params, frontal, phi, height)
    ankle = U[0, :] + U[1, :]
    g = ca.veccat(X[:, 0] - P * v, nxt - X[:, 1:], path, o.torque_limit[0] - ankle, o.torque_limit[0] + ankle)
    n_eq, n_ineq = 6 * (n + 1), int(path.numel()) + 2 * n
    opts = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": s.max_iter,
        "ipopt.tol": o.tol,
        "ipopt.constr_viol_tol": 1e-10,
    }
    div = o.criteria.divergence_limit
    vel = o.velocity_limit
    # The ranges are path constraints; the bounds keep the sagittal nodes within the divergence limit.
    xl = np.tile([[-div], [-div], [-vel[0]], [-vel[1]], [-np.inf], [-np.inf]], (1, n + 1))
    xu = -xl
    xl[:, 0], xu[:, 0] = -np.inf, np.inf  # the push sets X_0 (a constraint)
    xl[:, -1] = xu[:, -1] = 0.0  # at rest, upright, at the horizon
    lbx = np.concatenate([xl.ravel("F"), np.tile(-lim, n), [0.0]])
    ubx = np.concatenate([xu.ravel("F"), np.tile(lim, n), [np.inf]])
    lbg, ubg = np.zeros(n_eq + n_ineq), np.concatenate([np.zeros(n_eq), np.full(n_ineq, np.inf)])
    t = np.arange(n + 1, dtype=np.float64) * o.dt
    if warm is None:
        x_guess = guess * v[:, None] * np.exp(-t / 0.3)[None, :]
        start = np.concatenate([x_guess.ravel("F"), np.zeros(7 * n), [guess]])
    else:
        start = np.concatenate([np.asarray(warm[0]).ravel(), np.asarray(warm[1]).ravel(), [warm[2]]])
    solver = ipopt_solver(ca, "coupled", {"x": ca.veccat(X, U, P), "f": cost, "g": g}, opts, compiled=o.jit)
    res = _interruptible(solver, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, x0=np.clip(start, lbx, ubx))
    stats = solver.stats()
    best = _candidate(np.asarray(res["x"], dtype=np.float64).ravel(), str(stats["return_status"]), n)
    maximised, iterations, fixed = best[2], int(stats["iter_count"]), 0
    checked = resimulate(params, frontal, best[2] * v, best[1], s)
    if not (best[3] == "Solve_Succeeded" and checked[1] == "none"):
        # IPOPT often stops at the maximum's edge at an "acceptable" point that does not
        # re-simulate: as the sagittal bound's bisection does, certify a push just below it
        # by a fixed-push solve (P's bounds pinned: only the regulariser is left to minimise).
        for back in s.backoffs:
            fixed += 1
            push = maximised * (1.0 - back)
            lo, hi = lbx.copy(), ubx.copy()
            lo[-1] = hi[-1] = push
            x0 = np.concatenate([best[0].ravel(), best[1].ravel(), [push]])
            res = _interruptible(solver, lbx=lo, ubx=hi, lbg=lbg, ubg=ubg, x0=np.clip(x0, lo, hi))
            stats = solver.stats()
            iterations += int(stats["iter_count"])
            trial = _candidate(np.asarray(res["x"], dtype=np.float64).ravel(), str(stats["return_status"]), n)
            trial_check = resimulate(params, frontal, push * v, trial[1], s)
            if trial[3] == "Solve_Succeeded" and trial_check[1] == "none":
                best, checked = (trial[0], trial[1], push, trial[3]), trial_check
                break
    states, torques, impulse, status = best
    final, failure, peak = checked
    return CoupledBound(
        phi=float(phi),
        impulse=impulse,
        maximised=maximised,
        t=t,
        x=states,
        tau=torques,
        status=status,
        iterations=iterations,
        fixed_solves=fixed,
        resimulated_final=final,
        resimulated_failure=failure,
        peak_tilt=peak,
    )


def _candidate(sol: FloatArray, status: str, n: int) -> tuple[FloatArray, FloatArray, float, str]:
    """An NLP solution split into states (n + 1, 6), torques (n, 7), the impulse and IPOPT's status."""
    states = sol[: 6 * (n + 1)].reshape(n + 1, 6)
    torques = sol[6 * (n + 1) : 6 * (n + 1) + 7 * n].reshape(n, 7)
    return states, torques, float(sol[-1]), status


def per_plane_start(
    phi: float, sagittal: tuple[FloatArray, FloatArray, float], lateral: tuple[FloatArray, FloatArray, float]
) -> tuple[FloatArray, FloatArray, float]:
    """A warm start for :func:`coupled_bound` at ``phi`` from the two planes' own optima.

    The push is the per-plane combination ``min(Px / |cos phi|, Py / |sin phi|)``; each plane's
    optimal states and torques are scaled by the share of its bound that push takes (a scaled
    optimum is not an optimum of the nonlinear model, but it starts IPOPT near one).  The
    sagittal ankle torque is split equally; a push to the right mirrors the lateral optimum.

    Parameters
    ----------
    phi : float
        Push direction, rad.
    sagittal : tuple (x, u, impulse)
        The sagittal optimum in the push's x sense: states (N + 1, 4), decision torques
        ``[tau1, tau2]`` (N, 2), N·m, and its impulse, N·s
        (:class:`~biped_balance.studies.bound.ocp.OcpSolution`'s ``x``, ``control``, ``impulse``).
    lateral : tuple (x, tau, impulse)
        The lateral optimum (towards the left): states (N + 1, 2), roll torques (N, 4), N·m, and
        its impulse, N·s (:class:`~biped_balance.studies.bound.lateral.LateralBound`'s).

    Returns
    -------
    x : ndarray, shape (N + 1, 6)
        States, rad and rad/s.
    tau : ndarray, shape (N, 7)
        Torques, N·m, :class:`CoupledBound`'s order.
    impulse : float
        The per-plane combination, N·s.
    """
    (xs, us, px), (xl, ul, py) = sagittal, lateral
    c, s = math.cos(phi), math.sin(phi)
    push = min(px / abs(c) if abs(c) > 1e-12 else math.inf, py / abs(s) if abs(s) > 1e-12 else math.inf)
    a, b = push * abs(c) / px, push * abs(s) / py
    if s < 0:  # the mirror image: theta and the roll torques negated, left and right swapped
        xl, ul = -xl, -ul[:, [1, 0, 3, 2]]
    x = np.hstack([a * np.asarray(xs), b * np.asarray(xl)])
    tau = np.hstack([0.5 * a * us[:, :1], 0.5 * a * us[:, :1], a * us[:, 1:2], b * np.asarray(ul)])
    return x, tau, float(push)

"""Optimal control of push recovery on the full nonlinear two-link model (CasADi + IPOPT).

The dynamics are the toolkit's own: :func:`biped_balance.model.dynamics.accel_terms`
and :func:`biped_balance.model.contact.foot_wrench_terms` are plain arithmetic on
``np.sin``/``np.cos``/``np.exp``, so they are called here on CasADi symbols (with
CasADi's numpy mode on) and the optimiser sees exactly the simulator's equations.

Problem (multiple shooting): states ``X_k`` at ``t_k = k dt`` (``dt`` 10 ms),
torques ``U_k`` held over ``[t_k, t_k+1)``, RK4 with ``substeps`` steps inside
each interval; ``X_0`` the state just after the push, ``X_N = 0`` (at rest,
upright) at the horizon.  Path constraints at every RK4 point (both ends of each
interval with the interval's torque): CoP inside the support, friction cone,
vertical ground force above ``min_normal_force`` (no lift-off), and, with the
hip locked, the holding torque within the hip limit; bounds at the nodes:
torque limits, joint velocity limits, joint ranges.  These are the failure
events of :class:`biped_balance.model.events.Event` (tip-toe, tip-heel, slip,
lift-off, joint-range) made constraints.

The modes, the limits and the constraint functions are in :mod:`biped_balance.studies.bound.recovery_model`.

Needs the ``optimal`` extra (``pip install biped-balance[optimal]``).
"""

from __future__ import annotations

import os
import signal
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_balance.model.dynamics import FloatArray, param_vector
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.studies.bound.compiled import ipopt_solver
from biped_balance.studies.bound.recovery_model import (
    CONSTRAINTS,
    OcpSettings,
    check_mode,
    constraint_values,
    mode_dynamics,
)

__all__ = ["MAXIMIZE_ITER_FACTOR", "OcpSolution", "RecoveryProblem", "casadi"]

#: A maximisation (the push free) may take this many times ``OcpSettings.max_iter`` IPOPT iterations.
#: It climbs from a small or another mode's push, and on NAO's ankle+hip backward search it converges
#: after 376 iterations from the ankle optimum, where at 300 it was cut short three times (each retry
#: as long) and the bracket came from four fixed-push solves instead.
MAXIMIZE_ITER_FACTOR = 2


_INTERRUPTS: list[int] = []
"""The Ctrl-Cs noted during the running :func:`_interruptible` solve (the main thread's only)."""


def _interruptible(solver: Any, **args: Any) -> Any:
    """``solver(**args)``, with a Ctrl-C during it raised as KeyboardInterrupt once IPOPT has returned.

    CasADi polls Python's signals between its function evaluations and turns the
    KeyboardInterrupt into a failed solve (``NonIpopt_Exception_Thrown``), which a search
    would take for an infeasible push and go on from. Here the interrupt is noted, still
    ends the IPOPT run at CasADi's next poll (milliseconds), and is raised after it.
    """
    if threading.current_thread() is not threading.main_thread() or (
        signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        return solver(**args)  # signals are the main thread's; a custom handler is the caller's
    _INTERRUPTS.clear()

    def note(signum: int, frame: Any) -> None:
        _INTERRUPTS.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, note)
    try:
        sol = solver(**args)
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if _INTERRUPTS:
        _INTERRUPTS.clear()
        raise KeyboardInterrupt
    return sol


def _watch(ca: Any, nx: int, ng: int) -> Any:
    """An IPOPT iteration callback that can end a fixed-push solve once it is shown locally infeasible.

    Set ``watch.stop = True`` before a solve to arm it.  Each iterate's primal
    violation (largest constraint or bound violation, unscaled) and largest
    constraint multiplier ``|lam_g|`` are noted in ``watch.log``; when armed, the
    solve stops (IPOPT's ``User_Requested_Stop``, ``watch.stopped`` set) once the
    last ``window`` (10) iterates all have multipliers above ``ytol`` (1e8, IPOPT's
    own ``expect_infeasible_problem_ytol``) with the violation above ``ctol`` (1e-5,
    ten times what :attr:`OcpSolution.success` allows), the violation not falling by
    more than ``progress`` (10 %) of itself over the window: the iterates approach a
    Fritz John point of the constraints (multipliers diverging while the violation
    stays), where no feasible point is near.  Measured on NAO's bound searches
    (``benchmarks/bound.py``): no converging solve ever had one iterate past both
    thresholds (largest multiplier 3e7), while the infeasible pushes just above a
    bound stop after 20-60 iterations instead of IPOPT's limit (300).

    ``watch.limit`` (None: IPOPT's own ``max_iter``) ends a solve after that many
    iterations (``watch.limited`` set), at the iterate where IPOPT's ``max_iter``
    would have: one compiled NLP serves solves of different limits.
    """

    class Watch(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.stop, self.stopped = False, False
            self.limit: int | None = None
            self.limited = False
            self.bounds: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None
            self.log: list[tuple[float, float]] = []
            self.window, self.ytol, self.ctol, self.progress = 10, 1e8, 1e-5, 0.1
            self.construct("watch", {})

        def get_n_in(self) -> int:
            return int(ca.nlpsol_n_out())

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return str(ca.nlpsol_out(i))

        def get_name_out(self, i: int) -> str:
            return "ret"

        def get_sparsity_in(self, i: int) -> Any:
            name = ca.nlpsol_out(i)
            n = {"f": 1, "x": nx, "lam_x": nx, "g": ng, "lam_g": ng}.get(name, 0)
            return ca.Sparsity.dense(n, 1) if n else ca.Sparsity(0, 0)

        def eval(self, arg: list[Any]) -> list[Any]:
            # A Ctrl-C landing in this callback (raised by _interruptible's handler, or wrapped by CasADi's
            # DM.__array__ as a SystemError) would be printed by CasADi with its traceback: stop IPOPT
            # here instead; _interruptible raises the interrupt once the solve has returned.
            try:
                return self._eval(arg)
            except BaseException:
                if _INTERRUPTS:
                    return [1]
                raise

        def _eval(self, arg: list[Any]) -> list[Any]:
            x, g, lam_g = (np.asarray(arg[i]).ravel() for i in (0, 2, 4))
            lbx, ubx, lbg, ubg = self.bounds  # type: ignore[misc]
            violation = max(
                float(np.max(np.maximum(lbg - g, 0.0), initial=0.0)),
                float(np.max(np.maximum(g - ubg, 0.0), initial=0.0)),
                float(np.max(np.maximum(lbx - x, 0.0), initial=0.0)),
                float(np.max(np.maximum(x - ubx, 0.0), initial=0.0)),
            )
            self.log.append((violation, float(np.max(np.abs(lam_g), initial=0.0))))
            if self.stop and len(self.log) >= self.window:
                last = self.log[-self.window :]
                if (
                    all(c > self.ctol and y > self.ytol for c, y in last)
                    and last[-1][0] > (1 - self.progress) * last[0][0]
                ):
                    self.stopped = True
                    return [1]
            if self.limit is not None and len(self.log) > self.limit:  # iterates 0 ... limit seen
                self.limited = True
                return [1]
            return [0]

    return Watch()


def casadi() -> Any:
    """The casadi module, with numpy mode on; a one-line error naming the extra if it is missing."""
    # IPOPT's linear algebra (CasADi's bundled OpenBLAS) on one thread unless the user says otherwise:
    # its matrices are small, and spare BLAS threads spinning beside other work cost more than they give.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        import casadi as ca
    except ImportError:  # pragma: no cover - depends on the installation
        raise ParameterError("trajectory optimisation needs casadi: pip install 'biped-balance[optimal]'") from None
    # numpy functions on CasADi symbols return CasADi expressions (the model code calls np.sin etc.).
    ca.GlobalOptions.setNumpyMode(1)
    return ca


@dataclass(frozen=True, eq=False)
class OcpSolution:
    """One solve of the recovery problem.

    Attributes
    ----------
    mode : str
    success : bool
        IPOPT converged and the constraints hold to ``violation <= 1e-6``.
    status : str
        IPOPT's return status.
    impulse : float
        The push magnitude of this solution, N·s (fixed, or the maximised one).
    t : ndarray (N + 1,)
        Times of the holds' ends, s.
    x : ndarray (N + 1, 4)
        States there (``x[0]`` just after the push).
    u : ndarray (N, 2)
        Torques at the start of each hold (in ``ankle`` mode ``tau2`` is
        the holding torque there), N·m.
    control : ndarray (N, 2)
        The decision torques, held over each interval (``tau2`` unused in ``ankle`` mode).
    t_fine : ndarray (K,)
        Times of every RK4 step's start and of the horizon, ``K = N substeps + 1``, s.
    x_fine : ndarray (K, 4)
        States there.
    path : ndarray (N, substeps + 1, 11)
        Constraint values (:data:`CONSTRAINTS`) at the RK4 points of each hold
        (its start, each step's end), with the hold's torque.
    multipliers : ndarray (N, substeps + 1, 11)
        |Lagrange multiplier| of each path constraint (0 for families the mode does not use).
    violation : float
        Largest constraint or bound violation of the returned point.
    iterations : int
    warm : dict
        Primal and dual values for warm-starting the next solve (``x`` alone
        warm-starts another mode: the variables have the same layout).
    """

    mode: str
    success: bool
    status: str
    impulse: float
    t: FloatArray
    x: FloatArray
    u: FloatArray
    control: FloatArray
    t_fine: FloatArray
    x_fine: FloatArray
    path: FloatArray
    multipliers: FloatArray
    violation: float
    iterations: int
    warm: dict[str, Any]


def _rk4(f: Any, h: float, x: Any) -> Any:
    """One RK4 step of ``f`` from ``x``, the formula of :func:`~biped_balance.sim.simulate.simulate_torque`."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _hold_map(ca: Any, point: Any, step: Any, nx: int, nu: int, substeps: int, n: int) -> Any:
    """One hold, mapped over ``n``: ``(x, u)`` to the state after ``substeps`` steps and the path rows of each
    step's start and of the end (the lateral and coupled bounds' multiple shooting)."""
    xm, um = ca.MX.sym("x", nx), ca.MX.sym("u", nu)
    z, points = xm, []
    for _ in range(substeps):
        points.append(point(z, um))
        z = step(z, um)
    points.append(point(z, um))
    return ca.Function("hold", [xm, um], [z, ca.vertcat(*points)]).map(n)


class RecoveryProblem:
    """The NLP of one (params, mode, settings), built once and solved for many pushes.

    Decision variables: the states at the holds' ends ``X`` (4, N + 1), the
    torques ``U`` (2, N) and the impulse ``P``; ``X_0 = P v`` with ``v`` the
    velocity jump of a unit impulse (a parameter, so that one problem serves
    every height and direction).  Each hold is ``substeps`` calls of one RK4
    step function (so that compiled code holds it, and its derivatives, once).
    :meth:`solve` fixes ``P``; :meth:`maximize` frees it and maximises it.
    """

    def __init__(self, params: TwoLinkParams, mode: str, settings: OcpSettings) -> None:
        ca = casadi()
        self.mode, self.settings, self.params = check_mode(mode), settings, params
        s, n, m = settings, settings.steps, settings.substeps
        p = [float(v) for v in param_vector(params)]
        x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)

        def f(z: Any) -> Any:
            return ca.vertcat(*mode_dynamics(ca.vertsplit(z), ca.vertsplit(u), p, mode)[0])

        rk4 = ca.Function("rk4", [x, u], [_rk4(f, s.dt / m, x)])
        point = ca.Function(
            "point", [x, u], [ca.vertcat(*constraint_values(ca.vertsplit(x), ca.vertsplit(u), p, mode, s))]
        )
        tau = ca.Function("tau", [x, u], [ca.vertcat(*mode_dynamics(ca.vertsplit(x), ca.vertsplit(u), p, mode)[1])])
        xm, um = ca.MX.sym("x", 4), ca.MX.sym("u", 2)
        z, points, states = xm, [], []
        for _ in range(m):
            points.append(point(z, um))
            states.append(z)
            z = rk4(z, um)
        points.append(point(z, um))
        hold = ca.Function("hold", [xm, um], [z, ca.horzcat(*points), ca.horzcat(*states), tau(xm, um)]).map(n)
        self.keep = [
            i
            for i, name in enumerate(CONSTRAINTS)
            if not (mode != "ankle" and name.startswith("hip-hold")) and not (mode == "ankle" and "range-hip" in name)
        ]
        X, U, P = ca.MX.sym("X", 4, n + 1), ca.MX.sym("U", 2, n), ca.MX.sym("P")
        v, weight, smooth = ca.MX.sym("v", 4), ca.MX.sym("weight"), ca.MX.sym("smooth")
        nxt, path, fine, torques = hold(X[:, :n], U)
        path_kept = ca.vertcat(*[path[i, :] for i in self.keep])
        scaled = U / np.asarray(s.torque_limit)[:, None]
        # A smooth regulariser makes the feasible solution unique; -weight P maximises the push.
        cost = smooth * (s.dt * ca.sumsqr(scaled) + 10.0 * ca.sumsqr(scaled[:, 1:] - scaled[:, :-1])) - weight * P
        # With the hip locked, q2 = dq2 = 0 are bounds as well as dynamics (CasADi then warns that the
        # NLP is "overconstrained"; IPOPT removes the fixed variables).  Leaving those rows out was
        # tried: IPOPT then no longer detected an infeasible push (104 iterations -> 300, the limit).
        g = ca.veccat(X[:, 0] - P * v, nxt - X[:, 1:], path_kept)
        self.n_eq = 4 * (n + 1)
        self.n_path = int(path_kept.numel())
        opts: dict[str, Any] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": MAXIMIZE_ITER_FACTOR * s.max_iter,  # a fixed push: s.max_iter, by the watch
            "ipopt.tol": s.tol,
            "ipopt.constr_viol_tol": 1e-9,
        }
        self.watch = _watch(ca, 4 * (n + 1) + 2 * n + 1, self.n_eq + self.n_path)
        opts["iteration_callback"] = self.watch
        nlp = {"x": ca.veccat(X, U, P), "p": ca.vertcat(v, weight, smooth), "f": cost, "g": g}
        self.solver = ipopt_solver(ca, "recovery", nlp, opts, compiled=s.jit)
        self.evaluate = ca.Function("evaluate", [X, U], [path, torques, fine])
        self.lbg = np.zeros(self.n_eq + self.n_path)
        self.ubg = np.concatenate([np.zeros(self.n_eq), np.full(self.n_path, np.inf)])

    def _bounds(self, impulse: tuple[float, float]) -> tuple[FloatArray, FloatArray]:
        s, n = self.settings, self.settings.steps
        div = s.criteria.divergence_limit
        # The joint ranges are path constraints; the bounds keep the nodes within the divergence limit.
        xl = np.tile([[-div], [-div], [-s.velocity_limit[0]], [-s.velocity_limit[1]]], (1, n + 1))
        xu = -xl
        if self.mode == "ankle":
            xl[[1, 3]] = xu[[1, 3]] = 0.0
        # The push starts the motion at t = 0 (X_0 = P v, a constraint) and must end it at rest.
        xl[:, 0], xu[:, 0] = -np.inf, np.inf
        xl[:, -1] = xu[:, -1] = 0.0
        lim = np.asarray(s.torque_limit, dtype=np.float64)
        ul, uu = np.tile(-lim[:, None], (1, n)), np.tile(lim[:, None], (1, n))
        unused = {"ankle": 1, "hip": 0}.get(self.mode)
        if unused is not None:
            ul[unused] = uu[unused] = 0.0
        lbx = np.concatenate([xl.ravel("F"), ul.ravel("F"), [impulse[0]]])
        ubx = np.concatenate([xu.ravel("F"), uu.ravel("F"), [impulse[1]]])
        return lbx, ubx

    def solve(
        self,
        impulse: float,
        velocity: FloatArray,
        warm: dict[str, Any] | None = None,
        *,
        stop_infeasible: bool = False,
    ) -> OcpSolution:
        """Recover from the push ``impulse`` (N·s, >= 0) whose unit velocity jump is ``velocity`` (4,).

        With ``stop_infeasible`` the solve ends, unsuccessful (status
        ``Stopped_Locally_Infeasible``), as soon as its iterates show the push
        locally infeasible (constraint multipliers diverging while the violation
        stays, see :func:`_watch`) rather than at IPOPT's iteration limit: for a
        search that needs only "feasible or not".

        Parameters
        ----------
        impulse : float
            The push's magnitude, N·s (>= 0), fixed in the NLP.
        velocity : ndarray, shape (4,)
            The state jump of a unit (1 N·s) push,
            :func:`~biped_balance.studies.bound.recovery_model.unit_push_velocity`, rad/s per N·s.
        warm : dict, optional
            The ``warm`` of an earlier :class:`OcpSolution` (``x``, and ``lam_x``, ``lam_g`` of
            the same problem); None: a cold start from a decaying guess.
        stop_infeasible : bool, keyword-only
            End the solve as soon as its iterates show the push locally infeasible.

        Returns
        -------
        OcpSolution
            The solve, successful or not (``success`` says which).
        """
        limit = self.settings.max_iter
        return self._run((impulse, impulse), velocity, (0.0, 1.0), warm, impulse, stop_infeasible, limit)

    def maximize(
        self,
        velocity: FloatArray,
        *,
        upper: float,
        guess: float = 0.1,
        warm: dict[str, Any] | None = None,
        smooth: float = 1e-4,
    ) -> OcpSolution:
        """The largest impulse in ``[0, upper]`` N·s from which the problem has a solution (locally).

        IPOPT may take :data:`MAXIMIZE_ITER_FACTOR` times ``settings.max_iter``
        iterations (the climb from the warm start's push is long).  A cold start
        begins at ``guess`` N·s (a small push is easy to recover from).  The
        regulariser is scaled by ``smooth`` so that it hardly moves the maximum
        (at the optimum the two balance).

        Parameters
        ----------
        velocity : ndarray, shape (4,)
            The state jump of a unit (1 N·s) push,
            :func:`~biped_balance.studies.bound.recovery_model.unit_push_velocity`, rad/s per N·s.
        upper : float, keyword-only
            Largest impulse the NLP may reach, N·s.
        guess : float, keyword-only
            Impulse of a cold start, N·s.
        warm : dict, optional, keyword-only
            The ``warm`` of an earlier :class:`OcpSolution`; None: a cold start at ``guess``.
        smooth : float, keyword-only
            Weight of the torque regulariser against the impulse (small: it hardly moves the maximum).

        Returns
        -------
        OcpSolution
            The solve; its ``impulse`` is the maximised push, N·s, if ``success``.
        """
        return self._run((0.0, upper), velocity, (1.0, smooth), warm, guess)

    def _run(
        self,
        impulse: tuple[float, float],
        velocity: FloatArray,
        weights: tuple[float, float],
        warm: dict[str, Any] | None,
        start: float,
        stop_infeasible: bool = False,
        limit: int | None = None,
    ) -> OcpSolution:
        s, n = self.settings, self.settings.steps
        lbx, ubx = self._bounds(impulse)
        v = np.asarray(velocity, dtype=np.float64)
        if warm is None or len(warm["x"]) != len(lbx):
            t = np.arange(n + 1) * s.dt
            guess_x = start * v[:, None] * np.exp(-t / 0.3)[None, :]
            guess = np.concatenate([guess_x.ravel("F"), np.zeros(2 * n), [start]])
            args: dict[str, Any] = {"x0": np.clip(guess, lbx, ubx)}
        else:
            args = {"x0": np.clip(warm["x"], lbx, ubx)}
            if "lam_g" in warm and len(warm["lam_g"]) == len(self.lbg):  # duals only from the same problem
                args |= {"lam_x0": warm["lam_x"], "lam_g0": warm["lam_g"]}
        self.watch.bounds, self.watch.log, self.watch.stopped = (lbx, ubx, self.lbg, self.ubg), [], False
        self.watch.stop, self.watch.limit, self.watch.limited = stop_infeasible, limit, False
        sol = _interruptible(self.solver, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg, p=np.append(v, weights), **args)
        stats = self.solver.stats()
        w, g = np.asarray(sol["x"]).ravel(), np.asarray(sol["g"]).ravel()
        violation = max(
            float(np.max(np.maximum(self.lbg - g, 0.0))),
            float(np.max(np.maximum(g - self.ubg, 0.0))),
            float(np.max(np.maximum(lbx - w, 0.0))),
            float(np.max(np.maximum(w - ubx, 0.0))),
        )
        X = w[: 4 * (n + 1)].reshape(n + 1, 4)
        U = w[4 * (n + 1) : 4 * (n + 1) + 2 * n].reshape(n, 2)
        path, tau, fine = (np.asarray(a) for a in self.evaluate(X.T, U.T))
        shape = (len(CONSTRAINTS), n, s.substeps + 1)
        # map() puts hold k's constraint points in columns k (substeps + 1) ... (k + 1) (substeps + 1) - 1
        path = path.reshape(shape).transpose(1, 2, 0)
        lam = np.zeros(shape)
        lam_path = np.abs(np.asarray(sol["lam_g"]).ravel()[self.n_eq :])  # column-major: families vary fastest
        lam[self.keep] = lam_path.reshape(-1, len(self.keep)).T.reshape(len(self.keep), n, -1)
        return OcpSolution(
            mode=self.mode,
            success=bool(stats["success"]) and violation <= 1e-6,
            status=(
                "Stopped_Locally_Infeasible"
                if self.watch.stopped
                else "Maximum_Iterations_Exceeded"
                if self.watch.limited
                else str(stats["return_status"])
            ),
            impulse=float(w[-1]),
            t=np.arange(n + 1, dtype=np.float64) * s.dt,
            x=X,
            u=tau.T,
            control=U,
            t_fine=np.arange(n * s.substeps + 1, dtype=np.float64) * (s.dt / s.substeps),
            x_fine=np.vstack([fine.T, X[-1:]]),
            path=path,
            multipliers=lam.transpose(1, 2, 0),
            violation=violation,
            iterations=int(stats["iter_count"]),
            warm={"x": w, "lam_x": np.asarray(sol["lam_x"]).ravel(), "lam_g": np.asarray(sol["lam_g"]).ravel()},
        )

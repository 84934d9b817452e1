"""The largest recoverable push under a robot's limits, by trajectory optimisation.

The optimisation is :mod:`biped_balance.studies.bound.ocp`.

For one mode, direction and height the search is:

1. **maximise** the impulse ``P`` over every torque history that brings the
   robot to rest upright under the limits (one NLP with ``P`` free): ``P*``,
   and the constraints whose multipliers are non-zero there (``active``); when
   IPOPT does not converge, once more with a 10 times heavier regulariser
   (which lowers ``P*`` by about 0.1 %), then from a cold start.  The NLP is
   not convex: from each of several starts (``starts``) the maximisation may
   end at another local optimum, and the largest converged ``P*`` whose
   trajectory re-simulates is kept, else the largest (NAO's ankle+hip bound
   backward: 1.5038 N·s from the ankle optimum, 1.5158 from a cold start);
2. **bracket and bisect** on ``P`` with ``P`` fixed: ``P`` counts as
   recoverable when IPOPT finds a feasible trajectory *and* that trajectory,
   re-simulated open loop on the toolkit's own simulator
   (:func:`biped_balance.sim.simulate.simulate_torque`, RK4 at ``resim_dt``,
   the toolkit's failure events), survives and follows it
   (:attr:`~biped_balance.studies.bound.resimulation.Margins.tracks`).  ``P*`` is the lower end if its
   own trajectory survives (else the search steps down from it);
   ``P* (1 + bracket)`` must then fail (else the search steps up, the step
   doubling, and bisects the bracket it finds to ``tol``).  Each solve is
   warm-started from the last recoverable one.

The bound is the largest recoverable ``P`` found; the bracket's upper end is
the smallest ``P`` for which no recovering trajectory was found.  IPOPT is a
local solver, so the upper end is a local statement (the maximisation and the
bisection agreeing is the check); the lower end is certified by the
re-simulation.

The NLP integrates with RK4 at ``ocp.dt / ocp.substeps``; with ``resim_dt``
that step the optimiser's discrete dynamics are the simulator's, so the
re-simulation reproduces the optimum to rounding.  This matters: with the hip
free (modes ``hip`` and ``ankle+hip``) the plant is open-loop unstable and the
friction's ``tanh`` has a pole near -200 rad/s at rest, so an optimiser on a
coarser or different integrator (RK4 at 5 ms, Radau collocation at 10 ms,
both tried) gives a torque history that the 1 ms simulator does not follow
(about 1e-2 rad off within 0.1 s, then a fall).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from biped_balance.model.dynamics import FloatArray
from biped_balance.model.foot import Foot
from biped_balance.model.linearize import linearize
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.sim.result import Trajectory
from biped_balance.studies.bound.ocp import OcpSolution, RecoveryProblem
from biped_balance.studies.bound.recovery_model import CONSTRAINTS, OcpSettings, unit_push_velocity
from biped_balance.studies.bound.resimulation import Margins, half_step_deviation, resimulate

__all__ = [
    "DIRECTIONS",
    "ActiveConstraint",
    "BoundRecord",
    "BoundSettings",
    "active_constraints",
    "bound_search",
    "rigid_body_capture_limit",
    "rigid_body_cop_limit",
    "search_upper",
]

DIRECTIONS: tuple[str, ...] = ("forward", "backward")

_BOUND_NAMES = ("divergence-ankle", "divergence-hip", "velocity-ankle", "velocity-hip")
_TORQUE_NAMES = ("torque-ankle", "torque-hip")


@dataclass(frozen=True)
class BoundSettings:
    """How a bound is searched.

    Attributes
    ----------
    ocp : OcpSettings
        Limits and discretisation of the recovery problem.
    resim_dt : float
        RK4 step of the open-loop re-simulation, s (a divisor of ``ocp.dt``);
        NaN (the default) takes the optimiser's own step ``ocp.dt / ocp.substeps``.
    bracket : float
        Relative half-width of the first bracket around the maximised impulse.
    tol : float
        Bisection stops when the bracket is narrower than ``tol`` times the bound.
    upper : float
        Largest impulse searched, N·s.
    start : float
        Impulse of the first, fixed-push solve that starts a cold search, N·s.
    """

    ocp: OcpSettings = field(default_factory=OcpSettings)
    resim_dt: float = math.nan
    bracket: float = 0.005
    tol: float = 0.011
    upper: float = 10.0
    start: float = 0.1

    def __post_init__(self) -> None:
        if math.isnan(self.resim_dt):
            object.__setattr__(self, "resim_dt", self.ocp.dt / self.ocp.substeps)
        ratio = self.ocp.dt / self.resim_dt if self.resim_dt > 0 else math.nan
        if not (math.isfinite(ratio) and ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
            raise ParameterError(f"resim_dt must divide the OCP interval {self.ocp.dt} s (got {self.resim_dt})")
        if not 0 < self.bracket < 0.5:
            raise ParameterError(f"bracket must be within (0, 0.5) (got {self.bracket})")
        if not 0 < self.tol < 1:
            raise ParameterError(f"tol must be within (0, 1) (got {self.tol})")
        if not (math.isfinite(self.upper) and self.upper > 0):
            raise ParameterError(f"upper must be finite and > 0 N·s (got {self.upper})")


@dataclass(frozen=True)
class ActiveConstraint:
    """A constraint that holds the bound: non-zero multiplier at the maximised impulse.

    Attributes
    ----------
    name : str
        A :data:`~biped_balance.studies.bound.recovery_model.CONSTRAINTS` family, or a bound
        (``torque-ankle``, ``velocity-hip``, ``range-ankle``, ...).
    start, end : float
        First and last time it is active, s.
    """

    name: str
    start: float
    end: float


@dataclass(frozen=True, eq=False)
class BoundRecord:
    """The bound of one mode, direction and height.

    Attributes
    ----------
    mode : str
    direction : {"forward", "backward"}
    height : float
        Push height above the ankle, m.
    impulse : float
        The bound: the largest impulse shown recoverable, N·s.
    bracket : tuple of 2 floats
        (recoverable, no recovery found), N·s.
    optimum : float
        The maximised impulse ``P*`` the bracket started from, N·s: the largest of ``optima``
        whose trajectory re-simulates, else the largest.
    optima : tuple of (str, float)
        ``P*`` from each of the search's starts, by the start's name, in their order,
        N·s (nan where the maximisation did not converge): apart, they are local
        optima of the NLP.
    active : tuple of ActiveConstraint
        What holds the bound, at ``P*``.
    margins : biped_balance.studies.bound.resimulation.Margins
        Re-simulation of the trajectory at ``impulse``.
    half_step : float
        Largest |x| difference (rad, rad/s) between the optimum and its open-loop
        re-simulation at ``resim_dt / 2``, up to that one's first event: the
        sensitivity of the open-loop motion to the integration step (it grows
        with the plant's unstable modes; a large value says that the torque
        history, not the bound, depends on the discretisation).
    solves : int
        NLP solves used.
    solution : OcpSolution
        The optimal trajectory at ``impulse``.
    simulation : Trajectory
        Its open-loop re-simulation.
    """

    mode: str
    direction: str
    height: float
    impulse: float
    bracket: tuple[float, float]
    optimum: float
    optima: tuple[tuple[str, float], ...]
    active: tuple[ActiveConstraint, ...]
    margins: Margins
    half_step: float
    solves: int
    solution: OcpSolution
    simulation: Trajectory

    @property
    def verified(self) -> bool:
        """The open-loop re-simulation survives and follows the optimiser.

        See :class:`~biped_balance.studies.bound.resimulation.Margins`.
        """
        return self.margins.survived and self.margins.tracks

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready record (the fields of bound.json)."""
        return {
            "mode": self.mode,
            "direction": self.direction,
            "height": self.height,
            "impulse": self.impulse,
            "bracket": list(self.bracket),
            "active": [a.__dict__ for a in self.active],
            "optimum": self.optimum,
            "optima": dict(self.optima),
            "margins": self.margins.__dict__,
            "verified": self.verified,
            "half_step_deviation": self.half_step,
            "solves": self.solves,
            # The optimal motion, so that the bound can be replayed without the optimiser (resimulation.replay).
            "control": self.solution.control.tolist(),
            "x": self.solution.x.tolist(),
        }


def active_constraints(solution: OcpSolution, *, threshold: float = 1e-4) -> tuple[ActiveConstraint, ...]:
    """Constraints with a multiplier above ``threshold`` times the largest, with when they are active.

    Path constraints from their multipliers; torque, velocity and joint-range
    bounds from the bound multipliers (the initial and terminal nodes excluded).

    Parameters
    ----------
    solution : OcpSolution
        A solve of the recovery problem (its ``multipliers`` and ``warm["lam_x"]`` are read).
    threshold : float, keyword-only
        Fraction of the largest multiplier above which a constraint counts as active.

    Returns
    -------
    tuple of ActiveConstraint
        The active constraints and bounds, sorted by the time they first are; empty when
        every multiplier is 0.
    """
    n = solution.control.shape[0]
    lam_x = np.abs(solution.warm["lam_x"])
    lx = lam_x[: 4 * (n + 1)].reshape(n + 1, 4)
    lx[0] = lx[-1] = 0.0  # X_0 is the push, X_N the rest condition
    if solution.mode == "ankle":
        lx[:, [1, 3]] = 0.0  # the lock, not a limit
    lu = lam_x[4 * (n + 1) : 4 * (n + 1) + 2 * n].reshape(n, 2)
    path = solution.multipliers.max(axis=1)  # (n, families)
    scale = max(float(path.max(initial=0.0)), float(lx.max(initial=0.0)), float(lu.max(initial=0.0)))
    if scale == 0:
        return ()
    t = solution.t
    found = []
    columns: list[tuple[str, FloatArray, FloatArray]] = [
        (name, path[:, i], t[:-1]) for i, name in enumerate(CONSTRAINTS)
    ]
    # A divergence bound on q is column 0/1 of X, a velocity bound column 2/3.
    columns += [(name, lx[:, i], t) for i, name in enumerate(_BOUND_NAMES)]
    columns += [(name, lu[:, i], t[:-1]) for i, name in enumerate(_TORQUE_NAMES)]
    for name, lam, times in columns:
        on = np.flatnonzero(lam > threshold * scale)
        if on.size:
            found.append(ActiveConstraint(name=name, start=float(times[on[0]]), end=float(times[on[-1]])))
    return tuple(sorted(found, key=lambda a: a.start))


class _Search:
    """One bound search's solves: the last verified push and the number of NLP solves (see the module docstring)."""

    def __init__(
        self, problem: RecoveryProblem, params: TwoLinkParams, velocity: FloatArray, settings: BoundSettings
    ) -> None:
        self.problem, self.params, self.v, self.settings = problem, params, velocity, settings
        self.best: tuple[float, OcpSolution, Trajectory, Margins] | None = None
        self.solves = 0

    def maximize(self, warm: dict[str, Any] | None) -> OcpSolution:
        """``P*``, warm-started from a small push's solution (solved here when ``warm`` is None)."""
        problem, v, upper = self.problem, self.v, self.settings.upper
        if warm is None:
            # A small push is recovered from a decaying guess; its solution (duals included) starts the maximisation.
            warm, self.solves = problem.solve(self.settings.start, v).warm, self.solves + 1
        # The regulariser's weight is raised once when the maximisation does not converge (it then
        # moves P* by about 0.1 %, e.g. ankle+hip backward), and a cold start is the last resort.
        opt, self.solves = problem.maximize(v, upper=upper, warm=warm), self.solves + 1
        if not opt.success:
            opt, self.solves = problem.maximize(v, upper=upper, warm=warm, smooth=1e-3), self.solves + 1
        if not opt.success:
            opt, self.solves = problem.maximize(v, upper=upper), self.solves + 1
        return opt

    def verified(self, impulse: float, sol: OcpSolution) -> bool:
        """Whether ``sol`` recovers ``impulse`` on the simulator too; if so it becomes the best."""
        if sol.success:
            traj, margins = resimulate(
                self.params, self.problem.mode, sol, self.settings.ocp, dt=self.settings.resim_dt
            )
            if margins.survived and margins.tracks:
                self.best = (impulse, sol, traj, margins)
                return True
        return False

    def check(self, impulse: float, start: dict[str, Any] | None) -> bool:
        """Solve the fixed push ``impulse`` from ``start`` and verify it.

        Above the best verified push (stepping up, bisecting) the solve stops once
        IPOPT's iterates show the push locally infeasible
        (:meth:`~biped_balance.studies.bound.ocp.RecoveryProblem.solve`'s ``stop_infeasible``)
        rather than at the iteration limit: a wrong stop there could only end the
        search early (a lower bracket), and the bound stays one that the
        re-simulation verified.
        """
        self.solves += 1
        above = self.best is not None and impulse > self.best[0]
        return self.verified(impulse, self.problem.solve(impulse, self.v, start, stop_infeasible=above))

    def bracket(self, opt: OcpSolution) -> tuple[float, float]:
        """(recoverable, no recovery found) around ``P*``, bisected to ``tol``."""
        s = self.settings
        # A maximisation that ran out of iterations still ends near the limit: start there.
        guess = opt.impulse if opt.impulse > 1e-3 else 0.5 * s.upper
        lo, hi, step = 0.0, s.upper, s.bracket
        # P* itself counts when its own trajectory survives the re-simulation (already replayed when
        # bound_search ranked the starts: then it is the best); else step down from just below it
        # until an impulse is recoverable (the step doubles each time).
        if (self.best is not None and self.best[1] is opt and self.best[0] == guess) or self.verified(guess, opt):
            lo = guess
        else:
            down = guess * (1 - step)
            while down > 1e-3 * guess:
                if self.check(down, self.best[1].warm if self.best else opt.warm):
                    lo = down
                    break
                hi, step = down, 2 * step
                down = guess * (1 - step) if step < 0.5 else 0.5 * down
        # Just above: not recoverable confirms P* (a local optimum otherwise: step up until one fails).
        step = s.bracket
        up = lo * (1 + step)
        while self.best is not None and hi == s.upper and up < s.upper:
            if not self.check(up, self.best[1].warm):
                hi = up
                break
            lo, step = up, 2 * step
            up = lo * (1 + step)
        while self.best is not None and hi - lo > s.tol * lo:
            mid = 0.5 * (lo + hi)
            if self.check(mid, self.best[1].warm):
                lo = mid
            else:
                hi = mid
        return lo, hi


def bound_search(
    problem: RecoveryProblem,
    params: TwoLinkParams,
    *,
    direction: str,
    height: float,
    settings: BoundSettings,
    starts: Mapping[str, dict[str, Any] | None] = MappingProxyType({"cold": None}),
) -> BoundRecord:
    """The bound of ``problem``'s mode for a push ``direction`` at ``height`` m (see module docstring).

    Parameters
    ----------
    problem : RecoveryProblem
        The NLP of ``params``, the mode and ``settings.ocp``, built once for every search.
    params : TwoLinkParams
        Model constants (those ``problem`` was built with).
    direction : {"forward", "backward"}, keyword-only
        The push's direction.
    height : float, keyword-only
        Push height above the ankle, m, within ``(0, l1 + l2]``.
    settings : BoundSettings, keyword-only
        The search's settings (bracket, tolerance, upper limit, re-simulation step).
    starts : mapping of str to (dict or None), keyword-only
        Where the maximisation starts, by name, one solve each (at least one): the
        ``warm`` of an earlier :class:`~biped_balance.studies.bound.ocp.OcpSolution`
        (another height or mode), or None for a cold start (a small push's solution).
        The search brackets the largest converged ``P*`` whose trajectory re-simulates (else
        the largest).  Default: ``{"cold": None}``.

    Returns
    -------
    BoundRecord
        The bound, its bracket, what holds it, and its trajectory and re-simulation.

    Raises
    ------
    ParameterError
        A direction or height out of range, or no recoverable push found at all.
    """
    if direction not in DIRECTIONS:
        raise ParameterError(f"direction must be one of {', '.join(DIRECTIONS)} (got {direction!r})")
    if not (math.isfinite(height) and 0 < height <= params.l1 + params.l2):
        raise ParameterError(f"push height must be within (0, l1 + l2 = {params.l1 + params.l2:g}] m (got {height})")
    mode = problem.mode
    v = (1.0 if direction == "forward" else -1.0) * unit_push_velocity(params, mode, height)
    if not starts:
        raise ParameterError("give at least one start for the maximisation")
    search = _Search(problem, params, v, settings)
    solves = {name: search.maximize(warm) for name, warm in starts.items()}
    # The largest converged P* whose own trajectory re-simulates, else the largest converged one (a
    # non-converged one ranks below every converged one): where the largest does not re-simulate, a
    # lower optimum that does starts the bracket above what stepping down from the largest may reach.
    ranked = sorted(solves.values(), key=lambda o: (o.success, o.impulse), reverse=True)
    opt = next((o for o in ranked if o.success and search.verified(o.impulse, o)), ranked[0])
    lo, hi = search.bracket(opt)
    if search.best is None:
        raise ParameterError(f"no recoverable push found for mode {mode} {direction} at {height:g} m")
    impulse, sol, traj, margins = search.best
    return BoundRecord(
        mode=mode,
        direction=direction,
        height=float(height),
        impulse=float(impulse),
        bracket=(float(lo), float(hi)),
        optimum=float(opt.impulse) if opt.success else math.nan,
        optima=tuple((name, float(o.impulse) if o.success else math.nan) for name, o in solves.items()),
        # A fixed push's multipliers price the regulariser, not the bound: none without a converged P*.
        active=active_constraints(opt) if opt.success else (),
        margins=margins,
        half_step=half_step_deviation(params, mode, sol, settings.ocp, dt=settings.resim_dt),
        solves=search.solves,
        solution=sol,
        simulation=traj,
    )


def search_upper(params: TwoLinkParams) -> float:
    """A search limit for the bound, N·s: twice the robot's natural impulse ``m sqrt(g h)``, 10 N·s at least.

    ``m = m1 + m2`` and ``h`` the CoM height above the ankle (NAO: 7.5 N·s, so 15.1 N·s).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    float
        The search's largest impulse, N·s.
    """
    return max(10.0, 2.0 * params.total_mass * math.sqrt(params.g * params.com_height))


def _rigid_body(params: TwoLinkParams) -> tuple[float, float, float]:
    """(mass, CoM distance from the ankle, inertia about the ankle) of the body with the hip locked upright."""
    return params.total_mass, params.com_height, float(linearize(params).M[0, 0])


def rigid_body_capture_limit(params: TwoLinkParams, foot: Foot, *, height: float) -> tuple[float, float]:
    """Linear capture-point limit (forward, backward) of the rigid body pushed at ``height``, N·s.

    The body (hip locked) is an inverted pendulum about the ankle,
    ``I θ̈ = M g c θ + τ``, of frequency ``ω = sqrt(M g c / I)``; the static CoP
    (vertical force ``(M + m_f) g``, :func:`~biped_balance.model.contact.cop_ankle_bounds`)
    bounds ``τ``; its divergent component ``θ + θ̇ / ω`` must stay within
    ``τ_max / (M g c)``, so ``θ̇_0 <= ω τ_max / (M g c)`` and ``P = I θ̇_0 / height``.
    Joint friction is ignored.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants (the body's mass, CoM height and inertia with the hip locked upright).
    foot : Foot
        The support: its toe (forward) and heel (backward) distances from the ankle, m.
    height : float, keyword-only
        Push height above the ankle, m.

    Returns
    -------
    forward, backward : float
        The push limits, N·s (magnitudes).
    """
    from biped_balance.model.contact import cop_ankle_bounds

    mass, c, inertia = _rigid_body(params)
    omega = math.sqrt(mass * params.g * c / inertia)
    lo, hi = cop_ankle_bounds(params, foot, margin=0.0)
    per = inertia * omega / (mass * params.g * c * height)
    return per * -lo, per * hi


def rigid_body_cop_limit(params: TwoLinkParams, foot: Foot, *, height: float) -> tuple[float, float]:
    """Exact nonlinear CoP-limited push limit (forward, backward) of the rigid body, N·s.

    The body (hip locked; mass ``M``, CoM at ``c`` from the ankle, inertia
    ``I`` about it) on a foot with the sole at the ankle's height and no mass,
    frictionless joints, unlimited torque and friction.  The CoP is
    ``-τ / F_z`` with ``F_z = M (g + z̈_c)``; braking with the CoP at the toe
    ``b`` gives ``(I - a sin θ) θ̈ = M g (c sin θ - b) + a cos θ θ̇²``,
    ``a = b M c``, which is linear in ``v = θ̇²`` as a function of ``θ``:
    ``d/dθ [v (I - a sin θ)²] = 2 M g (c sin θ - b)(I - a sin θ)``.  The
    largest ``θ̇_0`` ends at rest at ``θ_e = asin(b / c)``:

    ``θ̇_0² = (2 M g / I²) [b I θ_e - (a b + c I)(1 - cos θ_e) + a c (θ_e / 2 - sin 2θ_e / 4)]``

    and ``P = I θ̇_0 / height``; backward the same with the heel for ``b``.
    The foot's ``sole_height`` and ``mass`` are ignored (the formula's assumptions).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants (the body's mass, CoM height and inertia with the hip locked upright).
    foot : Foot
        The support: its toe (forward) and heel (backward) distances from the ankle, m.
    height : float, keyword-only
        Push height above the ankle, m.

    Returns
    -------
    forward, backward : float
        The push limits, N·s (magnitudes).

    Raises
    ------
    ParameterError
        The toe or heel is not shorter than the CoM height.
    """
    mass, c, inertia = _rigid_body(params)
    out = []
    for b in (foot.toe, foot.heel):
        if b >= c:
            raise ParameterError(f"the foot ({b} m) must be shorter than the CoM height ({c:.4g} m)")
        a, th = b * mass * c, math.asin(b / c)
        integral = (
            b * inertia * th - (a * b + c * inertia) * (1 - math.cos(th)) + a * c * (th / 2 - math.sin(2 * th) / 4)
        )
        out.append(math.sqrt(2 * mass * params.g * integral) / height)
    return out[0], out[1]

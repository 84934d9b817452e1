"""The coupled bound's model: its settings, the per-foot coupling and the strict re-simulation checks.

Plain arithmetic on numbers or CasADi symbols (no CasADi needed to import it):
:mod:`biped_balance.studies.bound.coupled` builds the NLP from :func:`point_terms` and
certifies its optimum with :func:`resimulate`.  The derivation is in that module's docstring.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from biped_balance.control.frontal import torque_limits
from biped_balance.model.contact import foot_wrench_terms, ground_reaction
from biped_balance.model.dynamics import FloatArray, forward_dynamics, friction, smooth_sign
from biped_balance.model.frontal import dynamics as frontal_dynamics
from biped_balance.model.frontal import reaction_terms, reactions, theta_range
from biped_balance.model.frontal_params import FrontalParams
from biped_balance.model.nao import JOINT_TORQUE
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.studies.bound.recovery_model import OcpSettings, mode_dynamics

__all__ = ["CHECKS", "CoupledSettings", "foot_terms", "point_terms", "resimulate", "torque_bounds"]

CHECKS: tuple[str, ...] = (
    "load",
    "sagittal-cop",
    "lateral-cop",
    "friction",
    "sagittal-range",
    "frontal-range",
    "velocity",
    "torque",
    "final-state",
)
"""The re-simulation's strict checks, in the order :attr:`CoupledBound.resimulated_failure` names them."""


@dataclass(frozen=True)
class CoupledSettings:
    """Limits, discretisation and solver settings of the coupled bound.

    Attributes
    ----------
    sagittal : OcpSettings
        The sagittal limits, failure criteria (foot, friction, ranges), margins and the
        discretisation (``horizon``, ``dt``, ``substeps``, ``tol``), as the sagittal bound has them.
    motor_limit : float or None
        One AnklePitch motor's ``|tau|`` bound, N·m (NAO's continuous limit, half the lumped
        ankle limit); None: each motor up to the lumped limit (a free split).
    margin : float
        Relative tightening of the frontal constraints (lateral CoP, roll range and velocity), as
        :class:`~biped_balance.studies.bound.lateral.LateralBoundSettings`.
    max_iter : int
        IPOPT iterations of each solve.
    backoffs : tuple of float
        Where the maximisation does not converge to a point that re-simulates, the pushes
        ``(1 - b)`` times its optimum tried in turn by fixed-push solves, each ``b`` in (0, 0.5),
        increasing; the first that converges and re-simulates is the bound.
    final_tolerance : float
        The re-simulation's "at rest" test: the largest ``|state|`` at the horizon, rad and rad/s, in
        (0, 0.1] (default 0.01, the sagittal bound's test).  The replay integrates exactly as the NLP
        does, but over the 2 s horizon the unstable pendulum amplifies the NLP's ~1e-10 constraint
        residuals by about ``e^(2 s / 0.15 s)``: a 1e-6 test refused a converged optimum at 67.5 deg
        (docs/polar.md).
    """

    sagittal: OcpSettings = field(default_factory=OcpSettings)
    motor_limit: float | None = JOINT_TORQUE
    margin: float = 1e-4
    max_iter: int = 3000
    backoffs: tuple[float, ...] = (1e-3, 3e-3, 1e-2, 3e-2)
    final_tolerance: float = 1e-2

    def __post_init__(self) -> None:
        stance = self.sagittal.criteria.stance.kind
        if stance != "double":  # each foot's CoP is measured from its own ankle
            raise ParameterError(f"sagittal.criteria.stance must be double: both soles side by side (got {stance})")
        for name in ("motor_limit", "max_iter"):
            if isinstance(getattr(self, name), bool):
                raise ParameterError(f"{name} must be a number, not {getattr(self, name)!r}")
        if self.motor_limit is not None and not (math.isfinite(self.motor_limit) and self.motor_limit > 0):
            raise ParameterError(f"motor_limit must be None or finite and > 0 N·m (got {self.motor_limit!r})")
        if not 0 <= self.margin < 0.5:  # also nan
            raise ParameterError(f"margin must be in [0, 0.5) (got {self.margin!r})")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ParameterError(f"max_iter must be an integer >= 1 (got {self.max_iter!r})")
        b = self.backoffs
        if not (
            isinstance(b, tuple)
            and all(isinstance(v, float) and 0 < v < 0.5 for v in b)
            and all(x < y for x, y in itertools.pairwise(b))
        ):
            raise ParameterError(f"backoffs must be a tuple of increasing floats in (0, 0.5) (got {b!r})")
        tol = self.final_tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0 < tol <= 0.1:  # also nan
            raise ParameterError(f"final_tolerance must be in (0, 0.1] rad, rad/s (got {self.final_tolerance!r})")

    @property
    def pitch_limit(self) -> float:
        """Bound on each pitch motor's ``|tau|``, N·m: ``motor_limit``, at most the lumped ankle limit."""
        lumped = self.sagittal.torque_limit[0]
        return lumped if self.motor_limit is None else min(self.motor_limit, lumped)


def foot_terms(
    fx: Any,
    fz: Any,
    frontal: tuple[Any, Any, Any, Any],
    pitch_net: tuple[Any, Any],
    foot: tuple[float, float, float, float],
) -> tuple[Any, Any, Any, Any, Any, Any, Any, Any]:
    """Each foot's load, horizontal forces and sagittal CoP moment, elementwise, in plain arithmetic.

    The frontal model's split of the sagittal model's total (see the module docstring): numbers,
    arrays or CasADi symbols.

    Parameters
    ----------
    fx : float, ndarray or symbol
        The sagittal model's total horizontal ground force, N.
    fz : float, ndarray or symbol
        The sagittal model's total vertical ground force, N (> 0).
    frontal : tuple of 4
        The frontal model's ``(fy_left, fy_right, fz_left, fz_right)``, N
        (:func:`~biped_balance.model.frontal.reaction_terms`).
    pitch_net : tuple of 2
        Each AnklePitch motor's torque less its share of the joint's friction and rotor inertia, N·m.
    foot : tuple of 4 floats
        ``(sole_height, mass of both feet, their CoM ahead of the ankle, g)``, m, kg, m, m/s².

    Returns
    -------
    load_left, load_right : same type as ``fz``
        Each foot's vertical ground force ``F_i``, N.
    fx_left, fx_right : same type as ``fz``
        Each foot's forward ground force, N.
    fy_left, fy_right : same type as ``fz``
        Each foot's sideways ground force, N.
    moment_left, moment_right : same type as ``fz``
        ``x_i F_i``, N·m: each foot's sagittal CoP (m ahead of its ankle) times its load.
    """
    fy_l, fy_r, fz_l, fz_r = frontal
    h, foot_mass, foot_x, g = foot
    scale = fz / (fz_l + fz_r)
    load_l, load_r = scale * fz_l, scale * fz_r
    fx_l, fx_r = fx * load_l / fz, fx * load_r / fz
    weight = 0.5 * foot_mass * g * foot_x
    moment_l = -h * fx_l + weight - pitch_net[0]
    moment_r = -h * fx_r + weight - pitch_net[1]
    return load_l, load_r, fx_l, fx_r, scale * fy_l, scale * fy_r, moment_l, moment_r


def torque_bounds(frontal: FrontalParams, settings: CoupledSettings) -> FloatArray:
    """Each torque's ``|tau|`` bound, N·m, in :class:`~biped_balance.studies.bound.coupled.CoupledBound`'s order.

    Parameters
    ----------
    frontal : FrontalParams
        The frontal model (its roll-joint limits).
    settings : CoupledSettings
        The pitch motors' and the hip's limits.

    Returns
    -------
    ndarray, shape (7,)
        ``[pitch, pitch, hip, roll ankle, roll ankle, roll hip, roll hip]`` bounds, N·m (the two
        pitch torques' sum has the lumped ankle limit besides).
    """
    return np.concatenate([[settings.pitch_limit] * 2, [settings.sagittal.torque_limit[1]], torque_limits(frontal)])


def _foot(s: OcpSettings, g: float) -> tuple[float, float, float, float]:
    f = s.criteria.foot
    assert f is not None  # OcpSettings refuses criteria without a foot
    return (f.sole_height, f.mass, f.com_x, g)


def _pitch_share(dq1: Any, ddq1: Any, p: Any) -> Any:
    """Half the ankle joint's friction and rotor torque: each of the two motors' share, N·m."""
    return 0.5 * (p[8] * smooth_sign(p[12] * dq1) + p[10] * dq1 + p[14] * ddq1)


def point_terms(x: Any, u: Any, p: Any, frontal: FrontalParams, s: CoupledSettings) -> tuple[Any, list[Any]]:
    """The state derivative and the path-constraint rows at one point, in plain arithmetic.

    Rows (each >= 0 when met), per foot (left, then right): load above the floor, sagittal CoP
    inside the heel and the toe, lateral CoP inside both edges (N·m), friction (N²); then the
    sagittal joint ranges (rad) and the roll range and velocity (rad, rad/s).

    Parameters
    ----------
    x : sequence of 6
        State ``[q1, q2, dq1, dq2, theta, dtheta]`` (numbers or CasADi symbols).
    u : sequence of 7
        Torques, N·m, :class:`~biped_balance.studies.bound.coupled.CoupledBound`'s order.
    p : sequence of float
        The sagittal parameter vector, :func:`~biped_balance.model.dynamics.param_vector`.
    frontal : FrontalParams
        The frontal model.
    s : CoupledSettings
        Limits and margins.

    Returns
    -------
    xdot : tuple of 6
        The state derivative.
    rows : list of 20
        The path-constraint values.
    """
    o = s.sagittal
    f = o.criteria.foot
    assert f is not None
    tau1 = u[0] + u[1]
    xdot, _ = mode_dynamics(x[:4], (tau1, u[2]), p, "ankle+hip")
    fx, fz, _ = foot_wrench_terms(x[0], x[1], x[2], x[3], xdot[2], xdot[3], tau1, 0.0, p, _foot(o, p[13])[:3])
    dd, fy_l, fy_r, fz_l, fz_r, m_l, m_r = reaction_terms(x[4], x[5], u[3:7], frontal, f.sole_height)
    share = _pitch_share(x[2], xdot[2], p)
    load_l, load_r, fx_l, fx_r, fy_l2, fy_r2, mom_l, mom_r = foot_terms(
        fx, fz, (fy_l, fy_r, fz_l, fz_r), (u[0] - share, u[1] - share), _foot(o, p[13])
    )
    heel, toe = o.support
    heel, toe = heel - o.cop_margin, toe - o.cop_margin
    mu = o.criteria.friction_coefficient * (1.0 - o.friction_margin)
    half = 0.5 * f.width * (1.0 - s.margin)
    floor = 0.5 * o.min_normal_force
    (lo1, hi1), (lo2, hi2) = o.joint_range
    gap, keep = o.range_margin, 1.0 - s.margin
    low, high = theta_range(frontal)
    vmax = min(frontal.ankle_velocity, frontal.hip_velocity)
    rows: list[Any] = []
    for load, fxi, fyi, mom, fzf, mf in (
        (load_l, fx_l, fy_l2, mom_l, fz_l, m_l),
        (load_r, fx_r, fy_r2, mom_r, fz_r, m_r),
    ):
        rows += [load - floor, mom + heel * load, toe * load - mom, half * fzf - mf, half * fzf + mf]
        rows.append((mu * load) ** 2 - fxi**2 - fyi**2)
    rows += [x[0] - lo1 - gap, hi1 - x[0] - gap, x[1] - lo2 - gap, hi2 - x[1] - gap]
    rows += [x[4] - keep * low, keep * high - x[4], keep * vmax - x[5], keep * vmax + x[5]]
    return (*xdot, x[5], dd), rows


def resimulate(
    params: TwoLinkParams, frontal: FrontalParams, x0: FloatArray, tau: FloatArray, s: CoupledSettings
) -> tuple[FloatArray, str, tuple[float, float]]:
    """Replay ``tau`` on the numpy models from ``x0`` and check every constraint strictly (no margins).

    Each hold is ``substeps`` RK4 steps of :func:`~biped_balance.model.dynamics.forward_dynamics`
    and :func:`~biped_balance.model.frontal.dynamics`; the checks (:data:`CHECKS`) hold at every
    step's start and each hold's end, with the hold's torques.

    Parameters
    ----------
    params : TwoLinkParams
        The sagittal model.
    frontal : FrontalParams
        The frontal model.
    x0 : ndarray, shape (6,)
        The state just after the push.
    tau : ndarray, shape (N, 7)
        The torques of each hold, N·m.
    s : CoupledSettings
        Limits, criteria and the discretisation.

    Returns
    -------
    final : ndarray, shape (6,)
        The state at the horizon.
    failure : str
        The first of :data:`CHECKS` that fails, ``"none"`` if none does.
    peak_tilt : tuple of 2 floats
        Largest ``|q1|`` and ``|theta|``, rad.
    """
    o = s.sagittal
    f = o.criteria.foot
    assert f is not None
    h = o.dt / o.substeps

    def rate(z: FloatArray, u: FloatArray) -> FloatArray:
        sag = forward_dynamics(z[:4], [u[0] + u[1], u[2]], params)
        return np.concatenate([sag, frontal_dynamics(z[4:], u[3:], frontal)])

    z = np.asarray(x0, dtype=np.float64)
    xs, us = [], []
    for u in tau:
        for _ in range(o.substeps):
            xs.append(z)
            us.append(u)
            k1 = rate(z, u)
            k2 = rate(z + 0.5 * h * k1, u)
            k3 = rate(z + 0.5 * h * k2, u)
            k4 = rate(z + h * k3, u)
            z = z + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        xs.append(z)  # the hold's end, with the hold's torque (as the NLP's path points)
        us.append(u)
    X, U = np.array(xs), np.array(us)
    peak = (float(np.max(np.abs(X[:, 0]))), float(np.max(np.abs(X[:, 4]))))
    if not np.all(np.isfinite(X)):
        return z, "velocity", peak
    ddq = np.stack([forward_dynamics(x[:4], [u[0] + u[1], u[2]], params)[2:] for x, u in zip(X, U, strict=True)])
    fx, fz = ground_reaction(X[:, :4], ddq, params, f).T
    r = reactions(X[:, 4:], U[:, 3:], frontal, foot=f)
    share = 0.5 * (friction(X[:, 2:4], params)[:, 0] + params.Ja1 * ddq[:, 0])
    load_l, load_r, fx_l, fx_r, fy_l, fy_r, mom_l, mom_r = foot_terms(
        fx, fz, (r.fy[:, 0], r.fy[:, 1], r.fz[:, 0], r.fz[:, 1]), (U[:, 0] - share, U[:, 1] - share), _foot(o, params.g)
    )
    loads, moms = np.stack([load_l, load_r]), np.stack([mom_l, mom_r])
    heel, toe = o.support
    (lo1, hi1), (lo2, hi2) = o.joint_range
    low, high = theta_range(frontal)
    vmax = min(frontal.ankle_velocity, frontal.hip_velocity)
    lim = torque_bounds(frontal, s)
    with np.errstate(divide="ignore", invalid="ignore"):
        cop = moms / loads
        checks = {
            "load": bool(np.all(loads > 0.0)),
            "sagittal-cop": bool(np.all((cop > -heel) & (cop < toe))),
            "lateral-cop": bool(np.all(np.abs(r.cop) < 0.5 * f.width)),
            "friction": bool(
                np.all(
                    np.hypot(np.stack([fx_l, fx_r]), np.stack([fy_l, fy_r])) < o.criteria.friction_coefficient * loads
                )
            ),
            "sagittal-range": bool(np.all((X[:, 0] > lo1) & (X[:, 0] < hi1) & (X[:, 1] > lo2) & (X[:, 1] < hi2))),
            "frontal-range": bool(np.all((X[:, 4] > low) & (X[:, 4] < high))),
            "velocity": bool(
                np.all(np.abs(X[:, 2:4]) <= np.asarray(o.velocity_limit)) and np.all(np.abs(X[:, 5]) <= vmax)
            ),
            "torque": bool(
                np.all(np.abs(U) <= lim * (1 + 1e-9))
                and np.all(np.abs(U[:, 0] + U[:, 1]) <= o.torque_limit[0] * (1 + 1e-9))
            ),
            "final-state": bool(np.all(np.abs(z) < s.final_tolerance)),
        }
    failed = next((name for name in CHECKS if not checks[name]), "none")
    return z, failed, peak

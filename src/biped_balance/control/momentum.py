"""Capture-point control of the CoM with the hip as a flywheel (momentum-based balance).

The balance literature splits recovery into the ankle strategy (move the CoP
inside the foot) and the hip strategy (spin the upper body: a change of
centroidal angular momentum moves the centroidal moment pivot, CMP, beyond
the foot).  This controller does both at every control instant, on the full
nonlinear model:

1. **CoM task: capture-point feedback.**  The instantaneous capture point
   ``xi = c + v / omega`` of the linear inverted pendulum (Pratt, Carff,
   Drakunov, Goswami, "Capture point: a step toward humanoid push recovery",
   Humanoids 2006) obeys ``dxi/dt = omega (xi - cmp)``; the law
   ``dxi/dt = -k omega xi`` (Englsberger, Ott, Roa, Albu-Schäffer, Hirzinger,
   "Bipedal walking control based on capture point dynamics", IROS 2011)
   asks for the horizontal CoM acceleration ``a_des = -omega (k omega xi + v)``,
   i.e. the ground force ``Fx_des = m a_des``.
2. **Posture task:** the trunk's absolute pitch ``q1 + q2`` back to upright
   by a PD on its angular acceleration.
3. **Distribution:** the two joint torques minimise the weighted errors of
   both tasks, the CoM task weighted far above the posture task, subject to
   the CoP inside the foot (shrunk by a margin), the friction cone and the
   torque limits, a two-variable QP solved exactly (DAQP).  While the CoP
   can produce ``Fx_des`` the trunk stays upright (ankle strategy); once the
   CoP is at the toe or heel the remaining force comes from accelerating the
   trunk, the hip used as a flywheel for centroidal angular momentum
   (Stephens, "Humanoid push recovery", Humanoids 2007; Hofmann, Popovic,
   Herr, "Exploiting angular momentum to enhance bipedal center-of-mass
   control", ICRA 2009), and the posture task brings it back afterwards
   (the prioritised momentum control of Lee and Goswami, "A momentum-based
   balance controller for humanoid robots on non-level and non-stationary
   ground", Autonomous Robots 33, 2012).

The ground force, the CoP and the accelerations are affine in the torques at
a given state; their coefficients come from the library's own
:func:`biped_balance.model.contact.foot_wrench_terms` and
:func:`biped_balance.model.dynamics.accel_terms` evaluated at three torques,
so the constraints are those of the failure checks, exactly (at the control
instant).

The law is written once, as scalar functions in plain arithmetic
(:func:`momentum_terms`, :func:`qp2_terms`): the compiled batch loop
(:func:`biped_balance.sim.kernel.run_batch`, where
:func:`biped_balance.sim.policy_loop.run_policy_batch` sends this policy)
compiles them in, and :meth:`MomentumPolicy.torque` runs the same functions
compiled over its rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from biped_balance.model.contact import Stance, foot_wrench_terms
from biped_balance.model.dynamics import FloatArray, accel_terms, param_vector
from biped_balance.model.foot import Foot
from biped_balance.model.nao import NAO_FOOT, NAO_TORQUE_LIMIT, NAO_VELOCITY_LIMIT
from biped_balance.model.params import ParameterError, TwoLinkParams

__all__ = ["MomentumPolicy", "MomentumSettings", "momentum_terms", "qp2_terms"]


@dataclass(frozen=True)
class MomentumSettings:
    """Gains and limits of the capture-point / momentum controller.

    Attributes
    ----------
    capture_gain : float
        k of ``dxi/dt = -k omega xi`` (> 0; 1 is a critically damped CoM).
    trunk_stiffness, trunk_damping : float
        PD on the trunk's absolute pitch, 1/s² and 1/s (>= 0).
    posture_weight : float
        Weight of the posture task against the CoM task, each normalised by
        its own scale (``m g`` for the force, ``g / l`` for the angular
        acceleration), in (0, 1].
    torque_weight : float
        Tiny regularisation of the torques, per (N·m)², > 0.
    cop_margin : float
        Fraction of the support kept free at each end, in [0, 0.5).
    friction_coefficient : float
        Friction cone used by the controller (> 0).
    torque_limit : tuple of 2 floats
        N·m.
    velocity_limit : tuple of 2 floats
        rad/s (the loop's motor law).
    period : float
        Control period, s (NAO's DCM cycle).
    """

    capture_gain: float = 1.0
    trunk_stiffness: float = 15.0
    trunk_damping: float = 6.0
    posture_weight: float = 0.05
    torque_weight: float = 1e-6
    cop_margin: float = 0.02
    friction_coefficient: float = 0.6
    torque_limit: tuple[float, float] = NAO_TORQUE_LIMIT
    velocity_limit: tuple[float, float] = NAO_VELOCITY_LIMIT
    period: float = 0.01

    def __post_init__(self) -> None:
        for name in ("capture_gain", "torque_weight", "friction_coefficient", "period"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"{name} must be finite and > 0 (got {value})")
        for name in ("trunk_stiffness", "trunk_damping"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ParameterError(f"{name} must be finite and >= 0 (got {value})")
        if not 0 < self.posture_weight <= 1:
            raise ParameterError(f"posture_weight must be within (0, 1] (got {self.posture_weight})")
        if not 0 <= self.cop_margin < 0.5:
            raise ParameterError(f"cop_margin must be within [0, 0.5) (got {self.cop_margin})")


class MomentumPolicy:
    """The controller as a batched policy (:class:`biped_balance.sim.policy_loop.Policy`).

    Parameters
    ----------
    params : TwoLinkParams
    settings : MomentumSettings, optional
    foot : Foot, keyword-only
    stance : Stance, optional, keyword-only
    """

    def __init__(
        self,
        params: TwoLinkParams,
        settings: MomentumSettings | None = None,
        *,
        foot: Foot = NAO_FOOT,
        stance: Stance | None = None,
        name: str = "capture-momentum",
    ) -> None:
        self.params = params
        self.settings = settings or MomentumSettings()
        self.foot = foot
        self.name = name
        self.period = self.settings.period
        back, front = (stance or Stance()).support_interval(foot)
        shrink = self.settings.cop_margin * (front - back)
        self.cop_bounds = (back + shrink, front - shrink)
        self.infeasible = 0

    def start(self, batch: int) -> None:
        """No memory but the count of infeasible steps.

        Parameters
        ----------
        batch : int
            Number of trajectories in the batch (unused: the policy has no per-trajectory memory).
        """
        self.infeasible = 0

    def limit_vector(self) -> FloatArray:
        """Torque and velocity limits for the loop's motor law."""
        return np.array([*self.settings.torque_limit, *self.settings.velocity_limit, -math.inf, math.inf])

    def kernel_law(self) -> tuple[int, FloatArray]:
        """The compiled loop's law: its code (1, :func:`momentum_terms`) and constants (:data:`N_CONSTANTS`,).

        Returns
        -------
        code : int
            1: this law in :func:`biped_balance.sim.kernel.run_batch`.
        constants : ndarray, shape (N_CONSTANTS,)
            The law's constants (:func:`momentum_constants`).
        """
        return LAW_CODE, momentum_constants(self.params, self.settings, self.foot, self.cop_bounds)

    def torque(self, x: FloatArray, members: NDArray[np.intp]) -> FloatArray:
        """Torques (len(members), 2), N·m (:func:`momentum_terms` for each row, compiled).

        Parameters
        ----------
        x : ndarray, shape (k, 4)
            Measured states, rad and rad/s.
        members : ndarray of int, shape (k,)
            Which trajectories of the batch the rows are.

        Returns
        -------
        ndarray, shape (k, 2)
            Ankle and hip torques, N·m.
        """
        from biped_balance.sim.kernel import compiled

        x = np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1, 4))
        out = np.zeros((x.shape[0], 2))
        _, g = self.kernel_law()
        bad = compiled().momentum(x, param_vector(self.params), g, out)
        self.infeasible += int(bad)
        return out


LAW_CODE = 1  # the kernel's code of this law (0: affine state feedback)
N_CONSTANTS = 14
"""Length of the law's constant vector (:func:`momentum_constants`), the kernel's per-member constants."""


def momentum_constants(
    params: TwoLinkParams, settings: MomentumSettings, foot: Foot, cop_bounds: tuple[float, float]
) -> FloatArray:
    """The constants of :func:`momentum_terms`, (N_CONSTANTS,).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants (only ``l1 + lc2``, the posture task's scale, is read here).
    settings : MomentumSettings
        Gains and limits.
    foot : Foot
        The feet (sole height, mass, CoM).
    cop_bounds : tuple of 2 floats
        The controller's CoP interval, m from the ankle axis.

    Returns
    -------
    ndarray, shape (N_CONSTANTS,)
        capture gain, trunk stiffness (1/s²), damping (1/s), sqrt(posture weight),
        torque weight, CoP bounds (2, m), friction coefficient, torque limits (2, N·m),
        sole height (m), foot mass (kg), foot CoM x (m), posture scale ``g / (l1 + lc2)`` (1/s²).
    """
    s = settings
    return np.array(
        [
            s.capture_gain,
            s.trunk_stiffness,
            s.trunk_damping,
            math.sqrt(s.posture_weight),
            s.torque_weight,
            cop_bounds[0],
            cop_bounds[1],
            s.friction_coefficient,
            s.torque_limit[0],
            s.torque_limit[1],
            foot.sole_height,
            foot.mass,
            foot.com_x,
            params.g / (params.l1 + params.lc2),
        ]
    )


def qp2_terms(h11: float, h12: float, h22: float, f1: float, f2: float, A: Any, b: Any) -> tuple[float, float, bool]:
    """Exact minimiser of ``0.5 u'Hu + f'u`` subject to ``A u <= b`` over two variables, scalar arithmetic.

    For a strictly convex QP the minimiser is the least-cost feasible point
    among the unconstrained minimum, the minimum on each constraint's line
    and each pair's intersection (its active set has at most two rows), so
    all of them are tried (1 + m + m (m - 1) / 2 points).  Feasible: every
    row within ``1e-9 (1 + |b_k|)``.

    Parameters
    ----------
    h11, h12, h22 : float
        The positive definite Hessian.
    f1, f2 : float
        Linear term.
    A : tuple of 2 m floats
        Rows ``(a_k1, a_k2)`` one after the other.
    b : tuple of m floats
        Right-hand sides.

    Returns
    -------
    u1, u2 : float
        The minimiser (0, 0 where infeasible).
    feasible : bool
        Whether any point met every row.
    """
    m = len(b)
    det = h11 * h22 - h12 * h12
    # H^-1 and the unconstrained minimum
    i11, i12, i22 = h22 / det, -h12 / det, h11 / det
    c1, c2 = -(i11 * f1 + i12 * f2), -(i12 * f1 + i22 * f2)
    best, b1, b2, found = math.inf, 0.0, 0.0, False
    for k in range(-1, m):
        for k2 in range(k, m):
            if k < 0 and k2 >= 0:
                break
            if k < 0:  # no row active
                u1, u2 = c1, c2
            elif k2 == k:  # row k active: the minimum on its line
                a1, a2 = A[2 * k], A[2 * k + 1]
                g1, g2 = i11 * a1 + i12 * a2, i12 * a1 + i22 * a2
                den = a1 * g1 + a2 * g2
                if not den > 0.0:
                    continue
                lam = (b[k] - (a1 * c1 + a2 * c2)) / den
                u1, u2 = c1 + lam * g1, c2 + lam * g2
            else:  # rows k and k2 active: their intersection
                a1, a2, e1, e2 = A[2 * k], A[2 * k + 1], A[2 * k2], A[2 * k2 + 1]
                d = a1 * e2 - a2 * e1
                if abs(d) <= 1e-12 * (abs(a1 * e2) + abs(a2 * e1)) or d == 0.0:
                    continue
                u1 = (b[k] * e2 - a2 * b[k2]) / d
                u2 = (a1 * b[k2] - e1 * b[k]) / d
            ok = True
            for r in range(m):
                ok = ok and A[2 * r] * u1 + A[2 * r + 1] * u2 <= b[r] + 1e-9 * (1.0 + abs(b[r]))
            if not ok:
                continue
            cost = 0.5 * (h11 * u1 * u1 + 2.0 * h12 * u1 * u2 + h22 * u2 * u2) + f1 * u1 + f2 * u2
            if cost < best:
                best, b1, b2, found = cost, u1, u2, True
    return b1, b2, found


def momentum_terms(q1: float, q2: float, w1: float, w2: float, p: Any, g: Any) -> tuple[float, float, bool]:
    """The controller's torques at one measured state, scalar arithmetic (compiled into the batch loop).

    Parameters
    ----------
    q1, q2 : float
        Leg and hip angles, rad.
    w1, w2 : float
        Joint velocities, rad/s.
    p : sequence of float
        The 16 model parameters, :func:`~biped_balance.model.dynamics.param_vector` order.
    g : sequence of float
        :func:`momentum_constants`.

    Returns
    -------
    u1, u2 : float
        Ankle and hip torques within the torque limits, N·m.
    feasible : bool
        False where no torque met the CoP and friction rows (then the
        least-squares torques of both tasks, clipped).
    """
    m1, m2, l1, lc1, lc2, grav = p[0], p[1], p[2], p[4], p[5], p[13]
    kcap, kp, kd, sw, wt, lo, hi, mu, um1, um2 = g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8], g[9]
    foot = (g[10], g[11], g[12])
    a_scale = g[13]
    mass = m1 + m2
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    w12 = w1 + w2
    # whole-body CoM (x, z) and its horizontal velocity (contact.com_state)
    cx = (m1 * lc1 * s1 + m2 * (l1 * s1 + lc2 * s12)) / mass
    cz = (m1 * lc1 * c1 + m2 * (l1 * c1 + lc2 * c12)) / mass
    vx = (m1 * lc1 * c1 * w1 + m2 * (l1 * c1 * w1 + lc2 * c12 * w12)) / mass
    omega = np.sqrt(grav / (cz + foot[0]))
    xi = cx + vx / omega
    fx_des = mass * (-omega * (kcap * omega * xi + vx))
    trunk_des = -kp * (q1 + q2) - kd * w12
    # Fx, Fz, CoP·Fz and the trunk acceleration are affine in u: evaluated at u = 0, e1, e2
    a1, a2 = accel_terms(q1, q2, w1, w2, 0.0, 0.0, p)
    fx0, fz0, cop = foot_wrench_terms(q1, q2, w1, w2, a1, a2, 0.0, 0.0, p, foot)
    n0, acc0 = cop * fz0, a1 + a2
    a1, a2 = accel_terms(q1, q2, w1, w2, 1.0, 0.0, p)
    fx, fz, cop = foot_wrench_terms(q1, q2, w1, w2, a1, a2, 1.0, 0.0, p, foot)
    fxa, fza, na, acca = fx - fx0, fz - fz0, cop * fz - n0, a1 + a2 - acc0
    a1, a2 = accel_terms(q1, q2, w1, w2, 0.0, 1.0, p)
    fx, fz, cop = foot_wrench_terms(q1, q2, w1, w2, a1, a2, 0.0, 0.0, p, foot)
    fxh, fzh, nh, acch = fx - fx0, fz - fz0, cop * fz - n0, a1 + a2 - acc0
    # the two tasks as rows R u = t, each normalised by its scale
    f_scale = mass * grav
    r11, r12, t1 = fxa / f_scale, fxh / f_scale, (fx_des - fx0) / f_scale
    r21, r22, t2 = sw * acca / a_scale, sw * acch / a_scale, sw * (trunk_des - acc0) / a_scale
    h11 = 2.0 * (r11 * r11 + r21 * r21 + wt)
    h12 = 2.0 * (r11 * r12 + r21 * r22)
    h22 = 2.0 * (r12 * r12 + r22 * r22 + wt)
    f1 = -2.0 * (r11 * t1 + r21 * t2)
    f2 = -2.0 * (r12 * t1 + r22 * t2)
    # torque box, then lo Fz <= CoP·Fz <= hi Fz and |Fx| <= mu Fz, as rows A u <= b
    A = (
        1.0,
        0.0,
        -1.0,
        0.0,
        0.0,
        1.0,
        0.0,
        -1.0,
        na - hi * fza,
        nh - hi * fzh,
        lo * fza - na,
        lo * fzh - nh,
        fxa - mu * fza,
        fxh - mu * fzh,
        -fxa - mu * fza,
        -fxh - mu * fzh,
    )
    b = (um1, um1, um2, um2, hi * fz0 - n0, n0 - lo * fz0, mu * fz0 - fx0, mu * fz0 + fx0)
    u1, u2, ok = qp2_terms(h11, h12, h22, f1, f2, A, b)
    if not ok:
        # least squares of both tasks (the minimum-norm solution where R is singular), clipped below
        det = r11 * r22 - r12 * r21
        if det != 0.0:
            u1, u2 = (r22 * t1 - r12 * t2) / det, (r11 * t2 - r21 * t1) / det
        else:
            nrm = r11 * r11 + r12 * r12 + r21 * r21 + r22 * r22
            nrm = nrm if nrm > 0.0 else 1.0
            u1, u2 = (r11 * t1 + r21 * t2) / nrm, (r12 * t1 + r22 * t2) / nrm
    u1 = min(max(u1, -um1), um1)
    u2 = min(max(u2, -um2), um2)
    return u1, u2, ok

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from biped_balance.control import qp
from biped_balance.model.contact import Stance, com_state, foot_wrench_terms
from biped_balance.model.dynamics import FloatArray, accel_terms, param_vector
from biped_balance.model.foot import Foot
from biped_balance.model.nao import NAO_FOOT, NAO_TORQUE_LIMIT, NAO_VELOCITY_LIMIT
from biped_balance.model.params import ParameterError, TwoLinkParams

__all__ = ["MomentumPolicy", "MomentumSettings"]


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
        self._daqp = qp.import_daqp()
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

    def _affine(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(Fx, Fz, CoP·Fz, trunk acceleration) at u = 0, e1, e2: (3, batch) each."""
        p = tuple(param_vector(self.params).tolist())
        foot = (self.foot.sole_height, self.foot.mass, self.foot.com_x)
        out = []
        for u1, u2 in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)):
            a1, a2 = accel_terms(x[:, 0], x[:, 1], x[:, 2], x[:, 3], u1, u2, p)
            fx, fz, cop = foot_wrench_terms(x[:, 0], x[:, 1], x[:, 2], x[:, 3], a1, a2, u1, 0.0, p, foot)
            out.append((fx, fz, cop * fz, a1 + a2))
        return tuple(np.array([o[i] for o in out]) for i in range(4))  # type: ignore[return-value]

    def torque(self, x: FloatArray, members: NDArray[np.intp]) -> FloatArray:
        """Torques (len(members), 2), N·m.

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
        s, p = self.settings, self.params
        mass = p.m1 + p.m2
        com, vel = com_state(x, p)
        omega = np.sqrt(p.g / (com[:, 1] + self.foot.sole_height))
        xi = com[:, 0] + vel[:, 0] / omega
        fx_des = mass * (-omega * (s.capture_gain * omega * xi + vel[:, 0]))
        trunk_des = -s.trunk_stiffness * (x[:, 0] + x[:, 1]) - s.trunk_damping * (x[:, 2] + x[:, 3])
        fx, fz, num, acc = self._affine(x)
        lo, hi = self.cop_bounds
        mu = s.friction_coefficient
        f_scale = mass * p.g
        a_scale = p.g / (p.l1 + p.lc2)
        out = np.zeros((x.shape[0], 2))
        umax = np.asarray(s.torque_limit, dtype=np.float64)
        for i in range(x.shape[0]):
            # Affine maps v(u) = v0 + V u of the ground force, CoP numerator and trunk acceleration.
            fx0, fxu = fx[0, i], fx[1:, i] - fx[0, i]
            fz0, fzu = fz[0, i], fz[1:, i] - fz[0, i]
            n0, nu = num[0, i], num[1:, i] - num[0, i]
            a0, au = acc[0, i], acc[1:, i] - acc[0, i]
            rows = np.array([fxu / f_scale, math.sqrt(s.posture_weight) * au / a_scale])
            target = np.array(
                [(fx_des[i] - fx0) / f_scale, math.sqrt(s.posture_weight) * (trunk_des[i] - a0) / a_scale]
            )
            H = 2.0 * (rows.T @ rows + s.torque_weight * np.eye(2))
            f = -2.0 * rows.T @ target
            # lo Fz <= CoP·Fz <= hi Fz, |Fx| <= mu Fz, as rows A u <= b.
            A = np.array([nu - hi * fzu, lo * fzu - nu, fxu - mu * fzu, -fxu - mu * fzu])
            b = np.array([hi * fz0 - n0, n0 - lo * fz0, mu * fz0 - fx0, mu * fz0 + fx0])
            upper = np.concatenate([umax, b])
            lower = np.concatenate([-umax, np.full(4, -1e30)])
            u, _, flag, _ = self._daqp.solve(H, f, A, upper, lower)
            if flag != 1:
                self.infeasible += 1
                u = np.clip(np.linalg.lstsq(rows, target, rcond=None)[0], -umax, umax)
            out[i] = np.clip(u, -umax, umax)
        return out

"""Settings of the constrained MPC (:mod:`biped_balance.control.mpc`): horizon, weights, limits, margins.

The limits default to NAO's (:mod:`biped_balance.model.nao`: motor torque
and velocity limits, joint ranges) and the period to its DCM cycle, 10 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from biped_balance.control.analysis import DesignError
from biped_balance.model.linearize import ACTUATIONS, Actuation
from biped_balance.model.nao import NAO_JOINT_RANGE, NAO_TORQUE_LIMIT, NAO_VELOCITY_LIMIT

__all__ = ["FRICTION_MODELS", "MPCSettings"]

FRICTION_MODELS: tuple[str, ...] = ("tangent", "viscous")
"""Joint friction in the prediction model: ``"tangent"``, the physical Jacobian
``c alpha + v`` (exact at rest, 2.55 N·m·s/rad for NAO, but only within
|dq| < 1 / alpha = 0.02 rad/s); ``"viscous"``, ``v`` alone (Coulomb friction,
0.05 N·m, left to feedback as a bounded disturbance)."""


@dataclass(frozen=True)
class MPCSettings:
    """Settings of the constrained MPC.

    Attributes
    ----------
    period : float
        Control period with zero-order hold, s (NAO's DCM cycle: 0.01).
    horizon : int
        Prediction horizon N, periods (>= 1).
    Q : tuple of 4 floats
        Diagonal state weight per sample.
    R : tuple of 2 floats
        Diagonal torque weight per sample, (N·m)^-2.
    actuation : {"ankle+hip", "hip", "ankle"}
        Which torques the MPC may use.
    friction : {"viscous", "tangent"}
        Friction slope of the prediction model (see :data:`FRICTION_MODELS`).
    delay : int
        Measurement delay compensated by prediction, periods (0 or 1).
    torque_limit : tuple of 2 floats
        N·m, [ankle, hip] (hard).
    velocity_limit : tuple of 2 floats or None
        rad/s; None: not constrained.
    joint_range : ((q1_min, q1_max), (q2_min, q2_max)) or None
        rad; None: not constrained.
    cop_margin : float
        Fraction of the support kept free at each end (as
        :func:`biped_balance.model.contact.cop_ankle_bounds`), in [0, 0.5);
        1 % (1.5 mm): the rows are corrected by the nonlinear CoP and held at
        both ends of each period, so little margin is needed on the model
        (measured: 2 % costs 0.05 N·s backward, 5 % 0.2 N·s).
    friction_coefficient : float or None
        Static friction coefficient of the sole (None: no friction-cone rows).
    friction_margin : float
        Fraction of the friction cone kept free, in [0, 1).
    velocity_margin, joint_margin : float
        Fraction of the velocity limit / each end of the joint range kept free, in [0, 1).
    soft : bool
        State-dependent rows (CoP, friction, velocity, joint range) softened by
        an exact L1 penalty; False: all hard (an infeasible step falls back to
        the discrete LQR, clipped, and reports ``feasible=False``).
    penalty : float
        L1 weight per unit violation of a row normalised to unit norm (the
        solver's scaling); exact when larger than every multiplier.
    contact_correction : int
        Over the first ``contact_correction`` periods of the horizon, shift
        the bounds of the CoP and friction rows by the difference between
        the nonlinear model's CoP / ground force and their linear rows,
        evaluated along the previous step's predicted trajectory (the
        centripetal and 1/Fz terms after a push move the CoP by ~1 cm, more
        than the margin); 0: the linear rows alone.  Later periods keep the
        linear rows (their predicted states are too uncertain to correct).
    """

    period: float = 0.01
    horizon: int = 40
    Q: tuple[float, float, float, float] = (3.0, 3.0, 1.0, 1.0)
    R: tuple[float, float] = (0.3, 0.3)
    actuation: Actuation = "ankle+hip"
    friction: str = "viscous"
    delay: int = 0
    torque_limit: tuple[float, float] = NAO_TORQUE_LIMIT
    velocity_limit: tuple[float, float] | None = NAO_VELOCITY_LIMIT
    joint_range: tuple[tuple[float, float], tuple[float, float]] | None = NAO_JOINT_RANGE
    cop_margin: float = 0.01
    friction_coefficient: float | None = 0.7
    friction_margin: float = 0.15
    velocity_margin: float = 0.05
    joint_margin: float = 0.05
    soft: bool = True
    penalty: float = 1e5
    contact_correction: int = 10

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period) and self.period > 0):
            raise DesignError(f"period must be finite and > 0 s (got {self.period})")
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, int) or not 1 <= self.horizon <= 1000:
            raise DesignError(f"horizon must be an integer within 1 … 1000 periods (got {self.horizon!r})")
        if self.delay not in (0, 1):
            raise DesignError(f"delay must be 0 or 1 periods (got {self.delay!r})")
        if self.actuation not in ACTUATIONS:
            raise DesignError(f"actuation must be one of {', '.join(ACTUATIONS)} (got {self.actuation!r})")
        if self.friction not in FRICTION_MODELS:
            raise DesignError(f"friction must be one of {', '.join(FRICTION_MODELS)} (got {self.friction!r})")
        if len(self.Q) != 4 or any(not (math.isfinite(q) and q >= 0) for q in self.Q):
            raise DesignError(f"Q must be 4 finite weights >= 0 (got {self.Q})")
        if len(self.R) != 2 or any(not (math.isfinite(r) and r > 0) for r in self.R):
            raise DesignError(f"R must be 2 finite weights > 0 (got {self.R})")
        if any(not (lim > 0) for lim in self.torque_limit) or any(math.isnan(lim) for lim in self.torque_limit):
            raise DesignError(f"torque_limit must be > 0 N·m (got {self.torque_limit})")
        if self.velocity_limit is not None and any(not (v > 0) for v in self.velocity_limit):
            raise DesignError(f"velocity_limit must be > 0 rad/s (got {self.velocity_limit})")
        if self.joint_range is not None and any(not lo < 0 < hi for lo, hi in self.joint_range):
            raise DesignError(f"joint_range must contain 0 for both joints (got {self.joint_range})")
        if not 0 <= self.cop_margin < 0.5:
            raise DesignError(f"cop_margin must be within [0, 0.5) (got {self.cop_margin})")
        for name in ("friction_margin", "velocity_margin", "joint_margin"):
            if not 0 <= getattr(self, name) < 1:
                raise DesignError(f"{name} must be within [0, 1) (got {getattr(self, name)})")
        if self.friction_coefficient is not None and not self.friction_coefficient > 0:
            raise DesignError(f"friction_coefficient must be > 0 (got {self.friction_coefficient})")
        if isinstance(self.contact_correction, bool) or not 0 <= self.contact_correction <= self.horizon:
            raise DesignError(
                f"contact_correction must be an integer within 0 … horizon (got {self.contact_correction!r})"
            )
        if not (math.isfinite(self.penalty) and self.penalty > 0):
            raise DesignError(f"penalty must be finite and > 0 (got {self.penalty})")

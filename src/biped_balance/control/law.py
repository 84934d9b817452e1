"""The control law: one affine state feedback with saturation, and the laws built on it.

Every controller here is one affine state feedback with optional saturation::

    u = clip(-K x + u0, -torque_limit, +torque_limit)

which covers LQR (``u0 = 0``), the ankle PD ``tau1 = kp (theta_ref - theta1) -
kd dtheta1`` with the paper's absolute ankle angle ``theta1 = pi/2 + q1``
(folded into ``K``'s first row and ``u0``), their combination and no control.
One form keeps the array code, the compiled batch code and the linear
closed-loop analysis on the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from biped_balance.control.analysis import DesignError
from biped_balance.model.dynamics import FloatArray

if TYPE_CHECKING:
    from biped_balance.control.lqr import LQRDesign

__all__ = [
    "ANKLE_ANGLE_OFFSET",
    "Controller",
    "ankle_pd",
    "joint_limits",
    "limit_terms",
    "lqr_controller",
    "lqr_plus_pd",
    "no_control",
]

ANKLE_ANGLE_OFFSET = math.pi / 2
"""The paper's absolute ankle angle is ``theta1 = ANKLE_ANGLE_OFFSET + q1``."""


@dataclass(frozen=True, eq=False)
class Controller:
    """Affine state feedback with saturation, ``u = clip(-K x + u0, ±torque_limit)``.

    With a velocity limit, a joint already at ``|dq_i| >= velocity_limit_i``
    gets no torque that would speed it up further (the motor's no-load speed).

    Attributes
    ----------
    K : ndarray, shape (2, 4)
        Total state gain (LQR and PD parts together), N·m/rad and N·m·s/rad.
    u0 : ndarray, shape (2,)
        Constant torque, N·m (the PD's set-point offset; zero for pi/2).
    torque_limit : ndarray, shape (2,)
        Saturation per joint, N·m (``inf``: none).
    velocity_limit : ndarray, shape (2,)
        rad/s (``inf``: none).
    ankle_bounds : tuple of 2 floats or None
        Extra asymmetric bounds (min, max) on the ankle torque, N·m, e.g. the
        range that keeps a static CoP inside the foot (:func:`~biped_balance.model.contact.cop_ankle_bounds`).
    name : str
        ``"lqr"``, ``"pd"``, ``"lqr+pd"`` or ``"none"``.
    """

    K: FloatArray
    u0: FloatArray
    torque_limit: FloatArray
    name: str
    velocity_limit: FloatArray = field(default_factory=lambda: np.full(2, np.inf))
    ankle_bounds: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=np.float64)
        u0 = np.asarray(self.u0, dtype=np.float64)
        lim = np.broadcast_to(np.asarray(self.torque_limit, dtype=np.float64), (2,)).copy()
        vlim = np.broadcast_to(np.asarray(self.velocity_limit, dtype=np.float64), (2,)).copy()
        if K.shape != (2, 4) or u0.shape != (2,):
            raise DesignError(f"K must be 2x4 and u0 of length 2 (got {K.shape}, {u0.shape})")
        if not np.all(np.isfinite(K)) or not np.all(np.isfinite(u0)):
            raise DesignError("K and u0 must be finite")
        if np.isnan(lim).any() or (lim <= 0).any():
            raise DesignError(f"torque_limit must be > 0 N·m (got {lim.tolist()})")
        if np.isnan(vlim).any() or (vlim <= 0).any():
            raise DesignError(f"velocity_limit must be > 0 rad/s (got {vlim.tolist()})")
        if self.ankle_bounds is not None:
            lo, hi = (float(v) for v in self.ankle_bounds)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise DesignError(f"ankle_bounds must be finite with min < max (got {self.ankle_bounds})")
            object.__setattr__(self, "ankle_bounds", (lo, hi))
        for name, arr in (("K", K), ("u0", u0), ("torque_limit", lim), ("velocity_limit", vlim)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def saturates(self) -> bool:
        """True if a finite torque or velocity limit is set (the law is then nonlinear)."""
        return bool(
            np.isfinite(self.torque_limit).any()
            or np.isfinite(self.velocity_limit).any()
            or self.ankle_bounds is not None
        )

    def torque(self, x: ArrayLike) -> FloatArray:
        """Joint torques for states ``x`` (..., 4), shape (..., 2), N·m.

        Parameters
        ----------
        x : array_like, shape (..., 4)
            States [q1, q2, dq1, dq2], rad and rad/s.

        Returns
        -------
        ndarray, shape (..., 2)
            Ankle and hip torques after the limits, N·m.
        """
        x = np.asarray(x, dtype=np.float64)
        u: FloatArray = self.u0 - x @ self.K.T
        if self.saturates:
            u1, u2 = limit_terms(u[..., 0], u[..., 1], x[..., 2], x[..., 3], self.limit_vector())
            u = np.stack([u1, u2], -1)
        return u

    def limit_vector(self) -> FloatArray:
        """[torque limits (2), velocity limits (2), ankle min, ankle max] for :func:`limit_terms`."""
        lo, hi = self.ankle_bounds or (-np.inf, np.inf)
        return np.array([*self.torque_limit, *self.velocity_limit, lo, hi])


def limit_terms(u1: Any, u2: Any, dq1: Any, dq2: Any, lim: Any) -> tuple[Any, Any]:
    """Apply torque saturation, the ankle bounds and the velocity limits, elementwise.

    ``lim`` is :meth:`Controller.limit_vector`; plain arithmetic so that the
    compiled kernel applies the very same law.

    Parameters
    ----------
    u1, u2 : float or ndarray
        Ankle and hip torques before the limits, N·m.
    dq1, dq2 : float or ndarray
        Joint velocities, rad/s.
    lim : sequence of float
        The six limits of :meth:`Controller.limit_vector`.

    Returns
    -------
    u1, u2 : float or ndarray
        The limited torques, N·m; the arguments' broadcast shape.
    """
    u1 = np.minimum(np.maximum(u1, -lim[0]), lim[0])
    u2 = np.minimum(np.maximum(u2, -lim[1]), lim[1])
    u1 = np.minimum(np.maximum(u1, lim[4]), lim[5])
    # No torque that would speed up a joint already at its velocity limit.
    u1 = u1 * (1.0 - (np.abs(dq1) >= lim[2]) * (u1 * dq1 > 0.0))
    u2 = u2 * (1.0 - (np.abs(dq2) >= lim[3]) * (u2 * dq2 > 0.0))
    return u1, u2


def joint_limits(limit: ArrayLike | None) -> FloatArray:
    """A per-joint limit (2,) from None (no limit: ``inf``), a scalar or two values.

    Parameters
    ----------
    limit : array_like or None
        A scalar for both joints, two values (ankle, hip), or None.

    Returns
    -------
    ndarray, shape (2,)
        The limits, in the unit given (``inf`` for None).
    """
    if limit is None:
        return np.full(2, np.inf)
    return np.broadcast_to(np.asarray(limit, dtype=np.float64), (2,)).copy()


def _pd_terms(kp: float, kd: float, setpoint: float) -> tuple[FloatArray, FloatArray]:
    for name, value in (("kp", kp), ("kd", kd), ("setpoint", setpoint)):
        if not math.isfinite(value):
            raise DesignError(f"{name} must be finite (got {value})")
    # tau1 = kp (setpoint - (pi/2 + q1)) - kd dq1
    K = np.zeros((2, 4))
    K[0, 0], K[0, 2] = kp, kd
    return K, np.array([kp * (setpoint - ANKLE_ANGLE_OFFSET), 0.0])


def no_control() -> Controller:
    """Zero torque (the passive double pendulum)."""
    return Controller(K=np.zeros((2, 4)), u0=np.zeros(2), torque_limit=joint_limits(None), name="none")


def lqr_controller(
    design: LQRDesign, *, torque_limit: ArrayLike | None = None, velocity_limit: ArrayLike | None = None
) -> Controller:
    """``u = -K x`` from an :class:`LQRDesign`, optionally saturated (N·m, rad/s per joint).

    Parameters
    ----------
    design : LQRDesign
        The design whose gain ``K`` (2, 4) is used.
    torque_limit : array_like, optional, keyword-only
        Saturation per joint, N·m (scalar or 2 values); None: none.
    velocity_limit : array_like, optional, keyword-only
        Velocity limit per joint, rad/s; None: none.

    Returns
    -------
    Controller
        Named ``"lqr"``, ``u0 = 0``.

    Examples
    --------
    The paper's design saturates at NAO's 3.023 N·m for a 0.01 rad lean:

    >>> from biped_balance import linearize, lqr, preset
    >>> controller = lqr_controller(lqr(linearize(preset("nao"))), torque_limit=3.023)
    >>> controller.torque([0.01, 0.0, 0.0, 0.0])
    array([ 0.   , -3.023])
    """
    return Controller(
        K=design.K,
        u0=np.zeros(2),
        torque_limit=joint_limits(torque_limit),
        name="lqr",
        velocity_limit=joint_limits(velocity_limit),
    )


def ankle_pd(
    kp: float,
    kd: float,
    *,
    setpoint: float = ANKLE_ANGLE_OFFSET,
    torque_limit: ArrayLike | None = None,
    velocity_limit: ArrayLike | None = None,
) -> Controller:
    """The ankle PD of section 5: ``tau1 = kp (setpoint - theta1) - kd dtheta1``.

    Parameters
    ----------
    kp : float
        Proportional gain, N·m/rad.
    kd : float
        Derivative gain, N·m·s/rad.
    setpoint : float, keyword-only
        Set-point of the paper's absolute ankle angle ``theta1 = pi/2 + q1``,
        rad.  The paper prints 1.57, which is 0.8 mrad short of pi/2 and so
        leaves a constant torque ``kp (1.57 - pi/2)``; the default is pi/2.
    torque_limit : array_like, optional
        Saturation per joint, N·m.
    velocity_limit : array_like, optional
        rad/s per joint.

    Returns
    -------
    Controller
        Named ``"pd"``: ``K`` has the ankle row only.
    """
    K, u0 = _pd_terms(kp, kd, setpoint)
    return Controller(
        K=K, u0=u0, torque_limit=joint_limits(torque_limit), name="pd", velocity_limit=joint_limits(velocity_limit)
    )


def lqr_plus_pd(
    design: LQRDesign,
    kp: float,
    kd: float,
    *,
    setpoint: float = ANKLE_ANGLE_OFFSET,
    torque_limit: ArrayLike | None = None,
    velocity_limit: ArrayLike | None = None,
) -> Controller:
    """LQR at the hip plus the ankle PD (section 5).

    The hip row of ``design.K`` is kept; its ankle row (zero for the paper's
    hip actuation) is replaced by the PD.

    Parameters
    ----------
    design : LQRDesign
        The design whose hip row is kept.
    kp : float
        Ankle proportional gain, N·m/rad.
    kd : float
        Ankle derivative gain, N·m·s/rad.
    setpoint : float, keyword-only
        Set-point of the absolute ankle angle, rad (see :func:`ankle_pd`).
    torque_limit : array_like, optional, keyword-only
        Saturation per joint, N·m.
    velocity_limit : array_like, optional, keyword-only
        Velocity limit per joint, rad/s.

    Returns
    -------
    Controller
        Named ``"lqr+pd"``.
    """
    K, u0 = _pd_terms(kp, kd, setpoint)
    K[1] = design.K[1]
    return Controller(
        K=K, u0=u0, torque_limit=joint_limits(torque_limit), name="lqr+pd", velocity_limit=joint_limits(velocity_limit)
    )

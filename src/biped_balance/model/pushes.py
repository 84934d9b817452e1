"""Pushes: horizontal impulses and force pulses at a height on the body.

A push at ``height`` (m above the ankle axis, measured along the upright
body) acts on link 1 at ``s = height`` from the ankle if ``height <= l1``,
else on link 2 at ``s = height - l1`` from the hip.  Its horizontal force
``F`` enters the dynamics as the generalised force ``J_x(q)^T F`` and an
impulse ``P`` changes the joint velocities by ``M(q)^-1 J_x(q)^T P``, where
``J_x`` is the Jacobian of the point's x-coordinate.  Positive is forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from biped_balance.model.dynamics import FloatArray, mass_matrix, param_vector
from biped_balance.model.params import ParameterError, TwoLinkParams

__all__ = [
    "PUSH_KINDS",
    "Push",
    "apply_impulse",
    "generalized_force",
    "point_jacobian",
    "push_point",
    "push_terms",
]

PUSH_KINDS: tuple[str, ...] = ("impulse", "force")


def push_terms(q1: Any, q2: Any, height: Any, force: Any, p: Any) -> tuple[Any, Any]:
    """Joint torques ``J_x^T F`` of a horizontal force at ``height``, elementwise (N·m).

    Parameters
    ----------
    q1, q2 : float or ndarray
        Leg and hip angles, rad.
    height : float or ndarray
        Height of the pushed point above the ankle axis, m.
    force : float or ndarray
        Horizontal force, N (+ forward).
    p : sequence of float
        The 16 model parameters, :func:`~biped_balance.model.dynamics.param_vector` order.

    Returns
    -------
    tau1, tau2 : float or ndarray
        Equivalent ankle and hip torques, N·m; the arguments' broadcast shape.
    """
    l1 = p[2]
    on_leg = height <= l1
    s = height - l1 * (1.0 - on_leg)  # distance along the pushed link
    lead = s * on_leg + l1 * (1.0 - on_leg)
    trunk = s * (1.0 - on_leg)
    c12 = np.cos(q1 + q2)
    return (lead * np.cos(q1) + trunk * c12) * force, trunk * c12 * force


def _check_height(height: ArrayLike, params: TwoLinkParams) -> FloatArray:
    h = np.asarray(height, dtype=np.float64)
    top = params.l1 + params.l2
    if not np.all((h >= 0) & (h <= top)):
        raise ParameterError(f"push height must be within 0 … l1 + l2 = {top:g} m (got {h})")
    return h


def _levers(
    q: ArrayLike, height: ArrayLike, params: TwoLinkParams
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    # The point is lead * (sin q1, cos q1) + trunk * (sin q12, cos q12).
    q = np.asarray(q, dtype=np.float64)
    h = _check_height(height, params)
    on_leg = h <= params.l1
    lead = np.where(on_leg, h, params.l1)
    trunk = np.where(on_leg, 0.0, h - params.l1)
    return q[..., 0], q[..., 0] + q[..., 1], lead, trunk


def point_jacobian(q: ArrayLike, height: ArrayLike, params: TwoLinkParams) -> FloatArray:
    """d(x_point)/dq and d(z_point)/dq of the pushed point, shape (..., 2, 2) as [coord, joint].

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles [q1, q2], rad.
    height : array_like
        Height of the pushed point above the ankle axis, m, within 0 … l1 + l2.
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        ``[coord, joint]`` derivatives of (x, z), m/rad.
    """
    q1, q12, lead, trunk = _levers(q, height, params)
    jx = np.stack([lead * np.cos(q1) + trunk * np.cos(q12), trunk * np.cos(q12)], -1)
    jz = np.stack([-lead * np.sin(q1) - trunk * np.sin(q12), -trunk * np.sin(q12)], -1)
    return np.stack([jx, jz], -2)


def push_point(q: ArrayLike, height: ArrayLike, params: TwoLinkParams) -> FloatArray:
    """Position (x, z) of the pushed point, shape (..., 2), m.

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles [q1, q2], rad.
    height : array_like
        Height of the pushed point above the ankle axis, m, within 0 … l1 + l2.
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    ndarray, shape (..., 2)
        (x, z) of the point relative to the ankle axis, m.
    """
    q1, q12, lead, trunk = _levers(q, height, params)
    return np.stack([lead * np.sin(q1) + trunk * np.sin(q12), lead * np.cos(q1) + trunk * np.cos(q12)], -1)


def generalized_force(q: ArrayLike, height: ArrayLike, force: ArrayLike, params: TwoLinkParams) -> FloatArray:
    """Joint torques equivalent to a horizontal force ``force`` (N) at ``height``, (..., 2) N·m.

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles [q1, q2], rad.
    height : array_like
        Height of the pushed point above the ankle axis, m, within 0 … l1 + l2.
    force : array_like
        Horizontal force, N (+ forward).
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    ndarray, shape (..., 2)
        Equivalent ankle and hip torques, N·m.
    """
    q = np.asarray(q, dtype=np.float64)
    h = _check_height(height, params)
    tau1, tau2 = push_terms(q[..., 0], q[..., 1], h, np.asarray(force, dtype=np.float64), param_vector(params))
    tau1, tau2 = np.broadcast_arrays(tau1, tau2)
    return np.stack([tau1, tau2], -1)


def apply_impulse(x: ArrayLike, height: ArrayLike, impulse: ArrayLike, params: TwoLinkParams) -> FloatArray:
    """State just after a horizontal impulse (N·s) at ``height``: velocities jump by M^-1 J_x^T P.

    Parameters
    ----------
    x : array_like, shape (..., 4)
        States [q1, q2, dq1, dq2], rad and rad/s.
    height : array_like
        Height of the pushed point above the ankle axis, m, within 0 … l1 + l2.
    impulse : array_like
        Horizontal impulse, N·s (+ forward).
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    ndarray, shape (..., 4)
        A new state array: the angles unchanged, the velocities jumped, rad/s.
    """
    x = np.asarray(x, dtype=np.float64)
    tau = generalized_force(x[..., :2], height, impulse, params)
    out = x.copy()
    out[..., 2:] += np.linalg.solve(mass_matrix(x[..., :2], params), tau[..., None])[..., 0]
    return out


@dataclass(frozen=True)
class Push:
    """A horizontal push on the body.

    Attributes
    ----------
    kind : {"impulse", "force"}
        An instantaneous impulse at ``start`` or a constant force for ``duration``.
    magnitude : float
        N·s for an impulse, N for a force; the sign is the direction (+ forward).
    height : float
        Height of the application point above the ankle axis, m.
    duration : float
        Force duration, s (``"force"`` only).
    start : float
        Time of the impulse / onset of the force, s.
    """

    kind: str
    magnitude: float
    height: float
    duration: float = 0.0
    start: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in PUSH_KINDS:
            raise ParameterError(f"push kind must be one of {', '.join(PUSH_KINDS)} (got {self.kind!r})")
        for name in ("magnitude", "height", "duration", "start"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError(f"push {name} must be finite (got {getattr(self, name)})")
        if self.height < 0 or self.start < 0 or self.duration < 0:
            raise ParameterError("push height, start and duration must be >= 0")
        if self.kind == "force" and self.duration <= 0:
            raise ParameterError(f"a force push needs a duration > 0 s (got {self.duration})")

    def force_at(self, t: float) -> float:
        """Horizontal force at time ``t`` (0 for an impulse), N.

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        float
            The force, N.
        """
        if self.kind == "force" and self.start <= t < self.start + self.duration:
            return self.magnitude
        return 0.0

"""Nonlinear equations of motion of the inverted two-link pendulum.

Conventions
-----------
State ``x = [q1, q2, dq1, dq2]`` (rad, rad/s): ``q1`` is the leg angle from the
vertical, positive forward (the leg's CoM ahead of the ankle); ``q2`` is the
trunk angle relative to the leg, same sense.  Torques ``u = [tau1, tau2]``
(N·m) act on ``q1`` (ankle) and ``q2`` (hip).  The ankle is the origin, x
forward, z up.  Upright is ``x = 0``.

With ``h = m2 l1 lc2 sin q2`` the equations, from the Lagrangian
``T - V``, ``V = g (m1 lc1 cos q1 + m2 (l1 cos q1 + lc2 cos(q1 + q2)))``, are::

    M(q) ddq + b(q, dq) = u - f(dq)

    M11 = J1 + m1 lc1² + J2 + m2 (l1² + lc2² + 2 l1 lc2 cos q2) + Ja1
    M12 = J2 + m2 (lc2² + l1 lc2 cos q2),   M22 = J2 + m2 lc2² + Ja2
    b1  = -h (2 dq1 dq2 + dq2²) - g ((m1 lc1 + m2 l1) sin q1 + m2 lc2 sin(q1 + q2))
    b2  =  h dq1²               - g m2 lc2 sin(q1 + q2)
    f_i = c_i tanh(alpha dq_i) + v_i dq_i

``Ja1``, ``Ja2`` are the actuators' reflected rotor inertias (armature, see
:class:`~biped_balance.model.params.TwoLinkParams`), on the diagonal of
``M`` as MuJoCo's joint ``armature``.  ``b`` (Coriolis, centrifugal and
gravity) has MuJoCo's sign (``qfrc_bias``).
Every function broadcasts over leading batch axes.  The scalar kernels
(:func:`accel_terms`) use only arithmetic and ``np.sin``/``np.cos``/``np.exp``,
so the same code runs on arrays and inside numba.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_balance.model.params import TwoLinkParams

__all__ = [
    "STATE_NAMES",
    "accel_terms",
    "bias",
    "bias_terms",
    "energy",
    "forward_dynamics",
    "friction",
    "mass_matrix",
    "mass_terms",
    "param_vector",
    "smooth_sign",
]

FloatArray = NDArray[np.float64]

STATE_NAMES: tuple[str, str, str, str] = ("q1", "q2", "dq1", "dq2")
"""The state x, in order: rad, rad, rad/s, rad/s."""
ComplexArray = NDArray[np.complexfloating[Any, Any]]


def param_vector(params: TwoLinkParams) -> FloatArray:
    """The 16 parameters as a float64 array, in field order (for compiled code).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    ndarray, shape (16,)
        The fields of ``params`` in declaration order, SI units.
    """
    return np.array(list(params.as_dict().values()), dtype=np.float64)


@functools.lru_cache(maxsize=256)
def _param_tuple(params: TwoLinkParams) -> tuple[float, ...]:
    # Plain floats index fastest in the per-step hot loop; params are frozen, so cache.
    return tuple(params.as_dict().values())


def smooth_sign(z: Any) -> Any:
    """``tanh(z)``, elementwise, as ``sign(z) (1 - e) / (1 + e)`` with ``e = exp(-2|z|)``.

    The same function to 2.2e-16 absolute (checked against ``np.tanh``), at
    half the cost of libm's tanh in the compiled kernel, and it cannot
    overflow.  Friction ``c tanh(alpha dq)`` uses it everywhere.

    Parameters
    ----------
    z : float or ndarray
        Argument, dimensionless.

    Returns
    -------
    float or ndarray
        ``tanh(z)``, the shape of ``z``.
    """
    e = np.exp(-2.0 * np.abs(z))
    return np.copysign((1.0 - e) / (1.0 + e), z)


def mass_terms(q2: Any, p: Any) -> tuple[Any, Any, Any]:
    """Entries ``(M11, M12, M22)`` of the mass matrix, kg·m², elementwise (armature on the diagonal).

    Parameters
    ----------
    q2 : float or ndarray
        Hip angle, rad.
    p : sequence of float
        The 16 model parameters, :func:`param_vector` order.

    Returns
    -------
    M11, M12, M22 : float or ndarray
        Mass-matrix entries, kg·m², the shape of ``q2``.
    """
    m1, m2, l1, lc1, lc2, J1, J2, Ja1, Ja2 = p[0], p[1], p[2], p[4], p[5], p[6], p[7], p[14], p[15]
    coupling = m2 * l1 * lc2 * np.cos(q2)
    trunk = J2 + m2 * lc2 * lc2
    M12 = trunk + coupling
    # the armature is added last, so that Ja = 0 leaves every bit as it was
    M11 = J1 + m1 * lc1 * lc1 + trunk + m2 * l1 * l1 + 2.0 * coupling + Ja1
    return M11, M12, trunk + Ja2


def bias_terms(q1: Any, q2: Any, dq1: Any, dq2: Any, p: Any) -> tuple[Any, Any]:
    """Coriolis, centrifugal and gravity terms ``(b1, b2)``, N·m, elementwise.

    Parameters
    ----------
    q1, q2 : float or ndarray
        Leg and hip angles, rad.
    dq1, dq2 : float or ndarray
        Joint velocities, rad/s.
    p : sequence of float
        The 16 model parameters, :func:`param_vector` order.

    Returns
    -------
    b1, b2 : float or ndarray
        Bias torques at the ankle and the hip, N·m; the arguments' broadcast shape.
    """
    m1, m2, l1, lc1, lc2, g = p[0], p[1], p[2], p[4], p[5], p[13]
    h = m2 * l1 * lc2 * np.sin(q2)
    trunk = g * m2 * lc2 * np.sin(q1 + q2)
    b1 = -h * (2.0 * dq1 * dq2 + dq2 * dq2) - g * (m1 * lc1 + m2 * l1) * np.sin(q1) - trunk
    b2 = h * dq1 * dq1 - trunk
    return b1, b2


def accel_terms(q1: Any, q2: Any, dq1: Any, dq2: Any, tau1: Any, tau2: Any, p: Any) -> tuple[Any, Any]:
    """Joint accelerations ``(ddq1, ddq2)`` in rad/s², elementwise.

    ``p`` is :func:`param_vector` of the parameters (or anything indexable the
    same way).  Arguments broadcast against each other.

    Parameters
    ----------
    q1, q2 : float or ndarray
        Leg and hip angles, rad.
    dq1, dq2 : float or ndarray
        Joint velocities, rad/s.
    tau1, tau2 : float or ndarray
        Ankle and hip torques, N·m.
    p : sequence of float
        The 16 model parameters, :func:`param_vector` order.

    Returns
    -------
    ddq1, ddq2 : float or ndarray
        Joint accelerations, rad/s²; the arguments' broadcast shape.
    """
    c1, c2, v1, v2, alpha = p[8], p[9], p[10], p[11], p[12]
    M11, M12, M22 = mass_terms(q2, p)
    b1, b2 = bias_terms(q1, q2, dq1, dq2, p)
    r1 = tau1 - c1 * smooth_sign(alpha * dq1) - v1 * dq1 - b1
    r2 = tau2 - c2 * smooth_sign(alpha * dq2) - v2 * dq2 - b2
    det = M11 * M22 - M12 * M12
    return (M22 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det


def _split(x: ArrayLike) -> FloatArray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape[-1:] != (4,):
        raise ValueError(f"x must have shape (..., 4), got {arr.shape}")
    return arr


def mass_matrix(q: ArrayLike, params: TwoLinkParams) -> FloatArray:
    """Mass matrix M(q), shape (..., 2, 2), kg·m²; ``q`` has shape (..., 2).

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles [q1, q2], rad.
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        The symmetric mass matrix, kg·m².
    """
    q = np.asarray(q, dtype=np.float64)
    M11, M12, M22 = np.broadcast_arrays(*mass_terms(q[..., 1], _param_tuple(params)))
    return np.stack([np.stack([M11, M12], -1), np.stack([M12, M22], -1)], -2)


def bias(x: ArrayLike, params: TwoLinkParams) -> FloatArray:
    """Coriolis, centrifugal and gravity terms b(q, dq), shape (..., 2), N·m.

    Parameters
    ----------
    x : array_like, shape (..., 4)
        States [q1, q2, dq1, dq2], rad and rad/s.
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    ndarray, shape (..., 2)
        ``b(q, dq)`` at the ankle and the hip, N·m.
    """
    x = _split(x)
    b1, b2 = bias_terms(x[..., 0], x[..., 1], x[..., 2], x[..., 3], _param_tuple(params))
    return np.stack([b1, b2], -1)


def friction(dq: ArrayLike, params: TwoLinkParams) -> FloatArray:
    """Joint friction ``c tanh(alpha dq) + v dq``, shape (..., 2), N·m.

    Parameters
    ----------
    dq : array_like, shape (..., 2)
        Joint velocities, rad/s.
    params : TwoLinkParams
        Model constants (``c1``, ``c2``, ``v1``, ``v2``, ``alpha``).

    Returns
    -------
    ndarray, shape (..., 2)
        Friction torques at the ankle and the hip, N·m.
    """
    dq = np.asarray(dq, dtype=np.float64)
    c = np.array([params.c1, params.c2])
    v = np.array([params.v1, params.v2])
    return np.asarray(c * smooth_sign(params.alpha * dq) + v * dq, dtype=np.float64)


def forward_dynamics(x: ArrayLike, u: ArrayLike, params: TwoLinkParams) -> FloatArray:
    """State derivative ``dx/dt``, shape (..., 4).

    Parameters
    ----------
    x : array_like, shape (..., 4)
        State [q1, q2, dq1, dq2], rad and rad/s.
    u : array_like, shape (..., 2)
        Joint torques [tau1, tau2], N·m; broadcast against ``x``.
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    ndarray, shape (..., 4)
        ``[dq1, dq2, ddq1, ddq2]``, rad/s and rad/s²; the broadcast of the
        leading shapes of ``x`` and ``u``.

    Examples
    --------
    NAO leaning 0.01 rad forward, unactuated: gravity accelerates the leg
    forward and the hip back.

    >>> from biped_balance.model.params import preset
    >>> forward_dynamics([0.01, 0.0, 0.0, 0.0], [0.0, 0.0], preset("nao")).round(4)
    array([ 0.    ,  0.    ,  0.5459, -0.6086])
    """
    x = _split(x)
    u = np.asarray(u, dtype=np.float64)
    out = np.empty((*np.broadcast_shapes(x.shape[:-1], u.shape[:-1]), 4))
    out[..., :2] = x[..., 2:]
    out[..., 2], out[..., 3] = accel_terms(
        x[..., 0], x[..., 1], x[..., 2], x[..., 3], u[..., 0], u[..., 1], _param_tuple(params)
    )
    return out


def energy(x: ArrayLike, params: TwoLinkParams) -> FloatArray:
    """Total mechanical energy T + V, shape (...,), J (V = 0 at the ankle height).

    ``T = dq' M(q) dq / 2`` includes the rotors' energy ``Ja_i dq_i² / 2``.

    Parameters
    ----------
    x : array_like, shape (..., 4)
        States [q1, q2, dq1, dq2], rad and rad/s.
    params : TwoLinkParams
        Model constants.

    Returns
    -------
    ndarray, shape (...,)
        Kinetic plus potential energy, J.
    """
    x = _split(x)
    p = params
    q1, q2, dq = x[..., 0], x[..., 1], x[..., 2:]
    M = mass_matrix(x[..., :2], params)
    kinetic = 0.5 * np.einsum("...i,...ij,...j->...", dq, M, dq)
    potential = p.g * (p.m1 * p.lc1 * np.cos(q1) + p.m2 * (p.l1 * np.cos(q1) + p.lc2 * np.cos(q1 + q2)))
    return np.asarray(kinetic + potential)

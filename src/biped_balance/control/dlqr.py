"""Discrete-time LQR: the discrete Riccati equation of the plant sampled with zero-order hold, its controller.

The sampling itself is :func:`biped_balance.control.analysis.zoh`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from biped_balance.control.analysis import DesignError, unstabilisable_modes, zoh
from biped_balance.control.law import Controller, joint_limits
from biped_balance.control.lqr import actuated_weights
from biped_balance.model.dynamics import ComplexArray, FloatArray
from biped_balance.model.linearize import LinearModel

__all__ = ["DiscreteLQRDesign", "discrete_controller", "dlqr", "dlqr_gain"]


def _dare_residual(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray) -> FloatArray:
    BtPA = B.T @ P @ A
    return A.T @ P @ A - P - BtPA.T @ np.linalg.solve(R + B.T @ P @ B, BtPA) + Q


def _dare_terms_norm(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray) -> float:
    BtPA = B.T @ P @ A
    terms = (A.T @ P @ A, P, BtPA.T @ np.linalg.solve(R + B.T @ P @ B, BtPA), Q)
    return float(sum(np.linalg.norm(t) for t in terms))


def _refine_dare(
    A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray, *, iterations: int = 4
) -> FloatArray:
    """Hewer's Newton steps (one discrete Lyapunov solve each) from scipy's DARE solution.

    As for the continuous case, a cheap control weight leaves the Schur
    solution with a visible residual; each step is kept only if it lowers it.
    """
    best = P
    best_res = np.linalg.norm(_dare_residual(A, B, Q, R, P))
    for _ in range(iterations):
        K = np.linalg.solve(R + B.T @ best @ B, B.T @ best @ A)
        Acl = A - B @ K
        if np.abs(np.linalg.eigvals(Acl)).max() >= 1.0:
            break
        candidate = scipy.linalg.solve_discrete_lyapunov(Acl.T, Q + K.T @ R @ K)
        candidate = 0.5 * (candidate + candidate.T)
        res = np.linalg.norm(_dare_residual(A, B, Q, R, candidate))
        if not res < best_res:
            break
        best, best_res = candidate, res
    return best


def dlqr_gain(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, *, period: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Discrete LQR of the ZOH-sampled system ``dx/dt = A x + B u`` (any size).

    Minimises ``sum_k x_k' Q x_k + u_k' R u_k`` over the samples of the
    discretised plant :func:`zoh`; the gain ``u_k = -K x_k`` tends to the
    continuous LQR gain for the same Q, R as ``period`` -> 0 (first order in
    the period).

    Parameters
    ----------
    A : array_like, shape (n, n)
        Continuous state matrix, 1/s.
    B : array_like, shape (n, m)
        Continuous input matrix.
    Q : array_like, shape (n, n)
        State weight per sample, positive semi-definite.
    R : array_like, shape (m, m)
        Input weight per sample, positive definite.
    period : float, keyword-only
        Sampling period, s.

    Returns
    -------
    K : ndarray (m, n)
    P : ndarray (n, n)
        Stabilising solution of the discrete algebraic Riccati equation.
    Ad : ndarray (n, n)
    Bd : ndarray (n, m)

    Raises
    ------
    DesignError
        If the sampled pair is not stabilisable or the DARE has no stabilising solution.
    """
    Ad, Bd = zoh(A, B, period)
    Q = np.asarray(Q, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    lam, stuck = unstabilisable_modes(Ad, Bd, discrete=True)
    if stuck.any():
        raise DesignError(
            f"the sampled pair (Ad, Bd) is not stabilisable at period {period} s: "
            f"mode z = {lam[stuck][0]:.6g} cannot be moved"
        )
    try:
        P = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"the discrete Riccati equation has no stabilising solution: {exc}") from None
    P = _refine_dare(Ad, Bd, Q, R, P)
    K = np.asarray(np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad), dtype=np.float64)
    return K, P, Ad, Bd


@dataclass(frozen=True, eq=False)
class DiscreteLQRDesign:
    """Result of :func:`dlqr`: LQR of the plant sampled with zero-order hold.

    Attributes
    ----------
    K : ndarray, shape (2, 4)
        Gain of ``u_k = -K x_k``, held over each period; rows of unactuated
        joints are zero (as in :class:`LQRDesign`).
    P : ndarray, shape (4, 4)
        Stabilising solution of the discrete Riccati equation.
    Q : ndarray, shape (4, 4)
        State weight per sample.
    R : ndarray, shape (2, 2)
        Torque weight per sample.
    period : float
        Sampling period T, s.
    Ad : ndarray, shape (4, 4)
        ``e^(A T)``.
    Bd : ndarray, shape (4, 2)
        ZOH input matrix of the actuated torques (zero columns elsewhere).
    Bd_torque : ndarray, shape (4, 2)
        ZOH input matrix of both joint torques (for laws that also use the
        unactuated joint, e.g. an ankle PD beside a hip LQR).
    poles : ndarray, shape (4,), complex
        Eigenvalues z of ``Ad - Bd K`` (dimensionless, z-plane).
    spectral_radius : float
        max |z|: below 1 means asymptotically stable.
    equivalent_poles : ndarray, shape (4,), complex
        ``log(z) / T`` (principal branch), rad/s: the continuous poles with the
        same decay and frequency (compare with :attr:`LQRDesign.poles`); a pole
        on the negative real axis has no continuous twin and maps to the
        Nyquist frequency, imaginary part pi / T.
    riccati_residual : float
        ||Ad'P Ad - P - Ad'P Bd (R + Bd'P Bd)^-1 Bd'P Ad + Q||_F divided by the
        sum of the four terms' norms.
    linear_model : LinearModel
    """

    K: FloatArray
    P: FloatArray
    Q: FloatArray
    R: FloatArray
    period: float
    Ad: FloatArray
    Bd: FloatArray
    Bd_torque: FloatArray
    poles: ComplexArray
    spectral_radius: float
    equivalent_poles: ComplexArray
    riccati_residual: float
    linear_model: LinearModel


def dlqr(
    model: LinearModel, period: float, *, Q: ArrayLike | None = None, R: ArrayLike | None = None
) -> DiscreteLQRDesign:
    """Discrete LQR for ``model`` sampled at ``period`` with zero-order hold.

    Parameters
    ----------
    model : LinearModel
        The continuous plant, from :func:`biped_balance.model.linearize.linearize`.
    period : float
        Controller period T, s (e.g. NAO's DCM cycle, 0.01 s).
    Q : array_like, optional, keyword-only
        State weight per sample: scalar, 4 diagonal entries or 4x4; default I.
    R : array_like, optional, keyword-only
        Torque weight per sample: scalar, 2 diagonal entries or 2x2; default
        1e-11 I.  Only the block of the actuated joints is used.

    Returns
    -------
    DiscreteLQRDesign
        The gain ``K`` (2, 4), the DARE solution, the sampled matrices and poles.

    Notes
    -----
    The per-sample cost ``sum x'Qx + u'Ru`` is the continuous cost divided by
    T to first order, so with the same Q, R the gain tends to :func:`lqr`'s
    as T -> 0 (the difference is O(T)).

    Raises
    ------
    DesignError
        Malformed weights, a non-positive period or an unstabilisable sampled plant.
    """
    w = actuated_weights(model, Q, R)
    Qm, Rm, act, Ra = w.Q, w.R, w.actuated, w.R_actuated
    Ka, P, Ad, Bda = dlqr_gain(model.A, model.B[:, act], Qm, Ra, period=period)
    K = np.zeros((2, 4))
    K[act] = Ka
    _, Bd_torque = zoh(model.A, model.B_torque, period)
    Bd = np.zeros((4, 2))
    Bd[:, act] = Bda
    poles = np.linalg.eigvals(Ad - Bda @ Ka).astype(complex)
    residual = np.linalg.norm(_dare_residual(Ad, Bda, Qm, Ra, P)) / _dare_terms_norm(Ad, Bda, Qm, Ra, P)
    return DiscreteLQRDesign(
        K=K,
        P=P,
        Q=Qm,
        R=Rm,
        period=float(period),
        Ad=Ad,
        Bd=Bd,
        Bd_torque=Bd_torque,
        poles=poles,
        spectral_radius=float(np.abs(poles).max()),
        equivalent_poles=np.log(poles) / period,
        riccati_residual=float(residual),
        linear_model=model,
    )


def discrete_controller(
    model: LinearModel,
    period: float,
    *,
    Q: ArrayLike | None = None,
    R: ArrayLike | None = None,
    torque_limit: ArrayLike | None = None,
    velocity_limit: ArrayLike | None = None,
) -> Controller:
    """``u_k = -K_d x_k`` from :func:`dlqr`, optionally saturated (N·m, rad/s per joint).

    The same :class:`Controller` type as the continuous designs (name
    ``"dlqr"``); run it with a controller period equal to ``period``.

    Parameters
    ----------
    model : LinearModel
        The continuous plant.
    period : float
        Controller period, s.
    Q : array_like, optional, keyword-only
        State weight per sample (see :func:`dlqr`).
    R : array_like, optional, keyword-only
        Torque weight per sample (see :func:`dlqr`).
    torque_limit : array_like, optional, keyword-only
        Saturation per joint, N·m (scalar or 2 values); None: none.
    velocity_limit : array_like, optional, keyword-only
        Velocity limit per joint, rad/s; None: none.

    Returns
    -------
    Controller
        Named ``"dlqr"``.
    """
    design = dlqr(model, period, Q=Q, R=R)
    return Controller(
        K=design.K,
        u0=np.zeros(2),
        torque_limit=joint_limits(torque_limit),
        name="dlqr",
        velocity_limit=joint_limits(velocity_limit),
    )

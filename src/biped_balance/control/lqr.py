"""Continuous-time LQR (eqs 17-24): one design, its Riccati refinement, and many designs at once."""

from __future__ import annotations

import itertools
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from biped_balance.control.analysis import (
    DesignError,
    is_controllable,
    spectral_measures,
    unstabilisable_modes,
    weight_matrix,
)
from biped_balance.model.dynamics import ComplexArray, FloatArray
from biped_balance.model.linearize import LinearModel

__all__ = [
    "PAPER_Q",
    "PAPER_R",
    "PAPER_R_SCALE",
    "ActuatedWeights",
    "LQRDesign",
    "actuated_weights",
    "lqr",
    "lqr_batch",
    "lqr_gains",
]

PAPER_Q = np.eye(4)
"""Q of eq (23)."""
PAPER_R_SCALE = 10e-12
"""The r of eq (23)'s R = r I, "(10e-12)" = 1e-11 as printed, (N·m)^-2."""
PAPER_R = PAPER_R_SCALE * np.eye(2)
"""R of eq (23), 1e-11 I."""


@dataclass(frozen=True, eq=False)
class ActuatedWeights:
    """Checked LQR weights of :func:`actuated_weights`.

    Attributes
    ----------
    Q : ndarray, shape (4, 4)
        State weight, positive semi-definite.
    R : ndarray, shape (2, 2)
        Torque weight on both joints.
    actuated : ndarray of int, shape (k,)
        Indices of the actuated joints (0 ankle, 1 hip).
    R_actuated : ndarray, shape (k, k)
        ``R``'s block on the actuated joints, positive definite.
    """

    Q: FloatArray
    R: FloatArray
    actuated: NDArray[np.intp]
    R_actuated: FloatArray


def actuated_weights(model: LinearModel, Q: ArrayLike | None, R: ArrayLike | None) -> ActuatedWeights:
    """Checked Q and R (paper defaults when None) and R's block on the actuated joints of ``model``.

    Parameters
    ----------
    model : LinearModel
        The plant (its ``B_N`` says which joints are actuated).
    Q : array_like or None
        State weight (scalar, 4 diagonal entries or 4x4); None: I.
    R : array_like or None
        Torque weight (scalar, 2 diagonal entries or 2x2), (N·m)^-2; None: 1e-11 I.

    Returns
    -------
    ActuatedWeights
        ``Q`` (4, 4), ``R`` (2, 2), the actuated joint indices and R's block on them.

    Raises
    ------
    DesignError
        If Q is not positive semi-definite or R not positive definite on the actuated joints.
    """
    Qm = weight_matrix(PAPER_Q if Q is None else Q, 4, "Q")
    Rm = weight_matrix(PAPER_R if R is None else R, 2, "R")
    if np.linalg.eigvalsh(Qm).min() < -1e-12 * max(1.0, np.abs(Qm).max()):
        raise DesignError("Q must be positive semi-definite")
    act = np.flatnonzero(np.diag(model.B_N))
    Ra = Rm[np.ix_(act, act)]
    if np.linalg.eigvalsh(Ra).min() <= 0:
        raise DesignError("R must be positive definite on the actuated joints")
    return ActuatedWeights(Q=Qm, R=Rm, actuated=act, R_actuated=Ra)


def _riccati_residual(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray) -> FloatArray:
    return A.T @ P + P @ A + Q - P @ B @ np.linalg.solve(R, B.T @ P)


def _refine_riccati(
    A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray, *, iterations: int = 4
) -> FloatArray:
    """Newton-Kleinman steps from scipy's solution.

    With the paper's R = 1e-11 the Riccati equation is badly scaled and the
    Schur solution keeps a residual of ~1e-6 relative to its terms; each
    Newton step (a Lyapunov solve) squares that error while it decreases.
    """
    best = P
    best_res = np.linalg.norm(_riccati_residual(A, B, Q, R, P))
    for _ in range(iterations):
        K = np.linalg.solve(R, B.T @ best)
        Acl = A - B @ K
        if np.linalg.eigvals(Acl).real.max() >= 0:
            break
        candidate = scipy.linalg.solve_continuous_lyapunov(Acl.T, -(Q + K.T @ R @ K))
        candidate = 0.5 * (candidate + candidate.T)
        res = np.linalg.norm(_riccati_residual(A, B, Q, R, candidate))
        if not res < best_res:
            break
        best, best_res = candidate, res
    return best


@dataclass(frozen=True, eq=False)
class LQRDesign:
    """Result of :func:`lqr`.

    Attributes
    ----------
    K : ndarray, shape (2, 4)
        Gain of ``u = -K x`` (eq 21); rows of unactuated joints are zero.
    P : ndarray, shape (4, 4)
        Stabilising solution of the Riccati equation (19).
    Q : ndarray, shape (4, 4)
    R : ndarray, shape (2, 2)
    poles : ndarray, shape (4,), complex
        Eigenvalues of A - B K (eq 24), rad/s.  With cheap control (the
        paper's R = 1e-11, |K| ~ 1e7) the slow poles carry a relative error of
        ~1e-4 from the conditioning of A - B K (checked against a 60-digit
        Riccati solution: -1.000132 for an exact -1).
    spectral_radius : float
        max |λ| (the paper's measure), rad/s.
    spectral_abscissa : float
        max Re λ, rad/s: negative means asymptotically stable.
    damping_ratios : ndarray, shape (4,)
    controllable : bool
        Rank test on (A, B) with the actuated columns.
    riccati_residual : float
        ||A'P + PA + Q - P B R^-1 B' P||_F divided by the sum of the four
        terms' norms (a scale-free relative residual).
    linear_model : LinearModel
    """

    K: FloatArray
    P: FloatArray
    Q: FloatArray
    R: FloatArray
    poles: ComplexArray
    spectral_radius: float
    spectral_abscissa: float
    damping_ratios: FloatArray
    controllable: bool
    riccati_residual: float
    linear_model: LinearModel


def lqr(model: LinearModel, *, Q: ArrayLike | None = None, R: ArrayLike | None = None) -> LQRDesign:
    """Infinite-horizon LQR for ``model`` (eqs 17-22).

    Parameters
    ----------
    model : LinearModel
        From :func:`biped_balance.model.linearize.linearize`.
    Q : array_like, optional, keyword-only
        State weight: scalar, 4 diagonal entries or 4x4; default I (eq 23).
    R : array_like, optional, keyword-only
        Torque weight: scalar, 2 diagonal entries or 2x2; default 1e-11 I
        (eq 23).  Only the block of the actuated joints is used, so an
        unactuated joint never receives torque.

    Returns
    -------
    LQRDesign
        Gain ``K`` (2, 4; zero rows for unactuated joints), Riccati solution,
        closed-loop poles and their measures.

    Raises
    ------
    DesignError
        If the weights are malformed or (A, B) is not stabilisable.

    Examples
    --------
    The paper's design (Q = I, R = 1e-11 I, hip actuation): large hip gains,
    no ankle torque.

    >>> from biped_balance import linearize, preset
    >>> design = lqr(linearize(preset("nao")))
    >>> design.K[0]
    array([0., 0., 0., 0.])
    >>> print(f"{design.K[1, 0]:.4g} N·m/rad, abscissa {design.spectral_abscissa:.3f} 1/s")
    1.409e+07 N·m/rad, abscissa -1.000 1/s
    """
    w = actuated_weights(model, Q, R)
    Qm, Rm, act, Ra = w.Q, w.R, w.actuated, w.R_actuated
    A, Ba = model.A, model.B[:, act]
    lam, stuck = unstabilisable_modes(A, Ba)
    if stuck.any():
        modes = ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in lam[stuck])
        raise DesignError(
            f"(A, B) is not stabilisable for model={model.model}, actuation={model.actuation}: "
            f"unstable mode(s) {modes} cannot be moved"
        )
    try:
        P = scipy.linalg.solve_continuous_are(A, Ba, Qm, Ra)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"the Riccati equation has no stabilising solution: {exc}") from None
    P = _refine_riccati(A, Ba, Qm, Ra, P)
    Ka = np.linalg.solve(Ra, Ba.T @ P)
    K = np.zeros((2, 4))
    K[act] = Ka
    residual = _riccati_residual(A, Ba, Qm, Ra, P)
    poles = np.linalg.eigvals(A - Ba @ Ka).astype(complex)
    radius, abscissa, damping = spectral_measures(poles)
    return LQRDesign(
        K=K,
        P=P,
        Q=Qm,
        R=Rm,
        poles=poles,
        spectral_radius=radius,
        spectral_abscissa=abscissa,
        damping_ratios=damping,
        controllable=is_controllable(A, Ba),
        riccati_residual=float(
            np.linalg.norm(residual) / sum(np.linalg.norm(term) for term in (A.T @ P, P @ A, Qm, P @ Ba @ Ka))
        ),
        linear_model=model,
    )


def lqr_gains(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, *, newton_steps: int = 2
) -> tuple[FloatArray, FloatArray]:
    """LQR for a batch of systems at once: gains K (N, m, n) and Riccati solutions P (N, n, n).

    The stable invariant subspace of each Hamiltonian
    ``[[A, -B R^-1 B'], [-Q, -A']]`` (one batched eigendecomposition) gives
    ``P = X2 X1^-1``; ``newton_steps`` Newton-Kleinman steps (batched Lyapunov
    solves in Kronecker form) then polish it to the accuracy of
    :func:`scipy.linalg.solve_continuous_are`.

    Parameters
    ----------
    A : array_like, shape (N, n, n)
        State matrices.
    B : array_like, shape (N, n, m)
        Input matrices.
    Q : array_like, shape (n, n) or (N, n, n)
        State weights, positive semi-definite.
    R : array_like, shape (m, m) or (N, m, m)
        Input weights, positive definite.
    newton_steps : int, keyword-only
        Newton-Kleinman refinement steps.

    Returns
    -------
    K : ndarray, shape (N, m, n)
        Gains ``R^-1 B' P``.
    P : ndarray, shape (N, n, n)
        Stabilising Riccati solutions.

    Raises
    ------
    DesignError
        If some system has no stabilising solution (the failing indices are named).
    """
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    N, n, _ = A.shape
    m = B.shape[2]
    Q = np.broadcast_to(np.asarray(Q, dtype=np.float64), (N, n, n))
    R = np.broadcast_to(np.asarray(R, dtype=np.float64), (N, m, m))
    workers = min(os.cpu_count() or 1, max(N // 512, 1))
    if workers > 1:
        # numpy's batched LAPACK calls release the GIL: split the batch over the cores.
        bounds = np.linspace(0, N, workers + 1).astype(int)
        with ThreadPoolExecutor(workers) as pool:
            parts = list(
                pool.map(
                    lambda ab: _lqr_gains(
                        A[ab[0] : ab[1]], B[ab[0] : ab[1]], Q[ab[0] : ab[1]], R[ab[0] : ab[1]], newton_steps
                    ),
                    itertools.pairwise(bounds),
                )
            )
        return np.concatenate([k for k, _ in parts]), np.concatenate([p for _, p in parts])
    return _lqr_gains(A, B, Q, R, newton_steps)


def _lqr_gains(
    A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, newton_steps: int
) -> tuple[FloatArray, FloatArray]:
    N, n, _ = A.shape
    # A near-marginal uncontrollable mode would pass the eigenvalue test by rounding
    # (a defective pair moves by ~sqrt(eps)), so test stabilisability first.
    bad = np.flatnonzero(unstabilisable_modes(A, B)[1].any(axis=1))
    if bad.size:
        raise DesignError(f"not stabilisable: system(s) {bad[:10].tolist()}")
    Rinv_Bt = np.linalg.solve(R, np.swapaxes(B, 1, 2))  # (N, m, n)
    S = B @ Rinv_Bt
    H = np.block([[A, -S], [-Q, -np.swapaxes(A, 1, 2)]])
    w, V = np.linalg.eig(H)
    order = np.argsort(w.real, axis=1)[:, :n]
    stable = np.take_along_axis(V, order[:, None, :], axis=2)
    # n eigenvalues with Re < 0 (the Hamiltonian's are symmetric about the imaginary axis)
    bad = np.flatnonzero(np.take_along_axis(w.real, order, axis=1).max(axis=1) >= 0)
    if bad.size:
        raise DesignError(f"no stabilising Riccati solution for system(s) {bad[:10].tolist()}")
    X1, X2 = stable[:, :n], stable[:, n:]
    P = np.real(np.linalg.solve(np.swapaxes(X1, 1, 2), np.swapaxes(X2, 1, 2)).swapaxes(1, 2))
    P = 0.5 * (P + np.swapaxes(P, 1, 2))
    eye = np.eye(n)
    for _ in range(newton_steps):
        K = Rinv_Bt @ P
        Acl_t = np.swapaxes(A - B @ K, 1, 2)
        lyap = (np.einsum("nij,kl->nikjl", Acl_t, eye) + np.einsum("ij,nkl->nikjl", eye, Acl_t)).reshape(
            N, n * n, n * n
        )
        rhs = -(Q + np.swapaxes(K, 1, 2) @ R @ K).reshape(N, n * n, 1)
        P = np.linalg.solve(lyap, rhs).reshape(N, n, n)
        P = 0.5 * (P + np.swapaxes(P, 1, 2))
    return Rinv_Bt @ P, P


def lqr_batch(
    models: list[LinearModel], *, Q: ArrayLike | None = None, R: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray]:
    """:func:`lqr` for many models of one actuation at once: K (N, 2, 4) and P (N, 4, 4).

    No per-model stabilisability report (a failing model raises
    :class:`DesignError` with its index); use :func:`lqr` for one design.

    Parameters
    ----------
    models : list of LinearModel
        Models of one actuation.
    Q : array_like, optional, keyword-only
        State weight for all (see :func:`lqr`).
    R : array_like, optional, keyword-only
        Torque weight for all (see :func:`lqr`).

    Returns
    -------
    K : ndarray, shape (N, 2, 4)
        Gains, zero rows for the unactuated joints, N·m per unit of the state.
    P : ndarray, shape (N, 4, 4)
        Riccati solutions (actuated block).

    Raises
    ------
    DesignError
        No models, mixed actuations, bad weights or an unstabilisable model.
    """
    if not models:
        raise DesignError("lqr_batch needs at least one model")
    act = np.flatnonzero(np.diag(models[0].B_N))
    if any(not np.array_equal(np.flatnonzero(np.diag(m.B_N)), act) for m in models):
        raise DesignError("lqr_batch needs models of one actuation")
    Qm = weight_matrix(PAPER_Q if Q is None else Q, 4, "Q")
    Rm = weight_matrix(PAPER_R if R is None else R, 2, "R")[np.ix_(act, act)]
    A = np.stack([m.A for m in models])
    B = np.stack([m.B[:, act] for m in models])
    Ka, P = lqr_gains(A, B, Qm, Rm)
    K = np.zeros((len(models), 2, 4))
    K[:, act] = Ka
    return K, P

"""Linear analysis of a plant and its closed loop: controllability, stabilisability, spectra.

One PBH test (:func:`unstabilisable_modes`) serves the continuous designs
(modes with Re λ >= 0), the sampled ones (modes with |z| >= 1) and the batched
designs; :func:`closed_loop_matrix` and :func:`spectral_measures` give the
measures of the continuous loop, :func:`zoh`, :func:`sampled_closed_loop_matrix`
and :func:`sampled_abscissa` those of a law held over a controller period, and
:func:`loop_spectrum` the one that applies, which sweeps and tuning report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_balance.model.dynamics import ComplexArray, FloatArray
from biped_balance.model.linearize import LinearModel

if TYPE_CHECKING:  # the law imports DesignError from here
    from biped_balance.control.law import Controller

__all__ = [
    "DesignError",
    "LoopSpectrum",
    "closed_loop_matrix",
    "controllability_matrix",
    "is_controllable",
    "is_stabilisable",
    "loop_spectrum",
    "sampled_abscissa",
    "sampled_closed_loop_matrix",
    "spectral_measures",
    "unstabilisable_modes",
    "weight_matrix",
    "zoh",
]

PBH_TOL = 1e-9
"""Relative singular-value threshold of the PBH test, and the margin of "unstable"."""


class DesignError(ValueError):
    """A control design is impossible for the given model or weights."""


def weight_matrix(value: ArrayLike, n: int, name: str) -> FloatArray:
    """Build a symmetric n×n weight from a scalar, a diagonal (n,) or a matrix (n, n).

    Parameters
    ----------
    value : array_like
        A scalar (times the identity), ``n`` diagonal entries, or an ``(n, n)`` matrix.
    n : int
        Size of the weight.
    name : str
        Name in error messages (``"Q"``, ``"R"``).

    Returns
    -------
    ndarray, shape (n, n)
        The symmetric weight.

    Raises
    ------
    DesignError
        For another shape, a value that is not finite, or an asymmetric matrix.
    """
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.shape == (n,):
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise DesignError(f"{name} must be a scalar, {n} diagonal entries or an {n}x{n} matrix (got shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise DesignError(f"{name} must be finite")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        raise DesignError(f"{name} must be symmetric")
    return arr


def controllability_matrix(A: ArrayLike, B: ArrayLike) -> FloatArray:
    """[B, AB, A²B, …], shape (n, n·m).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.

    Returns
    -------
    ndarray, shape (n, n m)
        The controllability matrix.
    """
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    blocks = [B]
    for _ in range(A.shape[0] - 1):
        blocks.append(A @ blocks[-1])
    return np.hstack(blocks)


def is_controllable(A: ArrayLike, B: ArrayLike) -> bool:
    """Rank test of the controllability matrix (column-scaled to tame its range).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.

    Returns
    -------
    bool
        The controllability matrix has full rank ``n``.
    """
    ctrb = controllability_matrix(A, B)
    norms = np.linalg.norm(ctrb, axis=0)
    keep = norms > 0
    if not np.any(keep):
        return False
    scaled = ctrb[:, keep] / norms[keep]
    return bool(np.linalg.matrix_rank(scaled) == np.asarray(A).shape[0])


def unstabilisable_modes(
    A: ArrayLike, B: ArrayLike, *, discrete: bool = False
) -> tuple[ComplexArray, NDArray[np.bool_]]:
    """PBH test of every mode that needs moving, for one system or a batch.

    A mode λ of ``A`` needs moving if ``Re λ >= 0`` (continuous time) or
    ``|λ| >= 1`` (``discrete``, the z-plane), each with a margin of 1e-9; it
    cannot be moved if ``[λI - A, B]`` loses rank (smallest singular value
    below 1e-9 of the largest, or of 1).

    Parameters
    ----------
    A : array_like, shape (..., n, n)
        State matrices.
    B : array_like, shape (..., n, m)
        Input matrices.
    discrete : bool, keyword-only
        Test the unit disc instead of the left half-plane.

    Returns
    -------
    eigenvalues : ndarray (..., n), complex
        The modes of ``A``.
    stuck : ndarray (..., n), bool
        True for a mode that needs moving and cannot be moved by ``B``.
    """
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    n = A.shape[-1]
    lam = np.linalg.eigvals(A).astype(complex)
    needs = np.abs(lam) >= 1.0 - PBH_TOL if discrete else lam.real >= -PBH_TOL
    idx = np.nonzero(needs)  # only the modes that need moving
    pencil = lam[idx][:, None, None] * np.eye(n) - A[idx[:-1]]
    Bi = np.broadcast_to(B[idx[:-1]], (*pencil.shape[:-1], B.shape[-1]))
    full = np.concatenate([pencil, Bi.astype(complex)], axis=-1)  # (M, n, n + m)
    stuck = np.zeros(lam.shape, dtype=bool)
    if full.shape[0]:
        sv = np.linalg.svd(full, compute_uv=False)
        stuck[idx] = sv[:, -1] <= PBH_TOL * np.maximum(sv[:, 0], 1.0)
    return lam, stuck


def is_stabilisable(A: ArrayLike, B: ArrayLike) -> bool:
    """PBH test: every mode with Re(λ) >= 0 is controllable.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.

    Returns
    -------
    bool
        No unstable mode is uncontrollable.
    """
    return not unstabilisable_modes(A, B)[1].any()


def spectral_measures(poles: ArrayLike) -> tuple[float, float, FloatArray]:
    """Spectral radius max|λ|, spectral abscissa max Re λ, damping ratios -Re λ / |λ|.

    Parameters
    ----------
    poles : array_like, shape (n,)
        Continuous-time poles, 1/s (complex).

    Returns
    -------
    radius : float
        max |λ|, 1/s.
    abscissa : float
        max Re λ, 1/s.
    damping : ndarray, shape (n,)
        ``-Re λ / |λ|`` per pole (1 for a pole at 0).
    """
    poles = np.asarray(poles, dtype=complex)
    mags = np.abs(poles)
    damping = np.where(mags > 0, -poles.real / np.where(mags > 0, mags, 1.0), 1.0)
    return float(mags.max()), float(poles.real.max()), damping


def closed_loop_matrix(model: LinearModel, controller: Controller) -> FloatArray:
    """``A - B_torque K`` of a controller on a linear plant (saturation ignored), (4, 4).

    Parameters
    ----------
    model : LinearModel
        The plant.
    controller : Controller
        The law ``u = u0 - K x``.

    Returns
    -------
    ndarray, shape (4, 4)
        The closed-loop state matrix, 1/s.
    """
    return model.A - model.B_torque @ controller.K


def zoh(A: ArrayLike, B: ArrayLike, period: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretisation ``Ad = e^(A T)``, ``Bd = ∫_0^T e^(A s) ds B``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix, 1/s.
    B : array_like, shape (n, m)
        Input matrix.
    period : float
        Sampling period T, s (> 0).

    Returns
    -------
    Ad : ndarray, shape (n, n)
        State transition over one period.
    Bd : ndarray, shape (n, m)
        Input matrix of the held input.

    Raises
    ------
    DesignError
        If ``period`` is not finite and > 0.
    """
    if not (math.isfinite(period) and period > 0):
        raise DesignError(f"period must be finite and > 0 s (got {period})")
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    n, m = B.shape
    import scipy.signal  # lazily: importing scipy.signal costs ~1 s, most commands never need it

    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(n), np.zeros((n, m))), period, method="zoh")
    return np.asarray(Ad, dtype=np.float64), np.asarray(Bd, dtype=np.float64)


def sampled_closed_loop_matrix(model: LinearModel, controller: Controller, period: float) -> FloatArray:
    """``Phi - Gamma K``: one period of the plant under the law held with zero-order hold, (4, 4).

    ``Phi, Gamma = zoh(A, B_torque, period)``; the sampled state obeys
    ``x_{k+1} = (Phi - Gamma K) x_k`` (saturation ignored).

    Parameters
    ----------
    model : LinearModel
        The plant.
    controller : Controller
        The law ``u = u0 - K x``, held over each period.
    period : float
        Controller period, s.

    Returns
    -------
    ndarray, shape (4, 4)
        ``Phi - Gamma K``.
    """
    Phi, Gamma = zoh(model.A, model.B_torque, period)
    return Phi - Gamma @ controller.K


def sampled_abscissa(z: ArrayLike, period: float) -> float:
    """``max log|z| / T`` of the z-plane poles of a loop sampled every ``period`` s, rad/s.

    The sampled loop's counterpart of the spectral abscissa: for ``z = e^(λT)``
    it is ``Re λ`` exactly, and it is negative iff every ``|z| < 1``.  A pole at
    ``z = 0`` (a deadbeat mode) counts as ``-inf``.

    Parameters
    ----------
    z : array_like
        z-plane poles of the sampled loop (complex).
    period : float
        Sampling period, s (> 0).

    Returns
    -------
    float
        ``max log|z| / period``, 1/s (``-inf`` if every pole is at 0).

    Raises
    ------
    DesignError
        If ``period`` is not finite and > 0.
    """
    if not (math.isfinite(period) and period > 0):
        raise DesignError(f"period must be finite and > 0 s (got {period})")
    with np.errstate(divide="ignore"):  # log 0 = -inf: a deadbeat mode decays at once
        return float(np.log(np.abs(np.asarray(z, dtype=complex))).max() / period)


@dataclass(frozen=True)
class LoopSpectrum:
    """Spectral measures of a controller on a linear plant (:func:`loop_spectrum`).

    Attributes
    ----------
    spectral_radius : float
        max |λ| of ``A - B_torque K``, rad/s (the paper's measure, continuous).
    continuous_abscissa : float
        max Re λ of ``A - B_torque K``, rad/s.
    period : float or None
        Controller period with zero-order hold, s (None: continuous control).
    sampled_abscissa : float or None
        ``max log|z| / T`` of ``Phi - Gamma K`` at ``period``, rad/s (None without a period).
    sampled_radius : float or None
        max |z| of ``Phi - Gamma K`` (dimensionless; below 1 is stable).
    """

    spectral_radius: float
    continuous_abscissa: float
    period: float | None = None
    sampled_abscissa: float | None = None
    sampled_radius: float | None = None

    @property
    def spectral_abscissa(self) -> float:
        """The abscissa that decides stability: the sampled loop's with a period, else the continuous one, rad/s."""
        return self.continuous_abscissa if self.sampled_abscissa is None else self.sampled_abscissa


def loop_spectrum(model: LinearModel, controller: Controller, *, period: float | None = None) -> LoopSpectrum:
    """The continuous loop's spectral radius and abscissa and, with ``period``, the sampled loop's.

    A gain that is stable in continuous time can be unstable when held over a
    period (the paper's R = 1e-11 design at 10 ms: |z| ~ 1e5), so with a
    controller period the sampled measure is the one to constrain.

    Parameters
    ----------
    model : LinearModel
        The plant.
    controller : Controller
        The law ``u = u0 - K x`` (saturation ignored).
    period : float or None, keyword-only
        Controller period, s; None: the continuous loop only.

    Returns
    -------
    LoopSpectrum
        Continuous radius and abscissa, and with ``period`` the sampled ones.
    """
    radius, abscissa, _ = spectral_measures(np.linalg.eigvals(closed_loop_matrix(model, controller)))
    if period is None:
        return LoopSpectrum(spectral_radius=radius, continuous_abscissa=abscissa)
    z = np.linalg.eigvals(sampled_closed_loop_matrix(model, controller, period))
    return LoopSpectrum(
        spectral_radius=radius,
        continuous_abscissa=abscissa,
        period=float(period),
        sampled_abscissa=sampled_abscissa(z, period),
        sampled_radius=float(np.abs(z).max()),
    )

"""A continuous strategy design redone for a controller sampled with zero-order hold.

The LQR rows of a strategy's gain are redesigned by discrete LQR on the
sampled plant with the design's own Q and R per sample; PD rows and the
ankle strategy's hip servo are kept.  Works on anything shaped like a design
record (:class:`StrategyDesign`, e.g. :class:`biped_balance.io.designs.ControllerDesign`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Protocol

import numpy as np

from biped_balance.control.analysis import DesignError
from biped_balance.control.dlqr import dlqr, dlqr_gain
from biped_balance.control.law import Controller
from biped_balance.control.lqr import lqr
from biped_balance.control.strategies import LQR_ACTUATION, Strategy, locked_hip_gain, locked_hip_plant
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.linearize import linearize
from biped_balance.model.params import TwoLinkParams

__all__ = ["GAIN_CONSISTENCY", "StrategyDesign", "discrete_controller_of", "discrete_gain"]

GAIN_CONSISTENCY = 1e-6
"""Relative agreement needed between a design's K and the LQR of its Q, R before a discrete
gain is computed from those weights (a hand-edited K would otherwise be silently replaced)."""


class StrategyDesign(Protocol):
    """What a redesign reads from a design record (the fields of ``ControllerDesign``)."""

    @property
    def name(self) -> str:
        """The design's label."""
        ...

    @property
    def params(self) -> TwoLinkParams:
        """The robot the design was made for."""
        ...

    @property
    def strategy(self) -> Strategy:
        """The balance strategy."""
        ...

    @property
    def controller(self) -> Controller:
        """The continuous-time controller."""
        ...

    @property
    def Q(self) -> tuple[float, float, float, float] | None:
        """Diagonal of the LQR state weight (None: no LQR rows)."""
        ...

    @property
    def R(self) -> float | None:
        """The LQR input weight, R = r I (None: no LQR rows)."""
        ...


def _check_gain(design: StrategyDesign, rows: list[int], cols: list[int], K_c: FloatArray) -> None:
    own = design.controller.K[np.ix_(rows, cols)]
    if not np.allclose(own, K_c, rtol=GAIN_CONSISTENCY, atol=GAIN_CONSISTENCY * np.abs(K_c).max()):
        raise DesignError(
            f"design {design.name!r}: its K is not the LQR of its Q and R on its params, "
            "so no discrete gain can be derived from them"
        )


def discrete_gain(design: StrategyDesign, period: float) -> FloatArray:
    """The gain K_d (2, 4) for the controller sampled every ``period`` s with zero-order hold.

    The LQR rows are redesigned by :func:`biped_balance.control.dlqr.dlqr` on the
    ZOH-sampled linear model with the design's Q and R per sample (for
    ``ankle``, on the sampled locked-hip pendulum); PD rows and the ankle
    strategy's hip servo are kept as they are.  ``K_d -> K`` as
    ``period -> 0`` (first order).

    Parameters
    ----------
    design : StrategyDesign
        A strategy's design with its Q and R.
    period : float
        Controller period, s.

    Returns
    -------
    ndarray, shape (2, 4)
        ``K_d``, N·m per rad and per rad/s.

    Raises
    ------
    DesignError
        If the period is not finite and > 0 s, or the design's K is not the LQR
        of its own Q and R (nothing to redesign from).
    """
    if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
        raise DesignError(f"period must be finite and > 0 s (got {period!r})")
    K = design.controller.K.copy()
    if design.strategy == "pd":
        return K
    if design.Q is None or design.R is None:
        raise DesignError(f"design {design.name!r}: strategy {design.strategy!r} needs its Q and R")
    Q = np.diag(design.Q)
    if design.strategy == "ankle":
        A, B = locked_hip_plant(design.params)
        q = (design.Q[0], design.Q[2])
        _check_gain(design, [0], [0, 2], locked_hip_gain(design.params, q, design.R)[None])
        K_d, *_ = dlqr_gain(A, B, np.diag(q), np.array([[design.R]]), period=period)
        K[0, [0, 2]] = K_d[0]
        return K
    model = linearize(design.params, model="physical", actuation=LQR_ACTUATION[design.strategy])
    rows = [1] if design.strategy == "lqr+pd" else [int(i) for i in np.flatnonzero(np.diag(model.B_N))]
    _check_gain(design, rows, [0, 1, 2, 3], lqr(model, Q=Q, R=design.R).K[rows])
    K[rows] = dlqr(model, period, Q=Q, R=design.R).K[rows]
    return K


def discrete_controller_of(design: StrategyDesign, period: float) -> Controller:
    """``design.controller`` with its gain replaced by :func:`discrete_gain` (limits and u0 kept).

    Parameters
    ----------
    design : StrategyDesign
        A strategy's design.
    period : float
        Controller period, s.

    Returns
    -------
    Controller
        The design's controller with ``K = K_d``.
    """
    return replace(design.controller, K=discrete_gain(design, period))

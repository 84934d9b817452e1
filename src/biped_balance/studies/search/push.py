"""Push recovery: the largest impulse a controller recovers, by simulation, and its capture-point estimate.

A trial is an impulse at t = 0 on the upright robot; it *recovers* when no
failure event (:class:`biped_balance.model.events.Event`) occurs and both angles
are back inside the band before the horizon ends.  Trials of fixed gains run
on the compiled batch kernel (:mod:`biped_balance.sim.kernel`, control held
over each RK4 step), those of a policy (MPC, capture point) on the policy loop
(:func:`biped_balance.sim.policy_loop.run_closed_loop`), at its own period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_balance.control.law import Controller
from biped_balance.control.strategies import StrategySettings
from biped_balance.model.contact import Stance
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.events import OUTCOME_LABELS, outcome_codes
from biped_balance.model.foot import Foot
from biped_balance.model.linearize import linearize
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.model.pushes import Push
from biped_balance.sim.policy_loop import Policy, run_closed_loop

__all__ = ["PushLimit", "lip_push_limit", "push_limits", "push_trials", "recoverable_push"]


def push_trials(
    params: TwoLinkParams | list[TwoLinkParams],
    controller: Controller | Policy | Sequence[Controller | Policy],
    impulses: FloatArray,
    heights: FloatArray,
    settings: StrategySettings,
    *,
    period: float | None = None,
) -> tuple[NDArray[np.int64], FloatArray]:
    """Outcome code and return time per (impulse, height) trial, in one batch.

    Parameters
    ----------
    params, controller : one, or a list with one per trial
        A policy runs one design per batch: the list must then hold the same
        policy object for every trial (it keeps per-member memories itself).
    impulses : ndarray (n,)
        Signed impulses at t = 0, N·s (positive forward).
    heights : ndarray (n,)
        Push heights above the ankle, m.
    settings : StrategySettings
        Horizon, step, band and failure criteria.
    period : float, optional, keyword-only
        Controller period with zero-order hold, s (default: every step for
        fixed gains, its own period for a policy).

    Returns
    -------
    codes : ndarray (n,)
        Index into :data:`biped_balance.model.events.OUTCOME_LABELS`.
    return_time : ndarray (n,)
        s, NaN where the trial did not recover.
    """
    pushes: list[Push | None] = [Push("impulse", float(m), float(h)) for m, h in zip(impulses, heights, strict=True)]
    law: Controller | Policy | list[Controller]
    if isinstance(controller, Sequence):
        if all(isinstance(c, Controller) for c in controller):
            law = [c for c in controller if isinstance(c, Controller)]
        elif all(c is controller[0] for c in controller):
            law = controller[0]
        else:
            raise ParameterError("a policy strategy runs one design per batch")
    else:
        law = controller
    result = run_closed_loop(
        params,
        law,
        np.zeros((len(pushes), 4)),
        duration=settings.duration,
        dt=settings.dt,
        pushes=pushes,
        criteria=settings.criteria,
        band=settings.band,
        period=period,
    )
    return outcome_codes(result.event, result.recovered), np.where(result.recovered, result.return_time, np.nan)


@dataclass(frozen=True)
class PushLimit:
    """The largest recovered impulse in one direction at one height.

    Attributes
    ----------
    height : float
        m above the ankle.
    direction : int
        +1 forward, -1 backward.
    impulse : float
        Largest impulse magnitude that recovered, N·s (0 if none did).
    bracket : tuple of 2 floats
        [recovered, failed] magnitudes around the limit, N·s.
    return_time : float or None
        Recovery time at ``impulse``, s.
    failure : str
        Outcome just above the limit (an :data:`OUTCOME_LABELS` name).
    """

    height: float
    direction: int
    impulse: float
    bracket: tuple[float, float]
    return_time: float | None
    failure: str


def recoverable_push(
    params: TwoLinkParams,
    controller: Controller | Policy,
    heights: ArrayLike,
    *,
    settings: StrategySettings | None = None,
    max_impulse: float = 4.0,
    grid: int = 16,
    refine: int = 12,
    period: float | None = None,
) -> list[PushLimit]:
    """Largest recoverable impulse, forward and backward, at each height.

    A coarse grid of ``grid`` magnitudes in (0, max_impulse] finds the first
    failure in each (height, direction); a second batch of ``refine``
    magnitudes inside that bracket sharpens it.  Both passes run every
    (height, direction) at once in one batch.  The limit is the largest
    magnitude recovered below the first failure (recovery is assumed to be
    monotonic in the magnitude below the limit).

    Parameters
    ----------
    params : TwoLinkParams
        The robot.
    controller : Controller or Policy
        The controller that recovers.
    heights : array_like (nh,)
        Push heights above the ankle, m.
    settings : StrategySettings or None, keyword-only
        Horizon, step, band and failure criteria; None: the defaults.
    max_impulse : float, keyword-only
        Largest magnitude tried, N·s (> 0).
    grid : int, keyword-only
        Magnitudes of the coarse pass (>= 1).
    refine : int, keyword-only
        Magnitudes of the refining pass (>= 1).
    period : float or None, keyword-only
        Controller period with zero-order hold, s (a multiple of ``settings.dt``); None: the
        control is updated every step.

    Returns
    -------
    list of PushLimit
        ``[h0 forward, h0 backward, h1 forward, ...]``.
    """
    return push_limits(
        [params],
        [controller],
        heights,
        settings=settings,
        max_impulse=max_impulse,
        grid=grid,
        refine=refine,
        period=period,
    )[0]


@dataclass
class _Brackets:
    """The search state per (design, height, direction): [lo recovered, hi failed], N·s."""

    lo: FloatArray
    hi: FloatArray
    best_ret: list[float | None]
    failure: list[str]

    def narrow(
        self, codes: NDArray[np.int64], ret: FloatArray, mags: FloatArray, n: int, *, low_from_zero: bool
    ) -> None:
        """Move each bracket to the first failure among its ``n`` trial magnitudes."""
        for c in range(self.lo.size):
            cc, r, m = codes[c * n : (c + 1) * n], ret[c * n : (c + 1) * n], mags[c * n : (c + 1) * n]
            bad = np.flatnonzero(cc != 0)
            if bad.size == 0:
                self.lo[c] = m[-1]
                self.best_ret[c] = float(r[-1])
                continue
            k = int(bad[0])
            self.failure[c] = OUTCOME_LABELS[int(cc[k])]
            if k > 0:
                self.lo[c], self.best_ret[c] = m[k - 1], float(r[k - 1])
            elif low_from_zero:
                self.best_ret[c] = None
            self.hi[c] = m[k]


def push_limits(
    params: Sequence[TwoLinkParams],
    controllers: Sequence[Controller | Policy],
    heights: ArrayLike,
    *,
    settings: StrategySettings | None = None,
    max_impulse: float = 4.0,
    grid: int = 16,
    refine: int = 12,
    period: float | None = None,
) -> list[list[PushLimit]]:
    """:func:`recoverable_push` for many designs at once, all in the same two batches.

    Parameters
    ----------
    params, controllers : sequences of equal length (designs,)
        Design ``i`` is ``controllers[i]`` on ``params[i]`` (a policy: one design only).
    heights : array_like (nh,)
        Push heights above the ankle, m (the same for every design).
    settings : StrategySettings or None, keyword-only
        Horizon, step, band and failure criteria; None: the defaults.
    max_impulse : float, keyword-only
        Largest magnitude tried, N·s (> 0).
    grid : int, keyword-only
        Magnitudes of the coarse pass (>= 1).
    refine : int, keyword-only
        Magnitudes of the refining pass (>= 1).
    period : float, optional, keyword-only
        Controller period with zero-order hold, s (a multiple of ``settings.dt``);
        default: the control is updated every step.

    Returns
    -------
    list (designs,) of list (2 nh,) of PushLimit
        Per design, as :func:`recoverable_push` returns it.
    """
    s = settings or StrategySettings()
    if len(params) != len(controllers):
        raise ParameterError(f"give one controller per parameter set (got {len(controllers)} for {len(params)})")
    if not (math.isfinite(max_impulse) and max_impulse > 0):
        raise ParameterError(f"max_impulse must be finite and > 0 N·s (got {max_impulse})")
    if grid < 1 or refine < 1:
        raise ParameterError(f"grid and refine must be >= 1 (got {grid}, {refine})")
    hs = np.atleast_1d(np.asarray(heights, dtype=np.float64))
    combos = [(i, h, d) for i in range(len(params)) for h in hs for d in (1, -1)]
    nc = len(combos)
    b = _Brackets(lo=np.zeros(nc), hi=np.full(nc, max_impulse), best_ret=[None] * nc, failure=["none"] * nc)
    lo, hi = b.lo, b.hi
    for n, low_from_zero in ((grid, True), (refine, False)):
        fracs = np.arange(1, n + 1) / n
        # A refinement's last point equals the known failure; keep it to re-check the bracket.
        mags = (lo[:, None] + (hi - lo)[:, None] * fracs).ravel()
        signs = np.repeat([d for _, _, d in combos], n)
        heights_rep = np.repeat([h for _, h, _ in combos], n)
        members = np.repeat([i for i, _, _ in combos], n)
        codes, ret = push_trials(
            [params[i] for i in members],
            [controllers[i] for i in members],
            signs * mags,
            heights_rep,
            s,
            period=period,
        )
        b.narrow(codes, ret, mags, n, low_from_zero=low_from_zero)
    limits = [
        PushLimit(
            height=float(h),
            direction=d,
            impulse=float(lo[c]),
            bracket=(float(lo[c]), float(hi[c])),
            return_time=b.best_ret[c],
            failure=b.failure[c],
        )
        for c, (_, h, d) in enumerate(combos)
    ]
    per = 2 * hs.size
    return [limits[i * per : (i + 1) * per] for i in range(len(params))]


def lip_push_limit(
    params: TwoLinkParams, foot: Foot = NAO_FOOT, stance: Stance | None = None, *, height: float | None = None
) -> tuple[float, float]:
    """Capture-point estimate of the largest impulse (forward, backward), N·s.

    The CoM is a linear inverted pendulum of height ``z`` above the sole,
    ``ω = sqrt(g / z)``, and recovers while its capture point ``v / ω`` stays
    within the toe (heel).  ``v`` is the CoM velocity the impulse ``P`` gives:
    ``P / M`` for a point mass pushed at its CoM (``height=None``), or, for a
    rigid body with the hip locked pushed at ``height`` above the ankle,
    ``P h c / I`` with ``c`` the CoM height above the ankle and ``I`` the
    inertia about the ankle.

    Parameters
    ----------
    params : TwoLinkParams
        The robot.
    foot : Foot
        The support foot (its toe, heel and sole height, m); default NAO's.
    stance : Stance or None
        Where the ankle stands on the foot; None: the default stance.
    height : float or None, keyword-only
        Push height above the ankle, m, within (0, l1 + l2]; None: a point mass pushed at its CoM.

    Returns
    -------
    forward, backward : float
        The largest impulse magnitudes, N·s, forward (capture point at the toe) and backward
        (at the heel).

    Raises
    ------
    ParameterError
        When ``height`` is off the robot.
    """
    back, front = (stance or Stance()).support_interval(foot)
    mass = params.m1 + params.m2
    c = params.com_height
    omega = math.sqrt(params.g / (c + foot.sole_height))
    if height is None:
        per_velocity = mass
    else:
        if not 0 < height <= params.l1 + params.l2:
            raise ParameterError(f"height must be within (0, l1 + l2] m (got {height})")
        inertia = float(linearize(params).M[0, 0])
        per_velocity = inertia / (height * c)
    return per_velocity * omega * front, per_velocity * omega * (-back)

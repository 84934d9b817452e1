"""Which strategy a push needs: the in-place limits, and the strategy-selection map over impulse and height.

The map takes the form of the push-recovery diagrams of the biomechanics
literature (Maki and McIlroy, "The role of limb movements in maintaining
upright stance: the 'change-in-support' strategy", Phys. Ther. 77(5), 1997;
Stephens, "Humanoid push recovery", Humanoids 2007): each (impulse, height)
gets the least strategy that recovers it.  The in-place limits are the
largest pushes that the toolkit's controllers recover on the nonlinear
two-link model (simulated, :func:`in_place_limits`: the LQR ``ankle``
strategy; for ankle+hip the best of ``combined`` and ``mpc``), the stepping
limits the pendulum's closed forms (:mod:`biped_balance.model.lip`).
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from tqdm import tqdm

from biped_balance.control.strategies import POLICY_STRATEGIES, Strategy, StrategySettings, strategy_law
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.foot import Foot
from biped_balance.model.lip import NAO_STEPS, StepLimits, Support, stepping_limits
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.studies.search.push import PushLimit, recoverable_push

__all__ = [
    "ANKLE_HIP_STRATEGIES",
    "STRATEGY_CLASSES",
    "InPlaceLimits",
    "SelectionMap",
    "in_place_limits",
    "selection_map",
]

ANKLE_HIP_STRATEGIES: tuple[Strategy, ...] = ("combined", "mpc")
"""The ankle+hip strategies whose best recovered push per height is the map's ankle+hip limit."""
STRATEGY_CLASSES: tuple[str, ...] = ("ankle", "ankle+hip", "one step", "two steps", "more steps", "fall")
"""The regions of the strategy-selection map, from the smallest push up."""


@dataclass(frozen=True)
class InPlaceLimits:
    """Largest pushes recovered without a step, per height (from :func:`biped_balance.studies.search.push.push_limits`).

    Attributes
    ----------
    heights : tuple of float
        m above the ankle, increasing.
    ankle, ankle_hip : tuple of float
        Largest recovered impulse magnitude per height, N·s, by the ankle
        strategy and by ankle and hip together.
    direction : int
        +1 forward, -1 backward.
    source : str
        Which controllers or bounds gave them.
    """

    heights: tuple[float, ...]
    ankle: tuple[float, ...]
    ankle_hip: tuple[float, ...]
    direction: int
    source: str

    def __post_init__(self) -> None:
        n = len(self.heights)
        if n == 0 or len(self.ankle) != n or len(self.ankle_hip) != n:
            raise ParameterError("heights, ankle and ankle_hip must be non-empty and of equal length")
        if any(b <= a for a, b in zip(self.heights, self.heights[1:], strict=False)):
            raise ParameterError("heights must increase")


@dataclass(frozen=True, eq=False)
class SelectionMap:
    """The strategy each push needs, over a grid of impulse and height.

    Attributes
    ----------
    direction : int
    impulses : ndarray (ni,)
        Impulse magnitudes, N·s.
    heights : ndarray (nh,)
        m above the ankle.
    classes : ndarray (nh, ni) of int
        Index into :data:`STRATEGY_CLASSES` (the least that recovers the push).
    thresholds : ndarray (nh, 5)
        Upper impulse of each class but ``"fall"`` per height, N·s: ankle,
        ankle+hip (at least ankle), one step, two steps, unlimited steps (each
        at least the one before: a robot that recovers in place need not step).
    """

    direction: int
    impulses: FloatArray
    heights: FloatArray
    classes: NDArray[np.int64]
    thresholds: FloatArray


def selection_map(
    params: TwoLinkParams,
    in_place: InPlaceLimits,
    impulses: ArrayLike,
    *,
    support: Support = "foot+torque",
    steps: StepLimits = NAO_STEPS,
    foot: Foot = NAO_FOOT,
) -> SelectionMap:
    """Classify each (impulse, height) of the grid by the strategy it needs (least first).

    Heights are those of ``in_place``; the step limits at each come from
    :func:`stepping_limits` (the pendulum's closed forms), the in-place limits
    from ``in_place`` (simulated controllers or optimised bounds).  A class's
    region is empty where an earlier one already reaches further.

    Parameters
    ----------
    params : TwoLinkParams
        The robot.
    in_place : InPlaceLimits
        The in-place limits of one direction; its heights are the map's.
    impulses : array_like (ni,)
        Impulse magnitudes, N·s (>= 0).
    support : {"point", "foot", "foot+torque"}, keyword-only
        The stance foot's CoP reach in the stepping limits.
    steps : StepLimits, keyword-only
        How far and how fast the robot steps; default NAO's.
    foot : Foot, keyword-only
        The support foot; default NAO's.

    Returns
    -------
    SelectionMap
        The class of each (height, impulse), shape (nh, ni), and the thresholds per height.

    Raises
    ------
    ParameterError
        When ``impulses`` is not a non-empty 1-D array of magnitudes >= 0.
    """
    imp = np.asarray(impulses, dtype=np.float64)
    if imp.ndim != 1 or imp.size == 0 or np.any(imp < 0):
        raise ParameterError("impulses must be a non-empty 1-D array of magnitudes >= 0 N·s")
    hs = np.asarray(in_place.heights, dtype=np.float64)
    lims = [
        s
        for s in stepping_limits(params, hs, support=support, steps=steps, foot=foot)
        if s.direction == in_place.direction
    ]
    ankle = np.asarray(in_place.ankle, dtype=np.float64)
    hip = np.maximum(ankle, np.asarray(in_place.ankle_hip, dtype=np.float64))
    stepped = np.array([s.stepping for s in lims])  # (nh, 3): one, two, unlimited steps
    # A step is taken only where it reaches further than standing still.
    thresholds = np.maximum.accumulate(np.column_stack([ankle, hip, stepped]), axis=1)
    classes = (imp[None, :, None] > thresholds[:, None, :]).sum(axis=-1)
    return SelectionMap(
        direction=in_place.direction,
        impulses=imp,
        heights=hs,
        classes=classes.astype(np.int64),
        thresholds=thresholds,
    )


def in_place_limits(
    params: TwoLinkParams,
    heights: ArrayLike,
    *,
    ankle_hip: tuple[Strategy, ...] = ANKLE_HIP_STRATEGIES,
    settings: StrategySettings | None = None,
    max_impulse: float = 5.0,
    progress: bool = False,
) -> tuple[InPlaceLimits, InPlaceLimits]:
    """Forward and backward in-place limits per height, simulated on the nonlinear two-link model.

    Ankle: the LQR ``ankle`` strategy (hip locked); ankle+hip: per height the
    best of the strategies ``ankle_hip`` (:func:`~biped_balance.control.strategies.strategy_law`;
    ``mpc`` and ``capture-point`` need the ``mpc`` extra, and are left out,
    said in the source, without it).  Each by :func:`biped_balance.studies.search.push.recoverable_push`.

    Parameters
    ----------
    params : TwoLinkParams
        The robot.
    heights : array_like (nh,)
        Push heights above the ankle, m, increasing.
    ankle_hip : tuple of str, keyword-only
        The ankle+hip strategies whose best limit per height is taken.
    settings : StrategySettings or None, keyword-only
        Horizon, step, band, failure criteria and limits; None: the defaults.
    max_impulse : float, keyword-only
        Largest magnitude searched, N·s.
    progress : bool, keyword-only
        Show a progress bar (one step per strategy).

    Returns
    -------
    forward, backward : InPlaceLimits
        The limits per height pushed forward and pushed backward.

    Raises
    ------
    ParameterError
        When no ankle+hip strategy can run (only policies given, and the ``mpc`` extra missing).
    """
    s = settings or StrategySettings()
    hs = np.asarray(heights, dtype=np.float64)
    have_qp = importlib.util.find_spec("daqp") is not None
    used = tuple(n for n in ankle_hip if have_qp or n not in POLICY_STRATEGIES)
    if not used:
        raise ParameterError("no ankle+hip strategy to run (the policies need the mpc extra: daqp)")
    found: dict[str, list[PushLimit]] = {}
    for name in tqdm(("ankle", *used), desc="in-place limits", disable=not progress, unit="strategy"):
        law = strategy_law(name, params, s)
        found[name] = recoverable_push(params, law, hs, settings=s, max_impulse=max_impulse)
    skipped = [n for n in ankle_hip if n not in used]
    source = (
        "largest impulse recovered on the nonlinear two-link model with NAO's limits (studies.search.push, simulated): "
        f"ankle by the LQR 'ankle' strategy, ankle+hip by the best of {', '.join(repr(n) for n in used)}"
        + (f" ({', '.join(skipped)} not run: the mpc extra is not installed)" if skipped else "")
        + f"; search up to {max_impulse:g} N·s"
    )
    out = []
    for d in (1, -1):
        ankle = [lim.impulse for lim in found["ankle"] if lim.direction == d]
        best = np.max([[lim.impulse for lim in found[n] if lim.direction == d] for n in used], axis=0)
        out.append(
            InPlaceLimits(
                heights=tuple(float(h) for h in hs),
                ankle=tuple(ankle),
                ankle_hip=tuple(float(v) for v in best),
                direction=d,
                source=source,
            )
        )
    return out[0], out[1]

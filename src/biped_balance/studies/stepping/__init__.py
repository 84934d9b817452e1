"""Stepping: which strategy a push needs, against how far steps extend push recovery.

The pendulum's closed forms (N-step capturability of the linear inverted
pendulum after Koolen et al. 2012: the step limits, capture regions, the
largest impulse recovered with 0, 1, 2 and unlimited steps, the predicted
step) are model math, in :mod:`biped_balance.model.lip`.  Here
:mod:`.selection`: the in-place limits simulated on the two-link model, and
the strategy-selection map over impulse and push height.
The names below are the public API; code inside the package imports them from
their modules.
"""

from biped_balance.studies.stepping.selection import (
    ANKLE_HIP_STRATEGIES,
    STRATEGY_CLASSES,
    InPlaceLimits,
    SelectionMap,
    in_place_limits,
    selection_map,
)

__all__ = [
    "ANKLE_HIP_STRATEGIES",
    "STRATEGY_CLASSES",
    "InPlaceLimits",
    "SelectionMap",
    "in_place_limits",
    "selection_map",
]

"""Stepping: how far steps extend push recovery, and which strategy a push needs.

Modules: :mod:`.capturability` (N-step capturability of the linear inverted
pendulum after Koolen et al. 2012: the step limits, capture regions, the
largest impulse recovered with 0, 1, 2 and unlimited steps, the predicted
step) and :mod:`.selection` (the in-place limits simulated on the two-link
model, and the strategy-selection map over impulse and push height).
The names below are the public API; code inside the package imports them from
their modules.
"""

from biped_balance.studies.stepping.capturability import (
    NAO_STEPS,
    STEP_COUNTS,
    SUPPORTS,
    CaptureRegion,
    PredictedStep,
    StepLimits,
    SteppingLimit,
    Support,
    capture_region,
    com_velocity_per_impulse,
    lip_omega,
    n_step_distance,
    predicted_step,
    stepping_limits,
)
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
    "NAO_STEPS",
    "STEP_COUNTS",
    "STRATEGY_CLASSES",
    "SUPPORTS",
    "CaptureRegion",
    "InPlaceLimits",
    "PredictedStep",
    "SelectionMap",
    "StepLimits",
    "SteppingLimit",
    "Support",
    "capture_region",
    "com_velocity_per_impulse",
    "in_place_limits",
    "lip_omega",
    "n_step_distance",
    "predicted_step",
    "selection_map",
    "stepping_limits",
]

"""A scripted recovery step on the multi-body MuJoCo NAO: does the one-step prediction hold?

The pendulum of :mod:`biped_balance.model.lip` predicts the largest
push that one step recovers.  Modules: :mod:`.planar` (the NAO model held in
the sagittal plane, the planar leg kinematics), :mod:`.script` (one push and
the scripted step: swing to the planned place at the step time, then hold)
and :mod:`.check` (the bisection of the largest impulse the step recovers,
beside the prediction).  The names below are the public API; code inside the
package imports them from their modules.
"""

from biped_balance.mujoco.step.check import OneStepCheck, StepTrial, one_step_limit
from biped_balance.mujoco.step.planar import leg_angles, planar_nao_model
from biped_balance.mujoco.step.script import StepPlan, StepRun, run_step

__all__ = [
    "OneStepCheck",
    "StepPlan",
    "StepRun",
    "StepTrial",
    "leg_angles",
    "one_step_limit",
    "planar_nao_model",
    "run_step",
]

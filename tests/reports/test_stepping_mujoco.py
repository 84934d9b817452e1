"""The MuJoCo check's section of stepping.md: the note when it did not run, the bisection and trial tables."""

from __future__ import annotations

import math

from biped_balance.mujoco.step.check import OneStepCheck, StepTrial
from biped_balance.reports.stepping_mujoco import mujoco_section


def test_not_run_says_why() -> None:
    assert mujoco_section((), "not run (--no-mujoco)")[-1] == "The MuJoCo check was not run (--no-mujoco)."


def test_tables_and_the_landing_of_the_largest_recovered_push() -> None:
    trials = (
        StepTrial(-0.6, -0.05, -0.061, -0.09, -0.1, True, "none"),
        StepTrial(-1.8, -0.08, math.nan, -0.2, math.nan, False, "diverged"),
        StepTrial(-1.2, -0.08, -0.092, -0.15, -0.125, True, "none"),
    )
    check = OneStepCheck(-1, 0.33, 1.2, 1.2, (1.2, 1.8), 1.0, 0.04, trials)
    text = "\n".join(mujoco_section([check], ""))
    assert "| backward | 1.200 | 1.200 | [1.200, 1.800] | 100 % | 3 |" in text
    assert "| backward | -1.800 | -0.080 | — | -0.200 | — | diverged |" in text
    # at the largest recovered impulse (1.2 N·s) the capture point is 0.125 - 0.092 = 0.033 m behind the new ankle
    assert "backward limit (1.200 N·s) the robot's capture point at touchdown is 0.033 m beyond" in text
    assert "r1 = 0.040 m" in text

"""The scripted recovery step on the MuJoCo NAO: a step that recovers, one that cannot, bad plans."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

mujoco = pytest.importorskip("mujoco")

from biped_balance.model.events import Event  # noqa: E402
from biped_balance.model.lip import capture_region, predicted_step, stepping_limits  # noqa: E402
from biped_balance.model.params import PRESETS, ParameterError  # noqa: E402
from biped_balance.model.pushes import Push  # noqa: E402
from biped_balance.mujoco.step.planar import planar_nao_model  # noqa: E402
from biped_balance.mujoco.step.script import StepPlan, run_step  # noqa: E402

NAO = PRESETS["nao"]
TRUNK = NAO.l1 + NAO.lc2


@pytest.fixture(scope="module")
def model() -> Any:
    return planar_nao_model()


def test_one_step_recovers_a_push_no_standing_controller_does(model: Any) -> None:
    # Backward at the trunk's CoM: the best LQR in place recovers about 0.92 N·s; the step 1.4 N·s.
    impulse = -1.4
    region = capture_region(NAO, direction=-1, cop_margin=0.1)
    step = predicted_step(NAO, impulse, TRUNK, cop_margin=0.1)
    plan = StepPlan(step_time=step.step_time, step_length=step.step_length, stance_cop=region.stance_reach)
    run = run_step(Push("impulse", impulse, TRUNK), plan, model=model)
    assert run.recovered and run.event is Event.NONE
    assert_allclose(run.landed_at, step.step_length, atol=0.02)  # the swing overshoots by 1-2 cm
    assert run.com[-1, 0] < -0.02  # it came to rest behind, over the stepped foot
    # backward the pendulum's capture point at touchdown is the robot's to a few mm
    assert_allclose(run.touchdown_icp, step.capture_point, atol=0.01)


def test_a_push_far_beyond_the_one_step_limit_falls(model: Any) -> None:
    limit = next(s for s in stepping_limits(NAO, [TRUNK]) if s.direction == 1).stepping[0]
    step = predicted_step(NAO, 1.5 * limit, TRUNK)
    plan = StepPlan(step_time=step.step_time, step_length=step.step_length, stance_cop=0.05)
    run = run_step(Push("impulse", 1.5 * limit, TRUNK), plan, model=model)
    assert not run.recovered and run.event.failed


def test_bad_plan() -> None:
    with pytest.raises(ParameterError, match="step_time"):
        StepPlan(step_time=0.0, step_length=0.05)
    with pytest.raises(ParameterError, match="duration"):
        StepPlan(step_time=0.5, step_length=0.05, duration=0.4)
    with pytest.raises(ParameterError, match="impulse"):
        run_step(Push("force", 1.0, 0.3, duration=0.1), StepPlan(step_time=0.25, step_length=0.05))
    assert np.isfinite(capture_region(NAO).omega)

"""The one walking loop: its three users give the numbers they gave before it (pinned on main's code)."""

import math

import pytest

pytest.importorskip("mujoco")

from biped_balance.mujoco.reactive_step import ReactivePush, ReactiveSpec, run_reactive
from biped_balance.mujoco.walk import WalkPush, WalkSpec, run_walk, walk_model
from biped_balance.mujoco.walk_loop import CROUCH, WalkLoop, fallen


@pytest.fixture(scope="module")
def model():
    return walk_model()


def test_a_pushed_walk_is_the_one_before_the_loop(model):
    r = run_walk(WalkSpec(steps=4), model=model, push=WalkPush(direction="inward", phase=0.45, dv=0.2, step=2))
    assert r.distance == 0.19021972675670437
    assert float(r.torso[-1, 1]) == -0.005298325388973724
    assert r.steps_taken == 5


def test_an_adaptive_walk_is_the_one_before_the_loop(model):
    # re-pinned when the adaptive walk's DCM error came to be measured from the online reference and its freed step
    # time to stay free (walk_adapt; before: distance -0.0024651386982023765, footstep 0.08884871272042301), and
    # again when its nominal step was held to the plan and the step commanded from the IK copy's stance footstep
    # (before: distance 0.06996356234641815, torso y 0.00343899607236419, footstep 0.07887682514182456), and again
    # when the plan came to follow the stance foot while the push is caught (walk_adapt.RECOVERY_ERROR; before:
    # distance 0.09832169049836936, torso y -0.01306558748637115, footstep 0.0805040166352852)
    push = WalkPush(direction="forward", phase=0.2, dv=0.4, step=2)
    r = run_walk(WalkSpec(steps=3), model=model, push=push, adaptation="location+timing")
    assert r.distance == 0.10392939784954267
    assert float(r.torso[-1, 1]) == -0.0021316559448703435
    assert float(r.footsteps[3, 0]) == 0.08070979777853785  # the adjusted footstep
    assert not r.fell
    assert r.heading is not None and r.qpos is not None  # recorded by the loop now (were None)


def test_a_reactive_step_is_the_one_before_the_loop(model):
    run = run_reactive(ReactiveSpec(duration=1.0), ReactivePush(phi=0.0, dv=1.5), model=model)
    assert run.stepped
    assert float(run.com[-1, 0]) == 0.05797575527959438


def test_the_loop_starts_in_the_crouch_solved_and_refuses_an_unreachable_height(model):
    import numpy as np

    from biped_balance.model.nao import FOOT_HEIGHT
    from biped_balance.model.params import ParameterError

    feet = np.array([[0.0, 0.05, FOOT_HEIGHT], [0.0, -0.05, FOOT_HEIGHT]])
    loop = WalkLoop(model, 0.26, np.zeros(2), feet)
    assert np.allclose(loop.ik.com(), [0.0, 0.0, 0.26], atol=1e-5)
    assert not fallen(model, loop.data, loop.z_start, loop.soles, loop.floor)
    assert dict(CROUCH)["knee_pitch"] == 0.8
    with pytest.raises(ParameterError, match="out of the legs' reach"):
        WalkLoop(model, 0.5, np.zeros(2), feet)
    assert math.isnan(loop.fall_time)

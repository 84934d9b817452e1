"""A fixed-gain design in the robustness study: its trials per family and engine, its nominal levels."""

from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from biped_balance.control.strategies import StrategySettings
from biped_balance.io.designs import design_for
from biped_balance.model.nao import JOINT_STALL_TORQUE, JOINT_TORQUE
from biped_balance.model.params import preset
from biped_balance.studies.robustness.gains import GainDesign, discrete_design
from biped_balance.studies.robustness.spec import FAMILIES, MUJOCO_FAMILIES, RobustnessSpec

NAO = preset("nao")
FAST = StrategySettings(duration=1.0, dt=2e-3)
COMBINED = GainDesign(design_for("combined", NAO, FAST, name="combined"))
PD = GainDesign(design_for("pd", NAO, FAST, name="ankle-pd"))
SPEC = RobustnessSpec(impulses=(0.3, 0.9), heights=(NAO.l1 + NAO.lc2,), samples=3, settings=FAST)


def test_it_is_its_design_under_the_protocols_names():
    d = COMBINED.design
    assert (COMBINED.name, COMBINED.strategy, COMBINED.params, COMBINED.controller) == (
        d.name,
        d.strategy,
        d.params,
        d.controller,
    )
    other = COMBINED.labelled("x")
    assert other.name == "x" and other.design.controller is d.controller and COMBINED.name == "combined"


@pytest.mark.parametrize("family", list(FAMILIES))
def test_each_family_batch_has_the_pushes_once_per_sample_where_it_draws(family):
    level = SPEC.levels[family][-1]
    batch = COMBINED.trial_batch(SPEC, family, level)
    n = len(SPEC.pushes()) * (SPEC.samples if FAMILIES[family].sampled else 1)
    assert len(batch.params) == len(batch.pushes) == n
    assert batch.pushes[: len(SPEC.pushes())] == SPEC.pushes()


def test_nominal_levels():
    assert COMBINED.is_nominal(SPEC, "angle-noise", 0.0) and not COMBINED.is_nominal(SPEC, "angle-noise", 0.01)
    assert COMBINED.is_nominal(SPEC, "period-zoh", 0.0)  # the spec's own period: every step
    assert not COMBINED.is_nominal(replace(SPEC, period=0.01), "period-zoh", 0.0)
    assert COMBINED.is_nominal(replace(SPEC, period=0.01), "period-zoh", 0.01)
    assert COMBINED.is_nominal(SPEC, "torque-limit", JOINT_TORQUE)  # its limit: 2 x the per-joint level
    assert not COMBINED.is_nominal(SPEC, "torque-limit", JOINT_STALL_TORQUE)


def test_the_nominal_batch_is_the_design_on_the_robot():
    batch = COMBINED.nominal_batch(SPEC)
    assert batch.controller is COMBINED.controller and batch.period == SPEC.period
    assert batch.params == [SPEC.robot] * len(SPEC.pushes()) and batch.imperfections is None


def test_torque_limit_is_doubled_on_the_lumped_model_and_kept_for_the_actuators():
    batch = COMBINED.trial_batch(SPEC, "torque-limit", 1.5)
    assert_array_equal(batch.controller.torque_limit, [3.0, 3.0])
    assert batch.torque_limit == (3.0, 3.0)
    assert_array_equal(batch.controller.K, COMBINED.controller.K)


def test_a_pd_has_no_discrete_redesign():
    assert discrete_design(PD.design, 0.02) is None
    assert PD.trial_batch(SPEC, "period-dlqr", 0.02) is None
    assert discrete_design(COMBINED.design, 0.02) is not None


@pytest.mark.parametrize("engine", ["mujoco", "mujoco-twin"])
def test_on_mujoco_only_its_families_apply(engine):
    spec = replace(SPEC, engine=engine, period=0.01)
    for family in FAMILIES:
        batch = COMBINED.trial_batch(spec, family, spec.levels[family][0])
        if family not in MUJOCO_FAMILIES[engine]:
            assert batch is None, family
    assert COMBINED.trial_batch(spec, "delay", 1.0).delay == 1
    if engine == "mujoco-twin":
        assert COMBINED.trial_batch(spec, "delay", 2.0) is None  # the twin delays by one period or none
    else:
        assert COMBINED.trial_batch(spec, "torque-limit", JOINT_STALL_TORQUE) is None  # above its motors


def test_run_trials_runs_the_batch_on_the_kernel():
    batch = COMBINED.nominal_batch(SPEC)
    metrics = COMBINED.run_trials(batch, SPEC)
    assert metrics.event.shape == (len(SPEC.pushes()),)
    assert np.all(metrics.event == 0)  # 0.3 and 0.9 N·s: the combined LQR recovers them

"""A policy in the robustness study: which families apply, its nominal levels; its trials need DAQP."""

import pytest

from biped_balance.control.strategies import StrategySettings
from biped_balance.model.params import ParameterError, preset
from biped_balance.studies.robustness.policies import POLICY_FAMILIES, policy_design
from biped_balance.studies.robustness.spec import FAMILIES, RobustnessSpec

NAO = preset("nao")
FAST = StrategySettings(duration=1.0, dt=2e-3)
SPEC = RobustnessSpec(impulses=(0.3,), heights=(NAO.l1 + NAO.lc2,), samples=2, settings=FAST)


def test_a_policy_design_is_one_of_the_policy_strategies():
    with pytest.raises(ParameterError, match="mpc, capture-point"):
        policy_design("combined", NAO)
    d = policy_design("mpc", NAO, FAST)
    assert (d.name, d.strategy, d.params) == ("mpc", "mpc", NAO)
    assert d.labelled("m2").name == "m2" and d.labelled("m2").settings == d.settings


@pytest.mark.parametrize("family", [f for f in FAMILIES if f not in POLICY_FAMILIES])
def test_the_kernel_only_families_do_not_apply_to_a_policy(family):
    # The policy loop has no sensor noise, motor lag or held continuous gains: not applicable, never nominal.
    d = policy_design("capture-point", NAO, FAST)
    assert all(d.trial_batch(SPEC, family, level) is None for level in SPEC.levels[family])


def test_nominal_levels_of_a_policy():
    d = policy_design("mpc", NAO, FAST)
    lim = d.settings.torque_limit[0] / 2
    assert d.is_nominal(SPEC, "torque-limit", lim) and not d.is_nominal(SPEC, "torque-limit", lim + 1)
    assert d.is_nominal(SPEC, "period-dlqr", 0.0) and not d.is_nominal(SPEC, "period-dlqr", 0.02)
    assert d.is_nominal(SPEC, "delay", 0.0) and not d.is_nominal(SPEC, "delay", 1.0)


def test_a_policy_batch_runs_on_the_policy_loop_member_by_member():
    pytest.importorskip("daqp")
    d = policy_design("capture-point", NAO, FAST)
    batch = d.trial_batch(SPEC, "model-error", 0.2)
    assert len(batch.params) == len(batch.pushes) == SPEC.samples * len(SPEC.pushes())
    assert len(set(batch.params)) == SPEC.samples  # one perturbed robot per draw
    metrics = d.run_trials(batch, SPEC)
    assert metrics.event.shape == (len(batch.pushes),) and metrics.peak_torque.shape == (len(batch.pushes), 2)

"""The robustness trials: the kernel's imperfections per family, the model draws, and the one trial protocol."""

from dataclasses import dataclass, replace

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from biped_balance.control.strategies import StrategySettings
from biped_balance.io.designs import design_for
from biped_balance.model.params import preset
from biped_balance.sim.kernel import BatchMetrics
from biped_balance.studies.robustness import trials as rt
from biped_balance.studies.robustness.gains import GainDesign
from biped_balance.studies.robustness.policies import policy_design
from biped_balance.studies.robustness.spec import FAMILIES, RobustnessSpec
from biped_balance.studies.robustness.study import run_robustness

NAO = preset("nao")
FAST = StrategySettings(duration=1.0, dt=2e-3)
FIELDS = {
    "angle-noise": "angle_noise",
    "rate-noise": "rate_noise",
    "torque-noise": "torque_noise",
    "torque-lag": "torque_lag",
    "delay": "delay",
}


@pytest.mark.parametrize("family", list(FIELDS))
def test_kernel_imperfections_set_only_their_family_and_keep_one_stream_per_family(family):
    imp = rt.kernel_imperfections(family, 2.0, seed=3)
    for name, field in FIELDS.items():
        assert getattr(imp, field) == (2.0 if name == family else 0.0)
    # Common random numbers: the same stream at every level, another for every other family or seed.
    assert rt.kernel_imperfections(family, 5.0, seed=3).seed == imp.seed
    assert rt.kernel_imperfections(family, 2.0, seed=4).seed != imp.seed
    others = {rt.kernel_imperfections(f, 2.0, seed=3).seed for f in FAMILIES if f != family}
    assert imp.seed not in others


def test_model_draws_are_uniform_in_the_unit_interval_and_seeded():
    spec = RobustnessSpec(samples=40, seed=2)
    draws = rt.model_draws(spec)
    assert draws.shape == (40, 12) and np.abs(draws).max() <= 1.0 and draws.min() < -0.5 < 0.5 < draws.max()
    assert_array_equal(draws, rt.model_draws(spec))
    assert not np.array_equal(draws, rt.model_draws(replace(spec, seed=3)))


@pytest.mark.parametrize(
    "design",
    [GainDesign(design_for("combined", NAO, FAST, name="c")), policy_design("capture-point", NAO, FAST)],
    ids=["gains", "policy"],
)
def test_both_kinds_of_design_have_every_member_of_the_protocol(design):
    members = ("name", "strategy", "params", "labelled", "trial_batch", "nominal_batch", "is_nominal", "run_trials")
    assert all(hasattr(design, m) for m in members)
    again = design.labelled("other")
    assert (again.name, again.strategy, again.params) == ("other", design.strategy, design.params)
    assert design.name != "other"  # labelled is a copy


@dataclass(frozen=True)
class _Canned:
    """A TrialDesign of canned outcomes: member i of a batch recovers when its push is forward."""

    name: str = "canned"
    strategy: str = "none"
    params: object = NAO

    def labelled(self, name):
        return replace(self, name=name)

    def trial_batch(self, spec, family, level):
        if family == "delay" and level > 0:
            return None
        return rt.TrialBatch([spec.robot] * len(spec.pushes()), None, spec.pushes(), spec.period)

    def nominal_batch(self, spec):
        return self.trial_batch(spec, "nominal", 0.0)

    def is_nominal(self, spec, family, level):
        return level == 0

    def run_trials(self, batch, spec):
        forward = np.array([p.magnitude > 0 for p in batch.pushes])
        n = forward.size
        return BatchMetrics(
            event=np.where(forward, 0, 1).astype(np.int64),
            event_time=np.where(forward, np.nan, 0.1),
            return_time=np.where(forward, 0.5, np.nan),
            peak_torque=np.zeros((n, 2)),
        )


def test_the_study_needs_nothing_of_a_design_but_the_protocol():
    spec = RobustnessSpec(
        impulses=(0.3, 0.9),
        heights=(NAO.l1 + NAO.lc2,),
        samples=1,
        settings=FAST,
        families=("delay",),
        levels={"delay": (0.0, 2.0)},
    )
    result = run_robustness([_Canned(), _Canned()], spec)
    assert result.designs == ("canned", "canned (2)")
    assert result.nominal == {"canned": 0.5, "canned (2)": 0.5}  # the forward half recovers
    rows = {(r.design, r.level): r for r in result.rows}
    assert rows[("canned", 0.0)].score == 0.5 and rows[("canned", 0.0)].nominal
    assert np.isnan(rows[("canned", 2.0)].score) and not rows[("canned", 2.0)].nominal
    assert any("not applicable: delay 2" in note for note in result.notes)

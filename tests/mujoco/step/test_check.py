"""The one-step check: the bisection's bracket is the trials' and the prediction is the pendulum's."""

from __future__ import annotations

import math

import pytest
from numpy.testing import assert_allclose

mujoco = pytest.importorskip("mujoco")

from biped_balance.model.lip import capture_region, stepping_limits  # noqa: E402
from biped_balance.model.params import PRESETS  # noqa: E402
from biped_balance.mujoco.step.check import one_step_limit  # noqa: E402
from biped_balance.mujoco.step.planar import planar_nao_model  # noqa: E402

NAO = PRESETS["nao"]
TRUNK = NAO.l1 + NAO.lc2


def test_bisection_brackets_the_trials_and_predicts_the_pendulums_limit() -> None:
    check = one_step_limit(NAO, height=TRUNK, direction=-1, iterations=2, model=planar_nao_model())
    limit = next(s for s in stepping_limits(NAO, [TRUNK], cop_margin=0.1) if s.direction == -1)
    assert check.predicted == limit.stepping[0]
    assert check.landed_reach == capture_region(NAO, direction=-1, cop_margin=0.1).landed_reach
    assert len(check.trials) == 4  # the bracket's ends, then two bisection steps
    assert_allclose([t.impulse for t in check.trials[:2]], [-0.5 * check.predicted, -1.5 * check.predicted])
    assert all(t.impulse < 0 for t in check.trials)
    recovered = [abs(t.impulse) for t in check.trials if t.recovered]
    failed = [abs(t.impulse) for t in check.trials if not t.recovered]
    assert check.bracket == (max(recovered), min(failed)) and check.simulated == max(recovered)
    assert math.isclose(check.agreement, check.simulated / check.predicted, rel_tol=1e-15)
    for t in check.trials:
        assert (t.event == "none") == t.recovered

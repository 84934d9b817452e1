"""The walking view's state, its address form, and what it computes of a small MuJoCo walk."""

from dataclasses import replace

import numpy as np
import pytest

from biped_balance.explore.config import ConfigError
from biped_balance.explore.walk import WalkConfig, WalkExplorer, walk_view


def _as_request(query):
    return {key: [value.encode()] for key, value in query.items()}


def test_the_address_round_trips():
    config = WalkConfig(
        steps=4, step_length=-0.03, lateral=0.02, width=0.12, pushed=True, direction="inward", dv=0.45, phase=0.2,
        push_step=3,
    )  # fmt: skip
    query = config.to_query()
    assert query == {
        "steps": "4", "step_length": "-0.03", "lateral": "0.02", "width": "0.12", "pushed": "1",
        "direction": "inward", "dv": "0.45", "phase": "0.2", "push_step": "3",
    }  # fmt: skip
    assert WalkConfig.from_query(_as_request(query)) == config
    assert WalkConfig.from_link(_as_request(query)) == (config, ())
    assert WalkConfig().to_query() == {}
    assert isinstance(WalkConfig.from_query({"steps": "5"}).steps, int)
    push = config.push()
    assert push is not None and (push.direction, push.dv, push.phase, push.step, push.duration) == (
        "inward", 0.45, 0.2, 3, 0.05,
    )  # fmt: skip
    assert WalkConfig(pushed=False).push() is None and WalkConfig(pushed=True, dv=0.0).push() is None


@pytest.mark.parametrize(
    ("query", "says"),
    [
        ({"steps": "0"}, "steps must lie in [1, 20]"),
        ({"steps": "2.5"}, "steps must be a whole number"),
        ({"steps": "10.0000001"}, "(got 10.0000001)"),  # every digit where :g would read 10
        ({"turn": "0.4"}, "turn must be within ±0.03"),  # the soles' clearance at the default width
        ({"lateral": "0.1"}, "lateral must lie in"),
        ({"direction": "sideways"}, "direction must be one of forward, backward, inward, outward"),
        ({"pushed": "yes"}, "pushed must be 0 or 1"),
        ({"adaptation": "timing"}, "adaptation must be one of none, location, location+timing"),
        ({"dv": "nan"}, "dv must be a finite number"),
        ({"dv": "inf"}, "dv must be a finite number"),
        ({"dv": "lots"}, "dv must be a number in [0, 3]"),
        ({"push_step": "9"}, "push_step must be within [1, 8]"),
        ({"robot": "/etc/passwd"}, "unknown setting 'robot'"),
    ],
)
def test_a_bad_link_keeps_the_defaults_and_says_so(query, says):
    config, notices = WalkConfig.from_link(_as_request(query))
    assert config == WalkConfig()
    assert len(notices) == 1 and says in notices[0], notices
    with pytest.raises(ConfigError, match=r"must|unknown"):
        WalkConfig.from_query(query)


def test_a_link_is_read_whatever_the_order_of_its_bounds():
    # lateral 0.065 needs the width of 0.09 set after it (the feet at most 0.16 m apart)
    config, notices = WalkConfig.from_link(_as_request({"lateral": "0.065", "width": "0.09"}))
    assert notices == () and (config.lateral, config.width) == (0.065, 0.09)
    bad, notices = WalkConfig.from_link({"steps": [b"\xff"], "dv": [b"0.5"]})
    assert bad.steps == 8 and bad.dv == 0.5 and "steps must be UTF-8 text" in notices[0]


@pytest.fixture(scope="module")
def walks():
    pytest.importorskip("mujoco")
    explorer = WalkExplorer()
    yield explorer
    explorer.close()


def test_the_view_of_a_small_walk(walks):
    config = WalkConfig(steps=4, push_step=2)
    future = walks.walk(config)
    view = future.result(timeout=300)
    assert walks.walk(config, pushed=False) is future  # the unpushed walk is cached
    r = view.result
    assert not r.fell and r.steps_taken == 5 and r.push is None and view.push_at is None
    n = r.footsteps.shape[0]
    assert view.soles.shape == (n, 4, 2) and set(view.sides[:2]) == {"left", "right"}
    # each sole: NAO's foot (0.15 m x 0.088 m) about its ankle
    assert np.allclose(view.soles[:, :, 0].max(axis=1) - view.soles[:, :, 0].min(axis=1), 0.15)
    assert np.allclose(view.soles.mean(axis=1), r.footsteps + np.array([0.025, 0.0]))
    landed = ~np.isnan(view.landings[:, 0])
    assert landed.sum() == r.steps_taken
    assert np.max(np.linalg.norm(view.landings[landed] - r.footsteps[2:][landed], axis=1)) < 0.03
    # the DCM is near the CoM standing (within 5 mm: the servos settle) and leads it while walking forward
    assert np.allclose(view.dcm[:5], view.com[:5], atol=5e-3)
    assert view.dcm[-1, 0] == pytest.approx(view.com[-1, 0], abs=5e-3)
    assert np.mean(view.dcm[100:-100, 0] - view.com[100:-100, 0]) > 0
    # the measured CoP lies in the plan's support but near its phase changes (measured: 94 % of the
    # samples within 5 mm; the feet lift off and land a few samples off the plan's times)
    ok = np.all((view.cop >= view.support_lo - 0.005) & (view.cop <= view.support_hi + 0.005), axis=1)
    assert np.mean(ok[~np.isnan(view.cop[:, 0])]) > 0.9
    assert "did not fall" in view.verdict and "5 of 5 touch-downs" in view.verdict


def test_a_push_mid_walk_re_runs_it(walks):
    config = WalkConfig(steps=4, push_step=2, pushed=True, dv=1.5)
    unpushed = walks.walk(config, pushed=False).result(timeout=300)
    view = walks.walk(config).result(timeout=300)
    r = view.result
    assert r.push == config.push() and r.fell and "fell at t = " in view.verdict
    assert view.push_time is not None and view.push_dir is not None and view.push_at is not None
    assert np.allclose(view.push_dir, [1.0, 0.0])  # forward along the straight walk
    # it acts in step 2's single support: the walks agree before it and part after
    k = int(np.sum(view.t < view.push_time))
    assert 0 < k < view.t.size and np.allclose(view.com[:k], unpushed.com[:k])
    assert not np.allclose(view.com[-1], unpushed.com[view.t.size - 1], atol=0.01)
    assert r.fall_time > view.push_time
    assert walk_view(r).push_time == view.push_time


def test_an_adaptive_walk_is_drawn_on_its_plan_with_its_adjusted_landings(walks):
    # Pushed forward in step 2, the adaptive walk moves its next footsteps; the view draws the plan's
    # soles and the measured touch-downs, which leave the plan where the steps were adjusted.
    config = WalkConfig(steps=4, push_step=2, pushed=True, dv=0.3, phase=0.2, adaptation="location")
    assert config.to_query()["adaptation"] == "location" and WalkConfig.from_query(config.to_query()) == config
    fixed = walks.walk(replace(config, adaptation="none")).result(timeout=300)
    view = walks.walk(config).result(timeout=300)
    assert walks.walk(config) is walks.walk(config) and walks.walk(config, pushed=False) is not walks.walk(
        replace(config, adaptation="none"), pushed=False
    )  # the adaptation is part of the cache's key
    plan = np.asarray(view.result.spec.plan().positions)
    assert np.allclose(view.soles.mean(axis=1), plan + np.array([0.025, 0.0]))
    assert np.allclose(view.soles, fixed.soles)  # the same plan
    assert fixed.result.fell and not view.result.fell  # 0.3 m/s at 20 %: past the fixed walk's 0.2 (docs/walking.md)
    assert not np.isnan(view.landings).any()
    both = ~np.isnan(fixed.landings[:, 0])
    assert np.max(np.linalg.norm(view.landings[both] - fixed.landings[both], axis=1)) > 0.02  # adjusted steps

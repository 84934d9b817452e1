"""The robustness spec: level merging, the push set, the engines' default specs, and every refusal."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.strategies import StrategySettings
from biped_balance.model.params import ParameterError, preset
from biped_balance.studies.robustness.spec import (
    ENGINES,
    FAMILIES,
    MUJOCO_FAMILIES,
    RobustnessSpec,
    default_spec,
)

NAO = preset("nao")


def _refused(fragment, **kwargs):
    with pytest.raises(ParameterError) as info:
        RobustnessSpec(**kwargs)
    assert fragment in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_defaults_take_every_family_at_its_levels():
    spec = RobustnessSpec()
    assert spec.families == tuple(FAMILIES) and spec.engine == "two-link"
    assert dict(spec.levels) == {name: fam.levels for name, fam in FAMILIES.items()}
    assert spec.robot == NAO and spec.samples == 16 and spec.seed == 0 and spec.period is None
    assert spec.base_period() == spec.settings.dt


def test_given_levels_override_only_their_family_and_become_floats():
    spec = RobustnessSpec(families=("delay",), levels={"delay": [0, 3]})
    assert spec.levels["delay"] == (0.0, 3.0) and all(type(v) is float for v in spec.levels["delay"])
    for name, fam in FAMILIES.items():
        if name != "delay":
            assert spec.levels[name] == fam.levels, name


def test_default_push_heights_are_the_trunk_com_and_the_hip():
    assert_allclose(RobustnessSpec().push_heights, [NAO.l1 + NAO.lc2, NAO.l1], rtol=1e-15, atol=0)
    assert RobustnessSpec(heights=(0.1,)).push_heights == (0.1,)


def test_push_set_is_every_height_direction_and_magnitude():
    spec = RobustnessSpec(impulses=(0.2, 0.5, 1.0), heights=(0.1, 0.3))
    pushes = spec.pushes()
    assert len(pushes) == 2 * 2 * 3
    assert all(p.kind == "impulse" for p in pushes)
    expected = [(h, d * m) for h in (0.1, 0.3) for d in (1.0, -1.0) for m in (0.2, 0.5, 1.0)]
    assert [(p.height, p.magnitude) for p in pushes] == expected
    magnitudes = np.array([p.magnitude for p in pushes])
    assert_allclose(magnitudes.sum(), 0.0, rtol=0, atol=1e-12)  # each forward push has its backward twin
    assert_allclose(np.abs(magnitudes).sum(), 2 * 2 * 1.7, rtol=1e-12, atol=0)


def test_base_period_is_the_period_when_given():
    assert RobustnessSpec(period=0.01).base_period() == 0.01
    fine = StrategySettings(dt=1e-3)
    assert RobustnessSpec(settings=fine).base_period() == 1e-3


def test_describe_is_json_and_counts_the_pushes():
    spec = RobustnessSpec(families=("delay", "torque-lag"), impulses=(0.3, 0.6), period=0.01, seed=4)
    d = json.loads(json.dumps(spec.describe()))
    assert d["families"] == ["delay", "torque-lag"]
    assert set(d["levels"]) == {"delay", "torque-lag"} and d["units"] == {"delay": "periods", "torque-lag": "s"}
    assert d["pushes"] == len(spec.pushes()) == 2 * 2 * 2
    assert_allclose(d["heights"], spec.push_heights, rtol=0, atol=0)
    assert d["seed"] == 4 and d["period"] == 0.01 and d["engine"] == "two-link"
    assert d["robot"] == NAO.as_dict()
    assert_allclose(
        [d["settings"]["dt"], d["settings"]["duration"]], [spec.settings.dt, spec.settings.duration], rtol=0, atol=0
    )


def test_spec_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        RobustnessSpec().seed = 1  # type: ignore[misc]


def test_two_link_default_spec():
    spec = default_spec()
    assert spec.families == tuple(FAMILIES) and spec.period is None and spec.samples == 16
    assert len(spec.pushes()) == 32 == 2 * 2 * len(spec.impulses)
    assert default_spec(seed=7, period=0.01).seed == 7


@pytest.mark.parametrize("engine", ["mujoco", "mujoco-twin"])
def test_mujoco_default_specs(engine):
    spec = default_spec(engine)
    assert spec.engine == engine and spec.families == MUJOCO_FAMILIES[engine]
    assert spec.period == 0.01 and spec.samples == 2
    assert spec.impulses == (0.2, 0.6, 1.0, 1.4)
    assert_allclose(spec.push_heights, [NAO.l1 + NAO.lc2], rtol=1e-15, atol=0)
    assert len(spec.pushes()) == 8
    assert spec.levels["delay"] == ((0.0, 1.0) if engine == "mujoco-twin" else (0.0, 1.0, 2.0, 3.0))
    assert spec.levels["period-zoh"] == spec.levels["period-dlqr"] == (0.01, 0.012, 0.02)
    assert spec.levels["model-error"] == (0.0, 0.1, 0.2)
    assert default_spec(engine, period=0.02).period == 0.02


@pytest.mark.parametrize("engine", ENGINES)
def test_quick_spec_keeps_first_and_last_level(engine):
    full, quick = default_spec(engine), default_spec(engine, quick=True)
    for name in FAMILIES:
        assert quick.levels[name] == (full.levels[name][0], full.levels[name][-1]), name
    assert quick.impulses == (0.4, 1.0) and quick.samples == 2 and len(quick.pushes()) == 4
    assert quick.families == full.families


def test_default_spec_on_another_robot_pushes_at_its_trunk_com():
    robot = preset("paper-mid")
    spec = default_spec("mujoco", robot=robot)
    assert spec.robot == robot
    assert_allclose(spec.push_heights, [robot.l1 + robot.lc2], rtol=1e-15, atol=0)


def test_edges_accepted():
    top = NAO.l1 + NAO.l2
    spec = RobustnessSpec(
        heights=(0.0, top),
        samples=1,
        levels={"model-error": (0.0, 0.99), "delay": (0.0, 4.0), "torque-limit": (1e-3,)},
        period=0.002,
    )
    assert spec.push_heights == (0.0, top) and spec.base_period() == 0.002


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"engine": "bullet"}, "engine must be one of two-link, mujoco, mujoco-twin (got 'bullet')"),
        ({"engine": "mujoco"}, "the mujoco engine needs a controller period"),
        ({"families": ()}, "families must name at least one family"),
        ({"families": ("delay", "delay")}, "each once"),
        ({"families": ("wind",)}, "family must be one of"),
        ({"levels": {"wind": (0.1,)}}, "levels: unknown family 'wind'"),
        ({"levels": {"delay": ()}}, "levels of delay must be finite and >= 0"),
        ({"levels": {"angle-noise": (-0.1,)}}, "levels of angle-noise must be finite and >= 0"),
        ({"levels": {"rate-noise": (float("nan"),)}}, "levels of rate-noise must be finite"),
        ({"levels": {"torque-lag": (float("inf"),)}}, "levels of torque-lag must be finite"),
        ({"levels": {"model-error": (0.1, 1.0)}}, "model-error levels must be < 1"),
        ({"levels": {"torque-limit": (0.0, 3.0)}}, "torque-limit levels must be > 0 N·m"),
        ({"levels": {"delay": (0.0, 1.5)}}, "delay levels must be whole control periods"),
        ({"impulses": ()}, "impulses must be finite and > 0 N·s"),
        ({"impulses": (0.5, 0.0)}, "impulses must be finite and > 0 N·s"),
        ({"impulses": (float("inf"),)}, "impulses must be finite"),
        ({"heights": ()}, "heights must be within 0"),
        ({"heights": (-0.01,)}, "heights must be within 0"),
        ({"heights": (NAO.l1 + NAO.l2 + 1e-3,)}, f"l1 + l2 = {NAO.l1 + NAO.l2:g} m"),
        ({"samples": 0}, "samples must be an integer >= 1 (got 0)"),
        ({"samples": True}, "samples must be an integer >= 1 (got True)"),
        ({"samples": 2.0}, "samples must be an integer >= 1 (got 2.0)"),
        ({"seed": -1}, "seed must be an integer >= 0 (got -1)"),
        ({"seed": False}, "seed must be an integer >= 0"),
        ({"period": 0.003}, "period 0.003 s must be a positive multiple of dt = 0.002 s"),
        ({"period": 0.0}, "period 0.0 s must be a positive multiple"),
        ({"period": 0.001}, "period 0.001 s must be a positive multiple"),
        ({"levels": {"period-zoh": (0.0, 0.005)}}, "period 0.005 s must be a positive multiple"),
        ({"levels": {"period-dlqr": (0.007,)}}, "period 0.007 s must be a positive multiple"),
        ({"settings": StrategySettings(dt=3e-3)}, "period 0.01 s must be a positive multiple of dt = 0.003 s"),
    ],
)
def test_refusals_name_the_field(kwargs, fragment):
    _refused(fragment, **kwargs)


def test_period_levels_of_zero_mean_every_step():
    spec = RobustnessSpec(levels={"period-zoh": (0.0,), "period-dlqr": (0.0, 0.004)})
    assert spec.levels["period-zoh"] == (0.0,) and spec.levels["period-dlqr"] == (0.0, 0.004)

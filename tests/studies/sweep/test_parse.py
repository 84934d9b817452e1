"""Sweep spec parsing: defaults, grid values against closed forms, size caps at their boundaries, knob ranges."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.strategies import StrategySettings
from biped_balance.model.params import preset
from biped_balance.studies.sweep.parse import SWEPT_STRATEGIES, load_spec, parse_spec
from biped_balance.studies.sweep.spec import MAX_POINTS, MAX_TRIALS_PER_POINT, SpecError, TrialSpec


def _refused(data, *fragments):
    with pytest.raises(SpecError) as info:
        parse_spec(data)
    text = str(info.value)
    for fragment in fragments:
        assert fragment in text, text
    assert "\n" not in text


def test_empty_spec_takes_every_default():
    spec = parse_spec({})
    s = StrategySettings()
    assert spec.name == "sweep" and spec.preset == "nao" and spec.axes == () and spec.chunk_size == 16
    assert spec.trial == TrialSpec()
    assert (spec.sampling.method, spec.sampling.n, spec.sampling.seed) == ("sobol", 16, 0)
    assert spec.metrics == ("return_time", "event", "peak_torque", "push_forward", "push_backward")
    for field, value in preset("nao").as_dict().items():
        assert spec.base[field] == value, field
    assert spec.base["strategy"] == "combined"
    assert_allclose([spec.base[f"q{i}"] for i in range(1, 5)], s.Q, rtol=0, atol=0)
    assert_allclose([spec.base["r"], spec.base["kp"], spec.base["kd"]], [s.R, s.kp, s.kd], rtol=0, atol=0)
    assert_allclose([spec.base["ankle_torque_limit"], spec.base["hip_torque_limit"]], s.torque_limit, rtol=0, atol=0)
    assert spec.base["torque_limit"] is None and spec.base["lc_ratio"] is None


def test_other_preset_fills_its_own_model_fields():
    spec = parse_spec({"preset": "paper-mid"})
    other = preset("paper-mid").as_dict()
    assert any(other[k] != preset("nao").as_dict()[k] for k in other)
    assert {k: spec.base[k] for k in other} == other


def test_linspace_axis_is_the_closed_form_grid():
    (axis,) = parse_spec({"axes": {"r": {"linspace": [0.5, 2.0, 4]}}}).axes
    assert axis.kind == "linspace" and not axis.sampled
    assert_allclose(axis.values, [0.5, 1.0, 1.5, 2.0], rtol=1e-15, atol=0)
    assert all(type(v) is float for v in axis.values)


def test_logspace_axis_takes_end_values_and_has_a_constant_ratio():
    (axis,) = parse_spec({"axes": {"q1": {"logspace": [0.01, 100.0, 5]}}}).axes
    assert_allclose(axis.values, 10.0 ** np.arange(-2, 3), rtol=1e-12, atol=0)
    ratios = np.array(axis.values[1:]) / np.array(axis.values[:-1])
    assert_allclose(ratios, 10.0, rtol=1e-12, atol=0)


def test_values_axis_keeps_order_and_marks_become_floats():
    (axis,) = parse_spec({"axes": {"lc_ratio": {"values": [0.6, 0.2, 0.4], "marks": [0.382, 1]}}}).axes
    assert axis.values == (0.6, 0.2, 0.4)
    assert axis.marks == (0.382, 1.0) and all(type(m) is float for m in axis.marks)


def test_strategy_axis_and_both_places_of_the_base_strategy():
    (axis,) = parse_spec({"axes": {"strategy": {"values": ["ankle", "mpc"]}}}).axes
    assert axis.values == ("ankle", "mpc")
    assert parse_spec({"strategy": "hip"}).base["strategy"] == "hip"
    assert parse_spec({"controller": {"strategy": "capture-point"}}).base["strategy"] == "capture-point"
    assert set(SWEPT_STRATEGIES) >= {"ankle", "hip", "combined", "mpc", "capture-point"}
    _refused({"axes": {"strategy": {"linspace": [1, 2, 3]}}}, "axes.strategy", "values = [...] only")


def test_sample_axis_and_sampling_table():
    spec = parse_spec(
        {"axes": {"r": {"sample": [0.1, 10.0], "log": True}}, "sampling": {"method": "random", "n": 7, "seed": 3}}
    )
    (axis,) = spec.axes
    assert axis.sampled and axis.values == () and axis.log
    assert_allclose([axis.low, axis.high], [0.1, 10.0], rtol=0, atol=0)
    assert (spec.sampling.method, spec.sampling.n, spec.sampling.seed) == ("random", 7, 3)
    _refused({"axes": {"r": {"sample": [0.0, 1.0], "log": True}}}, "axes.r.sample", "low > 0")
    _refused({"axes": {"lc_ratio": {"sample": [0.2, 1.5]}}}, "axes.lc_ratio.sample", "(0, 1)")
    _refused({"axes": {"r": {"sample": [1.0, 2.0]}}, "sampling": {"n": 0}}, "sampling.n", ">= 1")
    _refused({"axes": {"r": {"sample": [1.0, 2.0]}}, "sampling": {"seed": -1}}, "sampling.seed", ">= 0")
    _refused({"axes": {"r": {"sample": [1.0, 2.0], "log": "yes"}}}, "axes.r.log", "true or false")


def test_every_grid_value_is_range_checked():
    _refused({"axes": {"lc_ratio": {"logspace": [0.1, 2.0, 3]}}}, "axes.lc_ratio.logspace", "(0, 1)")
    _refused({"axes": {"m1": {"linspace": [1.0, 2e4, 3]}}}, "axes.m1.linspace", "[0.001, 10000] kg")


def test_point_cap_at_its_boundary():
    grid = {"r": {"linspace": [1.0, 2.0, 10_000]}, "q1": {"sample": [0.0, 1.0]}}
    n = MAX_POINTS // 10_000
    assert parse_spec({"axes": grid, "sampling": {"n": n}}).sampling.n == n
    _refused({"axes": grid, "sampling": {"n": n + 1}}, f"{10_000 * (n + 1)} points", f"at most {MAX_POINTS}")


@pytest.mark.parametrize(
    ("metrics", "trial", "per_draw"),
    [
        (["return_time"], {}, 1),
        (["basin_area"], {"basin_grid": [100, 100]}, 1 + 100 * 100),
        (["push_forward"], {"push_grid": 10, "push_refine": 5}, 1 + 2 * (10 + 5)),
        (["basin_area", "push_backward"], {"basin_grid": [4, 5], "push_grid": 3, "push_refine": 2}, 1 + 20 + 10),
    ],
)
def test_trial_cap_counts_basin_push_and_draws(metrics, trial, per_draw):
    draws = MAX_TRIALS_PER_POINT // per_draw
    ok = parse_spec({"metrics": metrics, "trial": {**trial, "model_draws": draws}})
    assert ok.trial.model_draws == draws
    over = {"metrics": metrics, "trial": {**trial, "model_draws": draws + 1}}
    _refused(over, f"would run {per_draw * (draws + 1)} trials", f"at most {MAX_TRIALS_PER_POINT}")


def test_metrics_repeated_are_kept_once_in_first_order():
    spec = parse_spec({"metrics": ["event", "return_time", "event"]})
    assert spec.metrics == ("event", "return_time")


def test_trial_settings_parsed():
    t = parse_spec(
        {
            "trial": {
                "duration": 2.0,
                "dt": 0.004,
                "period": 0.012,
                "band": 0.02,
                "max_impulse": 3,
                "limit_height": 0.3,
                "model_seed": 5,
                "basin_axes": ["dq1", "q2"],
                "basin_ranges": [[-1, 1], [-0.2, 0.4]],
                "basin_grid": [3, 4],
                "push_impulse": 0.5,
            }
        }
    ).trial
    assert_allclose(
        [t.duration, t.dt, t.period, t.band, t.max_impulse, t.limit_height],
        [2, 0.004, 0.012, 0.02, 3, 0.3],
        rtol=0,
        atol=0,
    )
    assert t.model_seed == 5 and t.basin_axes == ("dq1", "q2") and t.basin_grid == (3, 4)
    assert t.basin_ranges == ((-1.0, 1.0), (-0.2, 0.4))
    assert type(t.max_impulse) is float


def test_step_count_cap_is_exact():
    dt = 2.0**-20  # dyadic, so 1e6 steps of it is exact in floating point
    assert parse_spec({"trial": {"dt": dt, "duration": 1e6 * dt}}).trial.dt == dt
    _refused({"trial": {"dt": dt, "duration": (1e6 + 1) * dt}}, "trial.duration / trial.dt", "1e6 steps")


@pytest.mark.parametrize(
    ("trial", "fragment"),
    [
        ({"basin_ranges": [[0.5, 0.5], [0, 1]]}, "trial.basin_ranges needs min < max"),
        ({"basin_ranges": [[0, 1]]}, "trial.basin_ranges must be [[min, max], [min, max]]"),
        ({"basin_grid": [1, 5]}, "trial.basin_grid must be an integer >= 2"),
        ({"basin_grid": [5]}, "trial.basin_grid must be [nx, ny]"),
        ({"basin_axes": ["q1", "theta"]}, "trial.basin_axes must be two different"),
        ({"model_seed": -1}, "trial.model_seed must be an integer >= 0"),
        ({"push_grid": 0}, "trial.push_grid must be an integer >= 1"),
        ({"model_draws": 2.0}, "trial.model_draws must be an integer >= 1"),
        ({"dt": 0.0}, "trial.dt must be > 0"),
        ({"period": -0.01}, "trial.period must be > 0"),
        ({"limit_height": 0}, "trial.limit_height must be > 0"),
        ({"band": True}, "trial.band must be a finite number"),
        ({"bogus": 1}, "trial: unknown key 'bogus'"),
    ],
)
def test_trial_refusals_name_the_field(trial, fragment):
    _refused({"trial": trial}, fragment)


@pytest.mark.parametrize(
    ("section", "key", "value", "fragment"),
    [
        ("model", "m1", 2e4, "model.m1 must be within [0.001, 10000] kg"),
        ("model", "m1", 5e-4, "model.m1 must be within [0.001, 10000] kg"),
        ("model", "m1", 0.0, "model.m1 must be > 0"),
        ("model", "g", 0.0, "model.g must be > 0"),
        ("model", "c1", -1.0, "model.c1 must be >= 0"),
        ("model", "l1", float("nan"), "model.l1 must be a finite number"),
        ("model", "l1", float("inf"), "model.l1 must be a finite number"),
        ("model", "m2", True, "model.m2 must be a finite number"),
        ("model", "m2", "5", "model.m2 must be a finite number"),
        ("model", "lc2", 0.0, "model.lc2 must be > 0"),
        ("model", "leg_trunk_ratio", 0.0, "model.leg_trunk_ratio must be > 0"),
        ("model", "boot_mass", -0.1, "model.boot_mass must be >= 0"),
        ("controller", "kd", -1.0, "controller.kd must be >= 0"),
        ("controller", "hip_torque_limit", 0.0, "controller.hip_torque_limit must be > 0"),
        ("trial", "model_error", 1.0, "trial.model_error must satisfy 0 <= model_error < 1"),
        ("trial", "model_error", -0.1, "trial.model_error must be >= 0"),
        ("trial", "push_height", -0.1, "trial.push_height must be >= 0"),
        ("trial", "x0_q1", "0.1", "trial.x0_q1 must be a finite number"),
    ],
)
def test_knob_refusals_name_the_field(section, key, value, fragment):
    _refused({section: {key: value}}, fragment)


def test_knob_values_accepted_at_their_edges():
    spec = parse_spec(
        {
            "model": {"c1": 0.0, "m1": 1e4, "m2": 1e-3, "boot_mass": 0.0},
            "controller": {"q4": 0, "kp": 0.0},
            "trial": {"model_error": 0.999, "x0_q1": -0.2, "push_impulse": -1.5},
        }
    )
    assert_allclose([spec.base["m1"], spec.base["m2"]], [1e4, 1e-3], rtol=0, atol=0)
    assert spec.base["model_error"] == 0.999 and spec.base["push_impulse"] == -1.5
    assert type(spec.base["q4"]) is float


@pytest.mark.parametrize(
    "data",
    [
        {"axes": {"boot_height": {"values": [0.01, 0.02]}, "boot_mass": {"values": [0.0, 0.1]}}},
        {"model": {"boot_mass": 0.1}, "axes": {"boot_height": {"values": [0.01, 0.02]}}},
        {"trial": {"push_impulse": 0.5}, "axes": {"push_height": {"values": [0.1, 0.2]}}},
        {"axes": {"lc1": {"values": [0.05, 0.06]}, "lc2_ratio": {"values": [0.3, 0.5]}}},
        {"axes": {"hip_torque_limit": {"values": [1.0, 2.0]}}},
    ],
)
def test_axes_that_do_act_are_accepted(data):
    assert len(parse_spec(data).axes) == len(data["axes"])


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"name": ""}, "name must be a non-empty string"),
        ({"name": 3}, "name must be a non-empty string"),
        ({"model": [1, 2]}, "model must be a table"),
        ({"axes": [1]}, "axes must be a table"),
        ({"axes": {"r": [1.0, 2.0]}}, "axes.r must be a table"),
        ({"axes": {"r": {"values": []}}}, "axes.r.values must be a non-empty list"),
        ({"axes": {"r": {"sample": [1.0, 2.0, 3.0]}}}, "axes.r.sample must be [low, high]"),
        ({"axes": {"r": {"linspace": [1.0, 2.0, 2.5]}}}, "axes.r.linspace[2] must be an integer >= 2"),
        ({"axes": {"r": {"linspace": ["a", 2.0, 3]}}}, "axes.r.linspace[0] must be a finite number"),
        ({"axes": {"r": {"marks": [1.0]}}}, "axes.r needs exactly one of"),
        ({"axes": {"r": {"values": [1.0], "marks": ["x"]}}}, "axes.r.marks must be a finite number"),
        ({"sampling": {"size": 3}}, "sampling: unknown key 'size'"),
        ({"chunk_size": 2.0}, "chunk_size must be an integer >= 1"),
    ],
)
def test_shape_refusals_name_the_field(data, fragment):
    _refused(data, fragment)


def test_load_spec_equals_parse_of_the_toml_and_ignores_comments(tmp_path):
    text = 'name = "t"\nstrategy = "hip"\n[axes.r]\nlinspace = [0.5, 2.0, 4]\n[trial]\nduration = 1.0\n'
    plain = tmp_path / "plain.toml"
    plain.write_text(text, encoding="utf-8")
    commented = tmp_path / "commented.toml"
    commented.write_text("# a comment\n\n" + text.replace("\n[trial]", "  # the grid\n\n[trial]"), encoding="utf-8")
    spec = load_spec(plain)
    assert spec == parse_spec(tomllib.loads(text))
    assert load_spec(str(commented)).hash == spec.hash


def test_load_spec_refuses_a_too_deep_file(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 100_000 + "]" * 100_000 + "\n", encoding="utf-8")
    with pytest.raises(SpecError, match="nested too deeply"):
        load_spec(deep)

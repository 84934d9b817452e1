"""Tuning: differential evolution over the batch evaluator improves a bad design; constraints; the command."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.cli import main
from biped_balance.studies.sweep.executor import Executor
from biped_balance.studies.sweep.spec import SpecError, TrialSpec
from biped_balance.studies.sweep.tune import TuneSettings, Variable, evaluate_designs, paper_knobs, score, tune

SMALL = TrialSpec(duration=1.5, dt=5e-3, push_grid=6, push_refine=4)


def small(**over):
    args = {
        "strategy": "combined",
        "variables": (Variable("q1", 1e-2, 1e2, log=True), Variable("r", 1e-3, 1e2, log=True)),
        "generations": 3,
        "popsize": 4,
        "trial": SMALL,
    }
    args.update(over)
    return TuneSettings(**args)


def test_tune_improves_a_deliberately_bad_start():
    settings = small()
    bad = {"q1": 100.0, "r": 0.003}  # over-aggressive: slips at the smallest push
    result = tune(settings, start=bad, progress=False)
    assert result.start is not None and result.start.feasible
    start_push = min(result.start.metrics["push_forward"], result.start.metrics["push_backward"])
    best_push = min(result.best.metrics["push_forward"], result.best.metrics["push_backward"])
    assert best_push > start_push
    assert result.best.objective == pytest.approx(-best_push)
    # history is monotone (best so far) and counts every evaluation
    objs = [h.best_objective for h in result.history]
    assert all(b <= a for a, b in itertools.pairwise(objs))
    assert result.evaluations == result.history[-1].evaluations
    # deterministic with the seed
    again = tune(settings, start=bad, progress=False)
    assert again.best.knobs == result.best.knobs


def test_constraints_make_designs_infeasible_and_rank_below_feasible_ones():
    loose = small()
    tight = small(max_abscissa=-50.0)
    with Executor() as ex:
        (a,) = evaluate_designs(loose, [{"q1": 1.0, "r": 1.0}], ex)
        (b,) = evaluate_designs(tight, [{"q1": 1.0, "r": 1.0}], ex)
    assert a.feasible and not b.feasible and "spectral abscissa over by" in b.violation
    assert b.objective > 0 > -10 and a.objective <= 0
    row = dict(a.metrics, peak_ankle_torque=5.0)
    value, feasible, why = score(small(max_peak_torque=1.0), row)
    assert not feasible and "peak torque over by 4" in why and value > 1e3


def test_the_stability_constraint_uses_the_sampled_loop_at_a_period():
    """Regression: a gain stable in continuous time but not when held over the period is infeasible."""
    cheap = {"q1": 1.0, "r": 1e-6}
    with Executor() as ex:
        (cont,) = evaluate_designs(small(), [cheap], ex)
        (held,) = evaluate_designs(small(trial=replace(SMALL, period=0.01)), [cheap], ex)
    assert cont.metrics["spectral_abscissa"] < small().max_abscissa and "spectral abscissa" not in cont.violation
    assert held.metrics["spectral_abscissa"] > 0 and not held.feasible
    assert "spectral abscissa over by" in held.violation


@pytest.mark.parametrize(
    ("over", "message"),
    [
        ({"objective": "speed"}, "objective must be one of"),
        ({"generations": 0}, "generations must be >= 1"),
        ({"variables": (Variable("r", 1e-3, 1.0), Variable("r", 1e-3, 1.0))}, "repeat a knob"),
        ({"variables": (Variable("speed", 0.0, 1.0),)}, "not a numeric knob"),
        ({"base": (("speed", 1.0),)}, "unknown knob 'speed'"),
        ({"max_peak_torque": -1.0}, "max_peak_torque must be finite and > 0"),
    ],
)
def test_settings_errors(over, message):
    with pytest.raises(SpecError, match=message):
        small(**over)


def test_variable_bounds():
    with pytest.raises(SpecError, match="low < high"):
        Variable("r", 2.0, 1.0)
    with pytest.raises(SpecError, match="must be > 0"):
        Variable("r", 0.0, 1.0, log=True)
    v = Variable("r", 1e-3, 1e2, log=True)
    assert_allclose(v.bounds, (-3.0, 2.0)) and v.value(-1.0) == pytest.approx(0.1)


def test_tune_command_writes_designs_that_load(tmp_path, capsys):
    from biped_balance.io.designs import load_design
    from biped_balance.studies.sweep.points import point_design

    out = tmp_path / "t"
    code = main(["tune", "--generations", "2", "--popsize", "2", "--out", str(out), "--quiet"])
    assert code == 0
    text = capsys.readouterr().out
    assert "| objective |" in text and "paper (golden)" in text
    summary = json.loads((out / "tune.json").read_text())
    best = load_design(out / "best-design.json")
    settings = TuneSettings()
    expected = point_design(settings.spec(), summary["best"]["knobs"]).controller
    assert_allclose(best.controller.K, expected.K, rtol=1e-12)
    paper = load_design(out / "paper-design.json")
    assert paper.R == 1e-11 and paper.strategy == "lqr+pd"
    assert_allclose(paper.params.lc1 / paper.params.l1, paper_knobs()["lc_ratio"], rtol=1e-12)
    assert summary["best"]["objective"] >= summary["paper_golden"]["objective"]
    assert (out / "convergence.png").is_file() and (out / "convergence.svg").is_file()
    assert np.isfinite(summary["elapsed_s"])


def test_tune_usage_errors(tmp_path, capsys):
    assert main(["tune", "--generations", "0", "--out", str(tmp_path / "x")]) == 2
    assert "must satisfy 1 <= value < 1001" in capsys.readouterr().err
    assert main(["tune", "--scheduler", "tcp://h:1", "--out", str(tmp_path / "x")]) == 2
    assert "needs --executor dask" in capsys.readouterr().err


def test_designs_score_the_same_on_a_dask_local_cluster():
    pytest.importorskip("distributed", reason="the [dask] extra is part of the test extra")
    settings = small(chunk_size=2)
    designs = [{"q1": q, "r": r} for q in (0.1, 10.0) for r in (0.01, 1.0)]
    with Executor() as local:
        a = evaluate_designs(settings, designs, local)
    with Executor("dask", workers=2) as dask:
        b = evaluate_designs(settings, designs, dask)
    assert [c.knobs for c in a] == [c.knobs for c in b] == designs
    assert [c.objective for c in a] == [c.objective for c in b]


def test_tune_trial_at_a_controller_period_divides_it():
    from biped_balance.cli.tune import tune_trial as _tune_trial

    trial = _tune_trial(0.01)
    assert trial.period == 0.01 and trial.dt <= TuneSettings().trial.dt
    assert_allclose(trial.period / trial.dt, round(trial.period / trial.dt), rtol=1e-12)
    TuneSettings(trial=trial)  # validates: the period is a whole number of steps
    assert _tune_trial(None) == TuneSettings().trial


def test_tune_model_error_option(tmp_path, capsys):
    assert main(["tune", "--model-error", "1.5", "--out", str(tmp_path / "x")]) == 2
    assert "--model-error must satisfy 0 <= fraction < 1" in capsys.readouterr().err
    settings = small(base=(("model_error", 0.2),), trial=replace(SMALL, model_draws=2))
    with Executor() as ex:
        (robust,) = evaluate_designs(settings, [{"q1": 1.0, "r": 1.0}], ex)
        (plain,) = evaluate_designs(small(), [{"q1": 1.0, "r": 1.0}], ex)
    spec = settings.spec()
    assert spec.base["model_error"] == 0.2 and spec.trial.model_draws == 2
    # for these seeded draws the worst perturbed robot is strictly harder than the nominal one
    assert robust.metrics["push_backward"] < plain.metrics["push_backward"]


@pytest.mark.parametrize("name", ["mpc", "capture-point"])
def test_policies_are_refused_with_the_reason(name, tmp_path, capsys):
    # The sweep accepts the policies, but their Q/R/kp/kd knobs would be silently ignored by a tune: refused.
    with pytest.raises(SpecError, match=f"{name} is a constrained policy.*not tuned"):
        TuneSettings(strategy=name)
    assert main(["tune", "--strategy", name, "--out", str(tmp_path / "t"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not tuned" in err[0]

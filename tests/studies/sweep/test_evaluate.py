"""Sweep metrics against the library's own routes; a failing point is data; periods and model error."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.analysis import spectral_measures
from biped_balance.control.strategies import StrategySettings, strategy_controller
from biped_balance.model.linearize import linearize
from biped_balance.model.params import preset
from biped_balance.sim.kernel import run_batch
from biped_balance.studies.search import basin
from biped_balance.studies.search.push import push_limits, recoverable_push
from biped_balance.studies.sweep.evaluate import evaluate_points
from biped_balance.studies.sweep.sampling import points
from biped_balance.studies.sweep.spec import SpecError


def test_metrics_equal_the_library_routes(spec_of, fast):
    metrics = [
        "return_time",
        "event",
        "peak_torque",
        "push_forward",
        "push_backward",
        "basin_area",
        "spectral_abscissa",
        "spectral_radius",
    ]
    spec = spec_of(metrics=metrics, axes={"r": {"values": [0.1, 1.0]}})
    table = evaluate_points(spec, list(enumerate(points(spec))))
    assert table["point"] == [0, 1] and table["error"] == ["", ""]
    nao = preset("nao")
    for i, r in enumerate((0.1, 1.0)):
        settings = StrategySettings(R=r, duration=fast["duration"], dt=fast["dt"])
        ctl = strategy_controller("combined", nao, settings)
        lim = recoverable_push(nao, ctl, [nao.l1 + nao.lc2], settings=settings, grid=6, refine=4)
        assert table["push_forward"][i] == lim[0].impulse and table["push_backward"][i] == lim[1].impulse
        res = run_batch(nao, ctl, np.array([[0.05, 0, 0, 0]]), duration=1.5, dt=0.005, criteria=settings.criteria)
        assert table["peak_ankle_torque"][i] == res.peak_torque[0, 0]
        assert table["return_time"][i] == res.return_time[0]
        assert table["event"][i] == "recovered"
        bmap = basin.compute(nao, "combined", grid=(5, 5), settings=settings)
        assert_allclose(table["basin_area"][i], bmap.recovered_area, rtol=1e-12)
        lin = linearize(nao, model="physical", actuation="ankle+hip")
        radius, abscissa, _ = spectral_measures(np.linalg.eigvals(lin.A - lin.B_torque @ ctl.K))
        assert_allclose([table["spectral_radius"][i], table["spectral_abscissa"][i]], [radius, abscissa], rtol=1e-12)


def test_a_failing_point_records_its_error_and_the_rest_carry_on(spec_of):
    spec = spec_of(model={"boot_mass": 0.2}, axes={"boot_height": {"values": [0.04, 5.0]}}, metrics=["push_forward"])
    table = evaluate_points(spec, list(enumerate(points(spec))))
    assert table["error"][0] == "" and table["push_forward"][0] > 0
    assert "boot height" in table["error"][1] and np.isnan(table["push_forward"][1])


def test_spectral_metrics_with_a_period_are_the_sampled_loops(spec_of, fast):
    """Regression: with trial.period the abscissa is max log|z| / T of the held law, not the continuous one."""
    from biped_balance.control.analysis import loop_spectrum

    metrics = ["spectral_abscissa", "spectral_radius"]
    axes = {"r": {"values": [1e-11, 1.0]}}
    pts = [(0, {"r": 1e-11}), (1, {"r": 1.0})]
    held = evaluate_points(spec_of(trial={**fast, "period": 0.01}, metrics=metrics, axes=axes), pts)
    cont = evaluate_points(spec_of(metrics=metrics, axes=axes), pts)
    nao = preset("nao")
    lin = linearize(nao, model="physical", actuation="ankle+hip")
    for i, r in enumerate((1e-11, 1.0)):
        ctl = strategy_controller("combined", nao, StrategySettings(R=r))
        spectrum = loop_spectrum(lin, ctl, period=0.01)
        assert_allclose(held["spectral_abscissa"][i], spectrum.sampled_abscissa, rtol=1e-12)
        assert_allclose(cont["spectral_abscissa"][i], spectrum.continuous_abscissa, rtol=1e-12)
        assert held["spectral_radius"][i] == cont["spectral_radius"][i]  # rad/s of the continuous loop
    # R = 1e-11: stable in continuous time, unstable when held over 10 ms
    assert cont["spectral_abscissa"][0] < 0 < held["spectral_abscissa"][0]
    assert held["spectral_abscissa"][1] < 0


def test_a_controller_period_reaches_every_trial(spec_of, fast):
    spec = spec_of(trial={**fast, "period": 0.01}, metrics=["push_forward", "push_backward", "return_time"])
    table = evaluate_points(spec, [(0, {})])
    nao = preset("nao")
    settings = StrategySettings(duration=fast["duration"], dt=fast["dt"])
    ctl = strategy_controller("combined", nao, settings)
    held = recoverable_push(nao, ctl, [nao.l1 + nao.lc2], settings=settings, grid=6, refine=4, period=0.01)
    every = recoverable_push(nao, ctl, [nao.l1 + nao.lc2], settings=settings, grid=6, refine=4)
    assert (table["push_forward"][0], table["push_backward"][0]) == (held[0].impulse, held[1].impulse)
    assert [x.return_time for x in held] != [x.return_time for x in every]  # the period is applied
    res = run_batch(
        nao, ctl, np.array([[0.05, 0, 0, 0]]), duration=1.5, dt=0.005, criteria=settings.criteria, period=0.01
    )
    assert table["return_time"][0] == res.return_time[0]


def test_model_error_records_the_worst_case_over_perturbed_robots(spec_of, fast):
    from biped_balance.model.params import model_error_draws, perturbed_params

    trial = {**fast, "model_draws": 3, "model_seed": 5}
    metrics = ["push_forward", "push_backward", "return_time", "event", "spectral_abscissa"]
    spec = spec_of(trial=trial, metrics=metrics, axes={"model_error": {"values": [0.0, 0.3]}})
    table = evaluate_points(spec, list(enumerate(points(spec))))
    nao = preset("nao")
    settings = StrategySettings(duration=fast["duration"], dt=fast["dt"])
    ctl = strategy_controller("combined", nao, settings)  # designed on the nominal robot
    robots = [perturbed_params(nao, 0.3, u) for u in model_error_draws(3, 5, stream=2)]
    limits = push_limits(robots, [ctl] * 3, [nao.l1 + nao.lc2], settings=settings, grid=6, refine=4)
    assert table["push_forward"][1] == min(lim[0].impulse for lim in limits)
    assert table["push_backward"][1] == min(lim[1].impulse for lim in limits)
    nominal = recoverable_push(nao, ctl, [nao.l1 + nao.lc2], settings=settings, grid=6, refine=4)
    assert table["push_forward"][0] == nominal[0].impulse
    absc = []
    for p in robots:
        lin = linearize(p, model="physical", actuation="ankle+hip")
        absc.append(spectral_measures(np.linalg.eigvals(lin.A - lin.B_torque @ ctl.K))[1])
    assert_allclose(table["spectral_abscissa"][1], max(absc), rtol=1e-12)
    with pytest.raises(SpecError, match="0 <= model_error < 1"):
        spec_of(trial={**fast, "model_error": 1.0})


def test_policy_strategies_sweep_beside_fixed_gains(spec_of, fast):
    # mpc and capture-point each run in their own batch (the policy loop) between fixed-gain points; every column
    # equals the library's route for that strategy, in the points' order.
    pytest.importorskip("daqp")
    from biped_balance.control.strategies import strategy_law

    names = ["combined", "mpc", "ankle", "capture-point"]
    spec = spec_of(metrics=["push_forward", "push_backward", "event"], axes={"strategy": {"values": names}})
    table = evaluate_points(spec, list(enumerate(points(spec))))
    assert table["strategy"] == names and table["error"] == [""] * 4
    nao = preset("nao")
    settings = StrategySettings(duration=fast["duration"], dt=fast["dt"])
    for i, name in enumerate(names):
        law = strategy_law(name, nao, settings)
        lim = recoverable_push(nao, law, [nao.l1 + nao.lc2], settings=settings, grid=6, refine=4)
        assert (table["push_forward"][i], table["push_backward"][i]) == (lim[0].impulse, lim[1].impulse), name
    assert table["push_forward"][1] > table["push_forward"][0]  # the MPC beats the clipped combined LQR forward
    spectral = spec_of(metrics=["spectral_radius"], axes={"strategy": {"values": ["combined", "mpc"]}})
    table = evaluate_points(spectral, list(enumerate(points(spectral))))
    assert table["error"][0] == "" and "policy" in table["error"][1] and np.isnan(table["spectral_radius"][1])

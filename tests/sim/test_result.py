"""Trajectory, TrajectoryBatch and cut: views, the cut at the event, a batch member, the metrics."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from biped_balance.model.events import Event
from biped_balance.sim.metrics import compute_metrics
from biped_balance.sim.result import Trajectory, TrajectoryBatch, cut


def _run(n=11, dt=0.1):
    t = np.arange(n) * dt
    x = np.column_stack([0.2 * np.exp(-t), -0.1 * np.exp(-t), -0.2 * np.exp(-t), 0.1 * np.exp(-t)])
    u = np.column_stack([3.0 * np.cos(t), -2.0 * t])
    return t, x, u


def test_views_and_defaults():
    t, x, u = _run()
    tr = Trajectory(t=t, x=x, u=u)
    assert tr.event is Event.NONE
    assert tr.event_time is None
    assert tr.settings == {}
    assert not tr.failed
    assert_array_equal(tr.q, x[:, :2])
    assert_array_equal(tr.dq, x[:, 2:])
    assert tr.q.shape == (11, 2)
    assert tr.dq.shape == (11, 2)
    # default settings are not shared between instances
    assert Trajectory(t=t, x=x, u=u).settings is not tr.settings


def test_frozen():
    t, x, u = _run()
    tr = Trajectory(t=t, x=x, u=u)
    with pytest.raises(dataclasses.FrozenInstanceError):
        tr.band = 0.1


def test_failed_follows_the_event():
    t, x, u = _run()
    assert Trajectory(t=t, x=x, u=u, event=Event.SLIP, event_time=0.5).failed
    assert Trajectory(t=t, x=x, u=u, event=Event.DIVERGED, event_time=0.5).failed


def test_metrics_are_computed_once_with_the_band_and_event():
    t, x, u = _run()
    tr = Trajectory(t=t, x=x, u=u, band=0.01, event=Event.TIP_TOE, event_time=1.0)
    m = tr.metrics
    assert m is tr.metrics
    assert m == compute_metrics(t, x, u, band=0.01, event=Event.TIP_TOE, event_time=1.0)
    assert m.band == 0.01
    assert m.event is Event.TIP_TOE
    assert m.event_time == 1.0
    # independent route: peaks straight from the samples
    assert_allclose(m.peak_torque, np.abs(u).max(axis=0), rtol=1e-12, atol=0)
    assert_allclose(m.peak_angle, [0.2, 0.1], rtol=1e-12, atol=0)


def test_cut_without_an_event_keeps_everything():
    t, x, u = _run()
    tr = cut(t, x, u, 0, float("nan"), band=0.02)
    assert tr.t is t and tr.x is x and tr.u is u
    assert tr.event is Event.NONE
    assert tr.event_time is None
    assert tr.band == 0.02
    assert tr.settings == {}


@pytest.mark.parametrize(("event_time", "n_kept"), [(0.0, 1), (0.5, 6), (0.45, 6), (0.41, 6), (0.4, 5), (1.0, 11)])
def test_cut_keeps_the_samples_up_to_and_including_the_event(event_time, n_kept):
    t, x, u = _run()
    tr = cut(t, x, u, int(Event.LIFT_OFF), event_time, settings={"dt": 0.1})
    assert tr.t.shape == (n_kept,)
    assert tr.x.shape == (n_kept, 4)
    assert tr.u.shape == (n_kept, 2)
    assert_array_equal(tr.x, x[:n_kept])
    assert_array_equal(tr.u, u[:n_kept])
    # the last kept sample is the first at or after the event
    assert tr.t[-1] >= event_time - 1e-12
    assert n_kept == 1 or tr.t[-2] < event_time
    assert tr.event is Event.LIFT_OFF
    assert tr.event_time == event_time
    assert tr.failed
    assert tr.settings == {"dt": 0.1}


def test_cut_turns_the_code_into_an_event_and_refuses_an_unknown_code():
    t, x, u = _run()
    assert cut(t, x, u, 6, 0.3).event is Event.DIVERGED
    with pytest.raises(ValueError, match="7"):
        cut(t, x, u, 7, 0.3)


def _batch():
    t, x, u = _run()
    xs = np.stack([x, 2 * x, 3 * x])
    us = np.stack([u, -u, 0.5 * u])
    event = np.array([0, int(Event.TIP_HEEL), int(Event.SLIP)], dtype=np.int64)
    event_time = np.array([np.nan, 0.3, 0.95])
    return TrajectoryBatch(t=t, x=xs, u=us, event=event, event_time=event_time, settings={"dt": 0.1})


def test_batch_len_and_members():
    b = _batch()
    assert len(b) == 3
    m0 = b.member(0, band=0.005)
    assert m0.event is Event.NONE and m0.event_time is None
    assert m0.t.shape == (11,)
    assert m0.band == 0.005
    assert_allclose(m0.settings["x0"], [0.2, -0.1, -0.2, 0.1], rtol=1e-15, atol=0)
    assert m0.settings["dt"] == 0.1
    m1 = b.member(1)
    assert m1.event is Event.TIP_HEEL
    assert m1.event_time == 0.3
    assert m1.t.shape == (4,)
    assert_array_equal(m1.x, 2 * b.x[0, :4])
    assert_array_equal(m1.u, -b.u[0, :4])
    assert_allclose(m1.settings["x0"], [0.4, -0.2, -0.4, 0.2], rtol=1e-15, atol=0)
    assert type(m1.settings["x0"]) is list
    m2 = b.member(2)
    assert m2.event is Event.SLIP
    assert m2.t.shape == (11,)  # 0.95 s: cut at the 1.0 s sample
    # the batch's own settings are untouched
    assert b.settings == {"dt": 0.1}


def test_batch_member_metrics_scale_with_the_member():
    b = _batch()
    m0, m1 = b.member(0).metrics, b.member(1).metrics
    # member 1 is twice member 0's angles over its first four samples (peaks at t = 0)
    assert_allclose(m1.peak_angle, 2 * np.array(m0.peak_angle), rtol=1e-12, atol=0)
    assert_allclose(m1.peak_torque, np.abs(b.u[1, :4]).max(axis=0), rtol=1e-12, atol=0)

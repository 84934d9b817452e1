"""The shared figures: a failed run is visible however short, and counts sit on a count axis."""

from __future__ import annotations

import numpy as np

from biped_balance.model.events import Event
from biped_balance.reports.plotting import plot_r_sweep, plot_states
from biped_balance.sim.result import Trajectory


def _run(duration: float, event: Event = Event.NONE) -> Trajectory:
    t = np.linspace(0.0, duration, 51)
    x = np.column_stack([0.1 * np.exp(-t), 0 * t, -0.1 * np.exp(-t), 0 * t])
    failed = event is not Event.NONE
    return Trajectory(t, x, np.zeros((t.size, 2)), event, duration if failed else None)


def test_a_run_that_stops_at_an_event_is_marked_and_named():
    fig = plot_states([_run(10.0), _run(0.1, Event.TIP_TOE)], ["settles", "NAO torque limits"])
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["settles", "NAO torque limits: tip-toe at 0.1 s (×)"]
    marks = [line for line in ax.get_lines() if line.get_marker() == "X"]
    assert len(marks) == 1 and marks[0].get_xdata()[0] == 0.1  # at its last sample, on every panel
    assert all(sum(line.get_marker() == "X" for line in a.get_lines()) == 1 for a in fig.axes)


def test_a_constant_count_of_zero_crossings_reads_as_that_count():
    fig = plot_r_sweep([1e-11, 1e-5, 10.0], [1e9, 1e3, 40.0], [1, 1, 1], [1e6, 1e3, 18.0], torque_limit=6.05)
    twin = fig.axes[1]
    assert twin.get_ylim() == (0.0, 2.0)
    ticks = [v for v in twin.get_yticks() if 0.0 <= v <= 2.0]
    assert ticks and all(float(v).is_integer() for v in ticks)

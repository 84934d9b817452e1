"""The result of a run, one type for every simulator.

:class:`Trajectory` is what :func:`biped_balance.sim.simulate.simulate`,
one member of a batch (:meth:`TrajectoryBatch.member`,
:meth:`biped_balance.sim.kernel.BatchMetrics.member`), the MuJoCo twin
(:func:`biped_balance.mujoco.twin.run_twin`) and the NAO multi-body model
(:func:`biped_balance.mujoco.nao.run_nao`) return: samples, the event that
ended the run, what the run used, and its metrics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from biped_balance.model.dynamics import FloatArray
from biped_balance.model.events import Event
from biped_balance.sim.metrics import Metrics, compute_metrics

__all__ = ["Trajectory", "TrajectoryBatch"]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One sampled closed-loop run, cut at its failure event.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    x : ndarray, shape (n, 4)
        States [q1, q2, dq1, dq2], rad and rad/s (deviation from upright; on
        the MuJoCo models the sensed lumped state).
    u : ndarray, shape (n, 2)
        Applied torques [tau1, tau2], N·m.
    event : Event
        What ended the run (:attr:`Event.NONE`: it ran to the end).
    event_time : float or None
        s; None without an event.  The record ends at this sample.
    settings : mapping
        Everything the run used (simulator, step, period, controller, push, ...).
    band : float or None
        Return band of :attr:`metrics`, rad; None: 2 % of the initial disturbance.
    """

    t: FloatArray
    x: FloatArray
    u: FloatArray
    event: Event = Event.NONE
    event_time: float | None = None
    settings: Mapping[str, Any] = field(default_factory=dict)
    band: float | None = None

    @cached_property
    def metrics(self) -> Metrics:
        """Scalar summary (:func:`biped_balance.sim.metrics.compute_metrics`), computed once."""
        return compute_metrics(self.t, self.x, self.u, band=self.band, event=self.event, event_time=self.event_time)

    @property
    def q(self) -> FloatArray:
        """Joint angles [q1, q2], (n, 2) rad."""
        return self.x[:, :2]

    @property
    def dq(self) -> FloatArray:
        """Joint rates [dq1, dq2], (n, 2) rad/s."""
        return self.x[:, 2:]

    @property
    def failed(self) -> bool:
        """A failure event ended the run."""
        return self.event.failed


@dataclass(frozen=True, eq=False)
class TrajectoryBatch:
    """A batch of trajectories on one time grid.

    Attributes
    ----------
    t : ndarray, shape (n,)
    x : ndarray, shape (batch, n, 4)
        Failed members are frozen at the sample of their failure event.
    u : ndarray, shape (batch, n, 2)
    event : ndarray of int, shape (batch,)
        Event code per member (an :class:`~biped_balance.model.events.Event` value; 0: none).
    event_time : ndarray, shape (batch,)
        s; NaN where the member did not fail.
    settings : dict
    """

    t: FloatArray
    x: FloatArray
    u: FloatArray
    event: NDArray[np.int64]
    event_time: FloatArray
    settings: Mapping[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def member(self, i: int, *, band: float | None = None) -> Trajectory:
        """Member ``i`` as a :class:`Trajectory`, cut at its failure event (``band`` for its metrics).

        Parameters
        ----------
        i : int
            Member index.
        band : float, optional, keyword-only
            Return band of its metrics, rad.

        Returns
        -------
        Trajectory
            The member's run, cut at its event.
        """
        return cut(
            self.t,
            self.x[i],
            self.u[i],
            int(self.event[i]),
            float(self.event_time[i]),
            band=band,
            settings=dict(self.settings, x0=self.x[i, 0].tolist()),
        )


def cut(
    t: FloatArray,
    x: FloatArray,
    u: FloatArray,
    event: int,
    event_time: float,
    *,
    band: float | None = None,
    settings: Mapping[str, Any] | None = None,
) -> Trajectory:
    """A recorded run ``t`` (n,), ``x`` (n, 4), ``u`` (n, 2) cut at ``event_time`` (NaN: no event), s.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    x : ndarray, shape (n, 4)
        States, rad and rad/s.
    u : ndarray, shape (n, 2)
        Joint torques, N·m.
    event : int
        Event code.
    event_time : float
        Event time, s (NaN: no event).
    band : float, optional, keyword-only
        Return band of the metrics, rad.
    settings : mapping, optional, keyword-only
        The run's settings, kept in the trajectory.

    Returns
    -------
    Trajectory
        The samples up to and including the event's.
    """
    if math.isnan(event_time):
        return Trajectory(t=t, x=x, u=u, settings=settings or {}, band=band)
    end = int(np.searchsorted(t, event_time)) + 1
    return Trajectory(
        t=t[:end], x=x[:end], u=u[:end], event=Event(event), event_time=event_time, settings=settings or {}, band=band
    )

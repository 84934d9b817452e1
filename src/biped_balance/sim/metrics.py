"""Response metrics: pure functions of sampled trajectories.

Definitions
-----------
return time
    The earliest sample time after which ``|q1|`` and ``|q2|`` both stay inside
    the band until the end of the record; ``None`` if the last sample is
    outside (not returned within the horizon) or the motion diverged.
band
    Absolute, rad; by default 2 % of the initial angular disturbance
    ``max(|q1(0)|, |q2(0)|)`` (of the peak excursion if both start at zero).
overshoot
    Per joint, the largest excursion on the other side of zero from the
    joint's dominant (largest) excursion, rad; 0 without a crossing.
effort
    ``∫ u_i² dt`` per joint by the trapezoidal rule, N²·m²·s.
zero crossings
    Per joint, sign changes of ``q_i`` counted over the samples outside the
    band (so that settling noise inside it does not count): oscillations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from biped_balance.model.dynamics import FloatArray
from biped_balance.model.events import Event

__all__ = [
    "DEFAULT_BAND_FRACTION",
    "Metrics",
    "compute_metrics",
    "default_band",
    "feasibility",
    "overshoot",
    "return_time",
    "return_times",
    "zero_crossings",
]

DEFAULT_BAND_FRACTION = 0.02


def default_band(x: ArrayLike, *, fraction: float = DEFAULT_BAND_FRACTION) -> float:
    """``fraction`` of the initial angular disturbance of ``x`` (n, 4), rad.

    From an upright start (a push) the initial angles are 0: then ``fraction``
    of the largest angle reached.

    Parameters
    ----------
    x : array_like, shape (n, 4)
        States, rad and rad/s.
    fraction : float, keyword-only
        The band's fraction of the disturbance.

    Returns
    -------
    float
        The band, rad.
    """
    x = np.asarray(x, dtype=np.float64)
    scale = float(np.abs(x[0, :2]).max())
    if scale == 0.0:
        scale = float(np.abs(x[:, :2]).max())
    return fraction * scale


def return_time(t: ArrayLike, q: ArrayLike, band: float) -> float | None:
    """Earliest time after which every column of ``q`` (n, k) stays in ``[-band, band]``, s.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s.
    q : array_like, shape (n, k)
        Angles, rad.
    band : float
        Half-width of the band, rad.

    Returns
    -------
    float or None
        The time, s; None if the last sample is outside.

    Examples
    --------
    >>> return_time([0.0, 1.0, 2.0, 3.0], [[0.5], [0.2], [0.005], [0.001]], 0.01)
    2.0
    """
    t = np.asarray(t, dtype=np.float64)
    outside = np.any(np.abs(np.asarray(q, dtype=np.float64)) > band, axis=-1)
    if outside[-1]:
        return None
    idx = np.flatnonzero(outside)
    return float(t[0] if idx.size == 0 else t[idx[-1] + 1])


def return_times(t: ArrayLike, q: ArrayLike, band: float) -> FloatArray:
    """:func:`return_time` for a batch ``q`` (batch, n, k) at once, (batch,) s; NaN: not returned.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s.
    q : array_like, shape (batch, n, k)
        Angles, rad.
    band : float
        Half-width of the band, rad.

    Returns
    -------
    ndarray, shape (batch,)
        Return times, s (NaN: not returned).
    """
    t = np.asarray(t, dtype=np.float64)
    outside = np.any(np.abs(np.asarray(q, dtype=np.float64)) > band, axis=-1)  # (batch, n)
    n = outside.shape[1]
    last = n - 1 - np.argmax(outside[:, ::-1], axis=1)  # last outside index
    last = np.where(outside.any(axis=1), last, -1)
    out = np.where(last + 1 < n, t[np.minimum(last + 1, n - 1)], np.nan)
    return np.where(outside[:, -1], np.nan, out)


def overshoot(q: ArrayLike) -> FloatArray:
    """Per-column overshoot of ``q`` (n, k), rad (see module docstring).

    Parameters
    ----------
    q : array_like, shape (n, k)
        Angles, rad.

    Returns
    -------
    ndarray, shape (k,)
        Overshoot per column, rad (>= 0).
    """
    q = np.asarray(q, dtype=np.float64)
    dominant = q[np.abs(q).argmax(axis=0), np.arange(q.shape[1])]
    opposite = -np.sign(dominant) * q
    result: FloatArray = np.maximum(opposite.max(axis=0), 0.0)
    return result


def zero_crossings(q: ArrayLike, band: float) -> tuple[int, ...]:
    """Per-column sign changes of ``q`` (n, k) among samples with ``|q| > band``.

    Parameters
    ----------
    q : array_like, shape (n, k)
        Angles, rad.
    band : float
        Samples with ``|q| <= band`` (rad) are ignored.

    Returns
    -------
    tuple of int
        Sign changes per column.
    """
    q = np.asarray(q, dtype=np.float64)
    counts = []
    for col in q.T:
        signs = np.sign(col[np.abs(col) > band])
        counts.append(int(np.count_nonzero(signs[1:] != signs[:-1])))
    return tuple(counts)


def feasibility(t: ArrayLike, u: ArrayLike, torque_limit: ArrayLike, *, tol: float = 1e-9) -> dict[str, list[float]]:
    """Actuator feasibility of torques ``u`` (n, 2) against per-joint limits (N·m).

    Returns ``peak_over_limit`` (max |u_i| / limit_i), ``time_saturated`` (s with
    |u_i| >= limit_i - tol, trapezoidal over samples) and ``fraction_saturated``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s.
    u : array_like, shape (n, 2)
        Joint torques, N·m.
    torque_limit : array_like
        Limit per joint (scalar or 2 values), N·m.
    tol : float, keyword-only
        Slack below the limit that still counts as saturated, N·m.

    Returns
    -------
    dict of str to list of float
        ``peak_over_limit`` (dimensionless), ``time_saturated`` (s) and
        ``fraction_saturated``, each a value per joint.
    """
    t = np.asarray(t, dtype=np.float64)
    u = np.abs(np.asarray(u, dtype=np.float64))
    limit = np.broadcast_to(np.asarray(torque_limit, dtype=np.float64), (2,))
    at_limit = (u >= limit - tol).astype(float)
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    sat = np.sum(0.5 * (at_limit[1:] + at_limit[:-1]) * np.diff(t)[:, None], axis=0) if t.size > 1 else np.zeros(2)
    return {
        "peak_over_limit": (u.max(axis=0) / limit).tolist(),
        "time_saturated": sat.tolist(),
        "fraction_saturated": (sat / span if span > 0 else np.zeros(2)).tolist(),
    }


@dataclass(frozen=True)
class Metrics:
    """Scalar summary of one trajectory.

    Attributes
    ----------
    return_time : float or None
        s, see module docstring.
    band : float
        Band used for ``return_time``, rad.
    overshoot : tuple of 2 floats
        rad, [q1, q2].
    peak_torque : tuple of 2 floats
        max |u_i|, N·m, [ankle, hip].
    peak_angle : tuple of 2 floats
        max |q_i|, rad.
    zero_crossings : tuple of 2 ints
        Oscillations of q1, q2 (see module docstring).
    effort : tuple of 2 floats
        ∫ u_i² dt, N²·m²·s.
    event : Event
        The failure that ended the run, :attr:`Event.NONE` if it ran to the end.
    event_time : float or None
        s.
    """

    return_time: float | None
    band: float
    overshoot: tuple[float, float]
    peak_torque: tuple[float, float]
    peak_angle: tuple[float, float]
    zero_crossings: tuple[int, int]
    effort: tuple[float, float]
    event: Event
    event_time: float | None

    @property
    def failed(self) -> bool:
        """A failure event ended the run."""
        return self.event.failed

    @property
    def diverged(self) -> bool:
        """The robot fell (|q| past the divergence limit)."""
        return self.event is Event.DIVERGED

    @property
    def recovered(self) -> bool:
        """No failure and back inside the band before the end."""
        return not self.failed and self.return_time is not None

    def as_dict(self) -> dict[str, object]:
        """JSON-ready mapping."""
        return {
            "return_time": self.return_time,
            "band": self.band,
            "overshoot": list(self.overshoot),
            "peak_torque": list(self.peak_torque),
            "peak_angle": list(self.peak_angle),
            "zero_crossings": list(self.zero_crossings),
            "effort": list(self.effort),
            "event": self.event.label,
            "event_time": self.event_time,
            "recovered": self.recovered,
        }


def compute_metrics(
    t: ArrayLike,
    x: ArrayLike,
    u: ArrayLike,
    *,
    band: float | None = None,
    event: Event = Event.NONE,
    event_time: float | None = None,
) -> Metrics:
    """Metrics of one sampled trajectory: ``t`` (n,), ``x`` (n, 4), ``u`` (n, 2).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s.
    x : array_like, shape (n, 4)
        States, rad and rad/s.
    u : array_like, shape (n, 2)
        Joint torques, N·m.
    band : float, optional, keyword-only
        Return band, rad; default :func:`default_band`.
    event : Event, keyword-only
        What ended the run.
    event_time : float, optional, keyword-only
        When, s.

    Returns
    -------
    Metrics
        Return time, overshoot, peaks, zero crossings, effort and the event.
    """
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    band = default_band(x) if band is None else float(band)
    event = Event(event)
    ret = None if event.failed else return_time(t, x[:, :2], band)
    if t.size > 1:
        eff = np.sum(0.5 * (u[1:] ** 2 + u[:-1] ** 2) * np.diff(t)[:, None], axis=0)
    else:
        eff = np.zeros(2)
    os_ = overshoot(x[:, :2])
    peak = np.abs(u).max(axis=0)
    peak_q = np.abs(x[:, :2]).max(axis=0)
    crossings = zero_crossings(x[:, :2], band)
    return Metrics(
        return_time=ret,
        band=band,
        overshoot=(float(os_[0]), float(os_[1])),
        peak_torque=(float(peak[0]), float(peak[1])),
        peak_angle=(float(peak_q[0]), float(peak_q[1])),
        zero_crossings=(crossings[0], crossings[1]),
        effort=(float(eff[0]), float(eff[1])),
        event=event,
        event_time=event_time,
    )

"""Time grids shared by the simulators: the sample times of a run and the controller's hold."""

from __future__ import annotations

import math

import numpy as np

from biped_balance.model.dynamics import FloatArray

__all__ = ["SimulationError", "check_positive", "hold_steps", "time_grid"]


class SimulationError(ValueError):
    """A simulation request is invalid or cannot be integrated as asked."""


def check_positive(name: str, value: float) -> float:
    """``value`` as a float if it is a finite number > 0, else a :class:`SimulationError` naming ``name``.

    Parameters
    ----------
    name : str
        Name in the error message.
    value : float
        The value to check, in its own unit.

    Returns
    -------
    float
        ``value``.

    Raises
    ------
    SimulationError
        If ``value`` is not a finite number > 0.
    """
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise SimulationError(f"{name} must be finite and > 0 (got {value})")
    return float(value)


def time_grid(duration: float, dt: float) -> FloatArray:
    """Sample times ``0, dt, …, duration`` (n + 1,), s; ``duration`` must be a whole multiple of ``dt``.

    Parameters
    ----------
    duration : float
        Horizon, s (> 0).
    dt : float
        Step, s (> 0).

    Returns
    -------
    ndarray, shape (n + 1,)
        Sample times, s, ``n = duration / dt``.

    Raises
    ------
    SimulationError
        If either is not > 0 or ``duration`` is not a multiple of ``dt``.

    Examples
    --------
    >>> time_grid(0.5, 0.1)
    array([0. , 0.1, 0.2, 0.3, 0.4, 0.5])
    """
    duration = check_positive("duration", duration)
    dt = check_positive("dt", dt)
    n = round(duration / dt)
    if n < 1 or abs(n * dt - duration) > 1e-9 * duration:
        raise SimulationError(f"duration ({duration} s) must be a whole multiple of dt ({dt} s)")
    return np.arange(n + 1, dtype=np.float64) * dt


def hold_steps(period: float | None, dt: float) -> int | None:
    """Steps of ``dt`` per controller ``period`` (zero-order hold); None: no period (control every step).

    Parameters
    ----------
    period : float or None
        Controller period, s.
    dt : float
        Simulation step, s.

    Returns
    -------
    int or None
        ``period / dt``, or None for no period.

    Raises
    ------
    SimulationError
        If ``period`` is not a whole multiple of ``dt``.
    """
    if period is None:
        return None
    period = check_positive("period", period)
    steps = round(period / dt)
    if steps < 1 or abs(steps * dt - period) > 1e-9 * period:
        raise SimulationError(f"period ({period} s) must be a whole multiple of dt ({dt} s)")
    return steps

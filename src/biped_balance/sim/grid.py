"""Time grids shared by the simulators: the sample times of a run and the controller's hold."""

from __future__ import annotations

import math

import numpy as np

from biped_balance.model.dynamics import FloatArray

__all__ = ["MAX_STEPS", "SimulationError", "check_positive", "hold_steps", "step_count", "time_grid"]

MAX_STEPS = 100_000_000
"""Most steps of one time grid (0.8 GB for the sample times alone; the commands cap far lower)."""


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


def step_count(
    duration: float, dt: float, *, names: tuple[str, str] = ("duration", "dt"), cap: float = MAX_STEPS
) -> int:
    """``round(duration / dt)``, once the quotient is known finite and at most ``cap``.

    A :class:`SimulationError` names both quantities (``names``) otherwise: ``round`` of an
    infinite quotient (1e308 s, or a step of 1e-300 s) would raise, and a huge one allocate.

    Parameters
    ----------
    duration : float
        Time to divide into steps, s (finite, > 0): a run's horizon or a controller period.
    dt : float
        Step, s (finite, > 0).
    names : tuple of 2 str, keyword-only
        Names of ``duration`` and ``dt`` in the error messages.
    cap : float, keyword-only
        Most steps allowed; :data:`MAX_STEPS` by default.

    Returns
    -------
    int
        ``round(duration / dt)``, the number of steps (0 if ``duration < dt / 2``).

    Raises
    ------
    SimulationError
        If ``duration`` or ``dt`` is not a finite number > 0, or ``duration / dt``
        exceeds ``cap``.

    Examples
    --------
    >>> step_count(4.0, 2e-3)
    2000
    """
    duration = check_positive(names[0], duration)
    dt = check_positive(names[1], dt)
    n = duration / dt
    if not n <= cap:  # also inf and nan
        raise SimulationError(f"{names[0]} / {names[1]} = {duration:g} s / {dt:g} s = {n:.3g} steps; at most {cap:.3g}")
    return round(n)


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
    n = step_count(duration, dt)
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
    steps = step_count(period, dt, names=("period", "dt"))
    if steps < 1 or abs(steps * dt - period) > 1e-9 * period:
        raise SimulationError(f"period ({period} s) must be a whole multiple of dt ({dt} s)")
    return steps

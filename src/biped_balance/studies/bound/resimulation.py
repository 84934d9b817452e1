"""Open-loop re-simulation of an optimal torque history on the toolkit's own simulator.

What certifies a bound (:mod:`biped_balance.studies.bound.study`): the optimiser's torque history, held
over each interval, drives :func:`biped_balance.sim.simulate.simulate_torque`
(RK4, the toolkit's failure events) from the pushed state; the motion must be
event-free with every margin >= 0 (:attr:`Margins.survived`) and follow the
optimiser's states (:attr:`Margins.tracks`).  :func:`replay` does it from a
stored torque history alone (a ``bound.json`` record), without CasADi.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from biped_balance.model.contact import balance_quantities
from biped_balance.model.dynamics import FloatArray, param_vector
from biped_balance.model.params import TwoLinkParams
from biped_balance.sim.result import Trajectory
from biped_balance.sim.simulate import simulate_torque
from biped_balance.studies.bound.ocp import OcpSolution
from biped_balance.studies.bound.recovery_model import OcpSettings, locked_hip_terms

__all__ = ["Margins", "half_step_deviation", "open_loop_torque", "replay", "resimulate"]


@dataclass(frozen=True)
class Margins:
    """Smallest margins of a re-simulated trajectory (negative: violated).

    Attributes
    ----------
    event : str
        The simulator's failure event (``"none"``: survived).
    toe, heel : float
        CoP distance inside the toe / heel, m.
    friction : float
        ``mu - max |Fx| / Fz``.
    normal_force : float
        Smallest vertical ground force, N.
    torque : float
        Smallest ``limit - |tau|`` over both joints, N·m (the hip's holding torque included).
    velocity : float
        Smallest ``limit - |dq|``, rad/s.
    joint_range : float
        Smallest distance inside the joint ranges, rad.
    deviation : float
        Largest |x_sim - x_ocp| at the OCP's nodes (rad and rad/s).
    final : float
        max |x| at the horizon (0 is rest upright).
    """

    event: str
    toe: float
    heel: float
    friction: float
    normal_force: float
    torque: float
    velocity: float
    joint_range: float
    deviation: float
    final: float

    @property
    def tracks(self) -> bool:
        """The re-simulation follows the optimiser (deviation and final state within 0.01 rad, rad/s).

        Without it an event-free re-simulation proves nothing about the optimum: an
        open-loop unstable plant amplifies any difference between the optimiser's
        discrete dynamics and the simulator's, and the re-simulated motion is then
        another one, not at rest at the horizon.  With ``resim_dt = dt / substeps``
        the two are the same RK4 and only rounding is amplified.
        """
        return self.deviation <= 1e-2 and self.final <= 1e-2

    @property
    def survived(self) -> bool:
        """No failure event and every margin >= 0."""
        values = (self.toe, self.heel, self.friction, self.normal_force, self.torque, self.velocity, self.joint_range)
        return self.event == "none" and min(values) >= 0


def open_loop_torque(
    params: TwoLinkParams, mode: str, control: FloatArray, dt: float
) -> Callable[[float, FloatArray], FloatArray]:
    """A torque history ``control`` (N, 2) held over intervals of ``dt`` s, as ``(t, x) -> u``.

    The form :func:`simulate_torque` takes (open loop).  In ``hip`` mode the
    ankle torque is 0; in ``ankle`` mode the hip torque is the lock's
    constraint torque at the current state
    (:func:`~biped_balance.studies.bound.recovery_model.locked_hip_terms`), so that the hip
    stays locked in the two-link simulator.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    mode : {"ankle", "hip", "ankle+hip"}
        The actuation mode (``hip``: ankle torque 0; ``ankle``: the hip held locked).
    control : ndarray, shape (N, 2)
        Torques ``[tau1, tau2]`` held over each interval, N·m (the last one held past the end).
    dt : float
        Hold interval, s.

    Returns
    -------
    callable
        ``torque(t, x)``: the torques (2,), N·m, at time ``t`` (s) and state ``x`` (4,).
    """
    control, p = np.asarray(control, dtype=np.float64), param_vector(params)
    n = control.shape[0]

    def torque(t: float, x: FloatArray) -> FloatArray:
        u = control[min(math.floor(t / dt + 1e-9), n - 1)].copy()
        if mode == "hip":
            u[0] = 0.0
        elif mode == "ankle":
            u[1] = locked_hip_terms(x[0], x[2], u[0], p)[1]
        return u

    return torque


def _open_loop(
    params: TwoLinkParams, mode: str, control: FloatArray, x0: FloatArray, ocp: OcpSettings, dt: float
) -> Trajectory:
    """The toolkit's simulator (RK4 at ``dt``, its failure events) under the torque history ``control``."""
    torque = open_loop_torque(params, mode, control, ocp.dt)
    return simulate_torque(params, torque, x0, duration=ocp.horizon, dt=dt, criteria=ocp.criteria)


def resimulate(
    params: TwoLinkParams, mode: str, solution: OcpSolution, ocp: OcpSettings, *, dt: float
) -> tuple[Trajectory, Margins]:
    """Open-loop re-simulation of an optimal trajectory, and its margins.

    The deviation is measured at every RK4 point of the optimiser that the
    re-simulation passes through (at the holds' ends otherwise).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    mode : {"ankle", "hip", "ankle+hip"}
        The actuation mode (``hip``: ankle torque 0; ``ankle``: the hip held locked).
    solution : OcpSolution
        The optimiser's solution (its ``control`` and states).
    ocp : OcpSettings
        The settings the solution was computed with (limits, criteria, hold and horizon).
    dt : float, keyword-only
        RK4 step of the re-simulation, s (a divisor of ``ocp.dt``).

    Returns
    -------
    trajectory : Trajectory
        The re-simulated motion over ``ocp.horizon``.
    margins : Margins
        Its smallest margins against the limits, and its deviation from ``solution``.
    """
    ratio = ocp.dt / ocp.substeps / dt
    fine = abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1
    reference, every = (solution.x_fine, round(ratio)) if fine else (solution.x, round(ocp.dt / dt))
    return replay(params, mode, solution.control, solution.x[0], ocp, dt=dt, reference=reference, every=every)


def replay(
    params: TwoLinkParams,
    mode: str,
    control: FloatArray,
    x0: FloatArray,
    ocp: OcpSettings,
    *,
    dt: float,
    reference: FloatArray,
    every: int,
) -> tuple[Trajectory, Margins]:
    """Open-loop simulation of a torque history from ``x0`` (4,), and its margins against the limits.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    mode : {"ankle", "hip", "ankle+hip"}
        The actuation mode (``hip``: ankle torque 0; ``ankle``: the hip held locked).
    control : ndarray (N, 2)
        Torques held over each interval of ``ocp.dt``, N·m.
    x0 : ndarray (4,)
        State just after the push ``[q1, q2, dq1, dq2]``, rad and rad/s.
    ocp : OcpSettings
        The limits and failure criteria the margins are measured against.
    dt : float, keyword-only
        RK4 step of the simulation, s (a divisor of ``ocp.dt``).
    reference : ndarray (K, 4)
        The states the motion should pass through, every ``every`` simulator
        steps of ``dt`` (for :attr:`Margins.deviation`).
    every : int, keyword-only
        Simulator steps between two reference states.

    Returns
    -------
    trajectory : Trajectory
        The simulated motion over ``ocp.horizon`` (stopped at a failure event).
    margins : Margins
        Its smallest margins against the limits, and its deviation from ``reference``.
    """
    s = ocp
    crit = s.criteria
    assert crit.foot is not None
    traj = _open_loop(params, mode, control, np.asarray(x0, dtype=np.float64), s, dt)
    bq = balance_quantities(traj.x, traj.u, params, foot=crit.foot, stance=crit.stance)
    (lo1, hi1), (lo2, hi2) = crit.joint_range or ((-math.inf, math.inf), (-math.inf, math.inf))
    q = traj.x[:, :2]
    nodes = traj.x[::every]
    k = min(len(nodes), len(reference))
    margins = Margins(
        event=traj.metrics.event.label,
        toe=float(bq.toe_margin.min()),
        heel=float(bq.heel_margin.min()),
        friction=float(crit.friction_coefficient - bq.friction_ratio.max()),
        normal_force=float(bq.grf[:, 1].min()),
        torque=float((np.asarray(s.torque_limit) - np.abs(traj.u)).min()),
        velocity=float((np.asarray(s.velocity_limit) - np.abs(traj.x[:, 2:])).min()),
        joint_range=float(np.min([q[:, 0] - lo1, hi1 - q[:, 0], q[:, 1] - lo2, hi2 - q[:, 1]])),
        deviation=float(np.abs(nodes[:k] - np.asarray(reference)[:k]).max()),
        final=float(np.abs(traj.x[-1]).max()) if not traj.metrics.event.failed else math.inf,
    )
    return traj, margins


def half_step_deviation(
    params: TwoLinkParams, mode: str, solution: OcpSolution, ocp: OcpSettings, *, dt: float
) -> float:
    """Largest |x| difference between ``solution`` and its re-simulation at half the step, rad and rad/s.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    mode : {"ankle", "hip", "ankle+hip"}
        The actuation mode (``hip``: ankle torque 0; ``ankle``: the hip held locked).
    solution : OcpSolution
        The optimiser's solution.
    ocp : OcpSettings
        The settings the solution was computed with.
    dt : float, keyword-only
        The re-simulation's step, s; this one runs at ``dt / 2``.

    Returns
    -------
    float
        Largest ``|x_sim - x_ocp|`` at the holds' ends, rad and rad/s.
    """
    traj = _open_loop(params, mode, solution.control, solution.x[0], ocp, 0.5 * dt)
    nodes = traj.x[:: round(ocp.dt / (0.5 * dt))]
    k = min(len(nodes), len(solution.x))
    return float(np.abs(nodes[:k] - solution.x[:k]).max())

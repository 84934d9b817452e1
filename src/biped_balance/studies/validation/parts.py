"""Parts of the validation protocol (:mod:`biped_balance.studies.validation.study`): the overlay push, the paper's
cases, the Coulomb study and NAO's instant response; with the protocol's constants and helpers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from biped_balance.control.analysis import zoh
from biped_balance.control.dlqr import discrete_controller
from biped_balance.control.law import Controller, lqr_controller, lqr_plus_pd
from biped_balance.control.lqr import PAPER_R_SCALE, lqr
from biped_balance.control.strategies import Strategy, StrategySettings, strategy_controller
from biped_balance.model.contact import balance_quantities
from biped_balance.model.dynamics import FloatArray, mass_matrix
from biped_balance.model.events import Event
from biped_balance.model.linearize import linearize
from biped_balance.model.params import TwoLinkParams, preset
from biped_balance.model.pushes import Push
from biped_balance.mujoco.cache import ModelCache
from biped_balance.mujoco.multibody import NaoRun
from biped_balance.mujoco.nao import lumped_acceleration, run_nao
from biped_balance.mujoco.twin import TwinRun, run_twin
from biped_balance.sim.kernel import BatchMetrics, run_batch
from biped_balance.sim.metrics import return_time
from biped_balance.sim.result import Trajectory
from biped_balance.sim.simulate import simulate

__all__ = [
    "COP_FROM",
    "COULOMB_MODES",
    "DT",
    "IMPULSES",
    "MODELS",
    "OVERLAY_PUSH",
    "PAPER_CASES",
    "PAPER_X0",
    "PINNED",
    "PREDICTIONS",
    "PULSE",
    "VALIDATED_STRATEGIES",
    "Overlay",
    "OverlayRuns",
    "PaperCase",
    "PaperCases",
    "finite_or_none",
    "instant_response",
    "kernel_run",
    "overlay",
    "paper_cases",
    "paper_r_radius",
    "peak_torque",
    "return_to",
]

VALIDATED_STRATEGIES: tuple[Strategy, ...] = ("combined", "ankle", "lqr+pd")
"""The strategies validated against MuJoCo."""
IMPULSES = tuple(float(v) for v in np.linspace(-3.0, 3.0, 25))
MODELS = ("twin", "nao")
"""The MuJoCo models a prediction is checked against: the floor twin and NAO's multi-body model."""
PREDICTIONS = ("linear", "nonlinear")
"""The toolkit's predictions: its linear and nonlinear two-link closed loops."""
OVERLAY_PUSH = 1.0
"""The push of the overlay figure (N·s), recovered by every model with the combined LQR."""
PULSE = 0.01  # s: MuJoCo's force pulse for an impulse push (run_twin/run_nao default)
COP_FROM = 0.02  # s: CoP compared from the end of the 10 ms push pulse plus one period
PAPER_CASES = tuple(
    (name, ctrl, dist)
    for name in ("paper-mid", "paper-golden")
    for ctrl in ("hip", "lqr+pd", "dlqr")
    for dist in ("lower", "upper")
)
PAPER_X0 = {"lower": (0.35, 0.0, 0.0, 0.0), "upper": (0.0, 0.35, 0.0, 0.0)}
DT = 1e-3
COULOMB_MODES = ("frictionloss", "tanh", "none")
PINNED = {"floor": False, "joint_range": None, "torque_limit": (1e6, 1e6)}
"""Twin options of the paper's cases: foot welded, no joint range, no torque limit."""


def finite_or_none(v: float | None) -> float | None:
    """``v`` as a float, None if it is None or not finite.

    Parameters
    ----------
    v : float or None
        A value (a NaN return time, say).

    Returns
    -------
    float or None
        ``float(v)``, or None for None, NaN and infinities (JSON has no NaN).
    """
    return None if v is None or not math.isfinite(v) else float(v)


def return_to(t: Any, q: Any, band: float, reference: Any = 0.0) -> float | None:
    """Return time of ``q`` (n, 2) to ``reference`` within ``band``, s (None: not back).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s.
    q : array_like, shape (n, 2)
        Joint angles ``[q1, q2]``, rad.
    band : float
        Half-width of the band around ``reference``, rad.
    reference : float or array_like, shape (2,)
        The angles returned to, rad (NAO's standing posture, say).

    Returns
    -------
    float or None
        Earliest time after which both angles stay in the band, s; None if the last sample is out.
    """
    return return_time(t, np.asarray(q) - reference, band)


def peak_torque(u: FloatArray) -> list[float]:
    """max |u| per joint of ``u`` (n, 2), N·m.

    Parameters
    ----------
    u : ndarray, shape (n, 2)
        Joint torques ``[tau1, tau2]`` over time, N·m.

    Returns
    -------
    list of 2 floats
        ``[max |tau1|, max |tau2|]``, N·m.
    """
    return [float(v) for v in np.abs(u).max(axis=0)]


def kernel_run(
    params: TwoLinkParams, controller: Controller, push: Push, duration: float, period: float, s: StrategySettings
) -> BatchMetrics:
    """One recorded kernel run from upright (its state frozen after an event).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    controller : Controller
        The control law.
    push : Push
        The push at ``t = 0``.
    duration : float
        Simulated time, s.
    period : float
        Controller period with zero-order hold, s (a multiple of the 1 ms step ``DT``).
    s : StrategySettings
        The failure criteria and the recovery band (rad) of the run.

    Returns
    -------
    BatchMetrics
        The run's metrics with its record (``t``, ``x``, ``u``), at the 1 ms steps of ``DT``.
    """
    return run_batch(
        params,
        controller,
        np.zeros((1, 4)),
        duration=duration,
        dt=DT,
        pushes=[push],
        criteria=s.criteria,
        band=s.band,
        period=period,
        record=True,
    )


@dataclass(frozen=True, eq=False)
class OverlayRuns:
    """The runs of the overlay, for its figure: toolkit linear and nonlinear (1 ms), twin, NAO, NAO welded knees."""

    linear: Trajectory
    nonlinear: Trajectory
    twin: TwinRun
    nao: NaoRun
    locked: NaoRun
    zmp: FloatArray
    cop: FloatArray
    stride: int


@dataclass(frozen=True, eq=False)
class Overlay:
    """One recovering push on everything (see :func:`overlay`); ``runs`` are the trajectories, the rest numbers.

    The mappings are keyed by prediction or model (``"linear"``, ``"nonlinear"``,
    ``"twin"``, ``"nao"`` and variants); angles in rad, torques in N·m, CoP in m.
    """

    push: float
    max_angle_difference: Mapping[str, list[float]]
    return_time: Mapping[str, float | None]
    peak_torque: Mapping[str, list[float]]
    peak_q1: Mapping[str, float]
    linear_damping: list[float]
    final_q: Mapping[str, list[float]]
    peak_knee: float
    peak_knee_torque: float
    fell: Mapping[str, bool]
    nonlinear_event: str
    cop_from: float
    twin_cop_minus_zmp: float
    twin_cop_minus_toolkit_cop: float
    nao_cop_minus_zmp: float
    nao_cop_minus_toolkit_cop: float
    nao_cop_minus_toolkit_cop_from_standing: float
    runs: OverlayRuns = field(repr=False)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (without the runs)."""
        keys = [k for k in self.__dataclass_fields__ if k != "runs"]
        return {k: (dict(v) if isinstance(v, Mapping) else v) for k in keys for v in (getattr(self, k),)}


def overlay(
    params: TwoLinkParams,
    *,
    period: float,
    duration: float,
    delay: int,
    standing: NaoRun,
    models: ModelCache,
) -> Overlay:
    """The combined LQR under :data:`OVERLAY_PUSH` at the trunk's CoM on every prediction and model.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants of the toolkit's predictions and the twin.
    period : float, keyword-only
        Controller period, s (a multiple of the 1 ms step ``DT`` and of MuJoCo's step).
    duration : float, keyword-only
        Simulated time, s.
    delay : int, keyword-only
        MuJoCo's measurement delay, periods.
    standing : NaoRun
        NAO standing unpushed under the same law: its final posture and CoP are the
        references of the ``from_standing`` differences.
    models : ModelCache, keyword-only
        Compiles each MuJoCo model once for every run of the protocol.

    Returns
    -------
    Overlay
        The differences, return times (s), peak torques (N·m) and CoP gaps (m) of the push,
        with the runs for the figure.
    """
    settings = StrategySettings(duration=duration, dt=DT)
    runs, batch = _overlay_runs(params, settings, period=period, duration=duration, delay=delay, models=models)
    linear, nonlinear, twin, nao, locked = runs.linear, runs.nonlinear, runs.twin, runs.nao, runs.locked
    stride, zmp, cop = runs.stride, runs.zmp, runs.cop
    eq = standing.q[-1]
    ref = nonlinear.x[::stride]

    def diff(q: Any, shift: Any = 0.0) -> list[float]:
        n = min(len(q), ref.shape[0])
        return np.abs(np.asarray(q)[:n] - shift - ref[:n, :2]).max(axis=0).tolist()

    n_twin, n_nao = min(twin.t.size, ref.shape[0]), min(nao.t.size, ref.shape[0])
    # from the end of the push pulse on: the toolkit's impulse is instantaneous, MuJoCo's lasts 10 ms
    after = int(np.searchsorted(twin.t, COP_FROM - 1e-12))
    static = float(balance_quantities(np.zeros(4), np.zeros(2), params).cop)  # upright, at rest

    def worst(a: Any, b: Any, n: int) -> float:
        return float(np.nanmax(np.abs(np.asarray(a)[after:n] - np.asarray(b)[after:n])))

    band = settings.band
    return Overlay(
        push=OVERLAY_PUSH,
        max_angle_difference={  # vs the nonlinear prediction, rad [q1, q2]
            "linear": diff(linear.x[::stride, :2]),
            "twin": diff(twin.q),
            "nao": diff(nao.q),
            "nao_from_standing": diff(nao.q, eq),
            "nao_locked_knee_from_standing": diff(locked.q, eq),
            "nao_servo_minus_locked": np.abs(nao.q - locked.q).max(axis=0).tolist(),
        },
        return_time={
            "linear": linear.metrics.return_time,
            "nonlinear": finite_or_none(float(batch.return_time[0])),
            "twin": return_to(twin.t, twin.q, band),
            "nao": return_to(nao.t, nao.q, band, eq),
            "nao_locked_knee": return_to(locked.t, locked.q, band, eq),
        },
        peak_torque={
            "linear": list(linear.metrics.peak_torque),
            "nonlinear": batch.peak_torque[0].tolist(),
            "twin": peak_torque(twin.u),
            "nao": peak_torque(nao.u),
        },
        peak_q1={
            "linear": float(np.abs(linear.x[:, 0]).max()),
            "nonlinear": float(np.abs(nonlinear.x[:, 0]).max()),
            "twin": float(np.abs(twin.x[:, 0]).max()),
            "nao": float(np.abs(nao.q[:, 0] - eq[0]).max()),
        },
        linear_damping=linearize(params, model="physical", actuation="ankle+hip").F.diagonal().tolist(),
        final_q={
            "nonlinear": nonlinear.x[-1, :2].tolist(),
            "twin": twin.x[-1, :2].tolist(),
            "nao_from_standing": (nao.q[-1] - eq).tolist(),
        },
        peak_knee=float(np.abs(nao.knee).max()),
        peak_knee_torque=float(np.abs(nao.joint_torque[:, 4:]).max()),
        fell={"twin": twin.failed, "nao": nao.failed, "nao_locked_knee": locked.failed},
        nonlinear_event=nonlinear.event.label,
        cop_from=COP_FROM,
        twin_cop_minus_zmp=worst(twin.cop, zmp, n_twin),
        twin_cop_minus_toolkit_cop=worst(twin.cop, cop, n_twin),
        nao_cop_minus_zmp=worst(nao.cop, zmp, n_nao),
        nao_cop_minus_toolkit_cop=worst(nao.cop, cop, n_nao),
        # the NAO's standing CoP is where its real CoM stands, not on the link line
        nao_cop_minus_toolkit_cop_from_standing=worst(nao.cop - standing.cop[-1], cop - static, n_nao),
        runs=runs,
    )


def _overlay_runs(
    params: TwoLinkParams,
    settings: StrategySettings,
    *,
    period: float,
    duration: float,
    delay: int,
    models: ModelCache,
) -> tuple[OverlayRuns, BatchMetrics]:
    """The overlay push on the linear and nonlinear predictions, the twin and NAO (knee servo and welded)."""
    height = params.l1 + params.lc2
    controller = strategy_controller("combined", params, settings)
    push = Push("impulse", OVERLAY_PUSH, height)
    kw: dict[str, Any] = {"duration": duration, "dt": DT, "push": push, "criteria": settings.criteria, "period": period}
    linear = simulate(params, controller, np.zeros(4), dynamics="linear", method="rk4", **kw)
    batch = kernel_run(params, controller, push, duration, period, settings)
    assert batch.t is not None and batch.x is not None and batch.u is not None
    # the whole record, frozen after an event (as the figure and the differences use it)
    nonlinear = Trajectory(t=batch.t, x=batch.x[0], u=batch.u[0], event=Event(int(batch.event[0])))
    runs: dict[str, Any] = {"period": period, "duration": duration, "push": push, "delay": delay}
    twin = run_twin(params, controller, np.zeros(4), model=models.twin(params), **runs)
    nao = run_nao(controller, model=models.nao(), **runs)
    locked = run_nao(controller, model=models.nao(knee="locked"), **runs)
    balance = balance_quantities(nonlinear.x, nonlinear.u, params)
    stride = round(period / DT)
    zmp, cop = balance.zmp[::stride], balance.cop[::stride]
    overlay_runs = OverlayRuns(
        linear=linear, nonlinear=nonlinear, twin=twin, nao=nao, locked=locked, zmp=zmp, cop=cop, stride=stride
    )
    return overlay_runs, batch


@dataclass(frozen=True)
class PaperCase:
    """One of the paper's cases at the DCM period on the toolkit (sampled and continuous) and the pinned twin."""

    preset: str
    controller: str
    disturbance: str
    sampled_spectral_radius: float
    toolkit_event: str
    toolkit_continuous_event: str
    return_time_toolkit: float | None
    return_time_toolkit_continuous: float | None
    return_time_twin: float | None
    peak_torque_toolkit: list[float]
    peak_torque_twin: list[float]
    max_angle_difference: list[float]
    twin_fell: bool


@dataclass(frozen=True, eq=False)
class PaperCases:
    """The paper's cases (:func:`paper_cases`); ``toolkit`` and ``twins`` are the runs of the figure."""

    rows: tuple[PaperCase, ...]
    duration: float
    R: float
    sampled_spectral_radius_R_1e_11: Mapping[str, float]
    toolkit: BatchMetrics = field(repr=False)
    twins: tuple[TwinRun, ...] = field(repr=False)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (without the runs)."""
        return {
            "rows": [r.__dict__ for r in self.rows],
            "duration": self.duration,
            "R": self.R,
            "sampled_spectral_radius_R_1e-11": dict(self.sampled_spectral_radius_R_1e_11),
        }


def paper_r_radius(name: str, period: float) -> float:
    """Spectral radius of the paper's R = 1e-11 hip LQR on preset ``name`` sampled at ``period`` (ZOH).

    Parameters
    ----------
    name : str
        A preset of :func:`~biped_balance.model.params.preset` (``"paper-mid"``, ``"paper-golden"``).
    period : float
        Sampling period, s.

    Returns
    -------
    float
        Largest ``|eigenvalue|`` of the sampled closed loop (> 1: unstable when sampled).
    """
    lin = linearize(preset(name), model="physical", actuation="hip")
    Ad, Bd = zoh(lin.A, lin.B, period)
    K = lqr(lin, Q=np.eye(4), R=PAPER_R_SCALE).K
    return float(np.abs(np.linalg.eigvals(Ad - Bd @ K)).max())


def paper_cases(period: float, duration: float, *, models: ModelCache) -> PaperCases:
    """The paper's four cases with R = 1 on the pinned twin, against the toolkit at the same period.

    Parameters
    ----------
    period : float
        Controller period, s (a multiple of the 1 ms step ``DT``).
    duration : float
        Simulated time, s.
    models : ModelCache, keyword-only
        Compiles each MuJoCo model once for every run of the protocol.

    Returns
    -------
    PaperCases
        One row per case of ``PAPER_CASES``, the sampled spectral radii of the paper's
        R = 1e-11, and the runs for the figure.
    """
    radius = {name: paper_r_radius(name, period) for name in ("paper-mid", "paper-golden")}
    cases = []
    for name, ctrl, _ in PAPER_CASES:
        lin = linearize(preset(name), model="physical", actuation="hip")
        design = lqr(lin, Q=np.eye(4), R=1.0)
        if ctrl == "dlqr":  # the paper's own weights, designed for the sampled plant
            cases.append(discrete_controller(lin, period, Q=np.eye(4), R=PAPER_R_SCALE))
        else:
            cases.append(lqr_controller(design) if ctrl == "hip" else lqr_plus_pd(design, 20.0, 2.0))
    band = 0.02 * 0.35  # the reproduction's band: 2 % of the disturbance
    runs = {
        key: run_batch(
            [preset(name) for name, _, _ in PAPER_CASES],
            cases,
            np.array([PAPER_X0[dist] for _, _, dist in PAPER_CASES]),
            duration=duration,
            dt=DT,
            band=band,
            period=value,
            record=key == "sampled",
        )
        for key, value in (("sampled", period), ("continuous", None))
    }
    sampled, continuous = runs["sampled"], runs["continuous"]
    assert sampled.x is not None
    rows, twins = [], []
    stride = round(period / DT)
    for k, (name, ctrl, dist) in enumerate(PAPER_CASES):
        p = preset(name)
        controller = cases[k]
        twin = run_twin(p, controller, PAPER_X0[dist], duration=duration, period=period, model=models.twin(p, **PINNED))
        x_tk = sampled.x[k][::stride]
        n = min(twin.t.size, x_tk.shape[0])
        both = linearize(p, model="physical", actuation="ankle+hip")
        Ad, Bd = zoh(both.A, both.B, period)
        twins.append(twin)
        rows.append(
            PaperCase(
                preset=name,
                controller=ctrl,
                disturbance=dist,
                sampled_spectral_radius=float(np.abs(np.linalg.eigvals(Ad - Bd @ controller.K)).max()),
                toolkit_event=Event(int(sampled.event[k])).label,
                toolkit_continuous_event=Event(int(continuous.event[k])).label,
                return_time_toolkit=finite_or_none(sampled.return_time[k]),
                return_time_toolkit_continuous=finite_or_none(continuous.return_time[k]),
                return_time_twin=return_to(twin.t, twin.q, band),
                peak_torque_toolkit=sampled.peak_torque[k].tolist(),
                peak_torque_twin=peak_torque(twin.u),
                max_angle_difference=np.abs(twin.x[:n, :2] - x_tk[:n, :2]).max(axis=0).tolist(),
                twin_fell=twin.failed,
            )
        )
    return PaperCases(
        rows=tuple(rows),
        duration=duration,
        R=1.0,
        sampled_spectral_radius_R_1e_11=radius,
        toolkit=sampled,
        twins=tuple(twins),
    )


def instant_response(models: ModelCache) -> dict[str, dict[str, list[float]]]:
    """Lumped accelerations of NAO at rest per unit lumped torque against the two-link model's M(0)^-1.

    ``{joint: {"two_link" | "nao_locked_knee" | "nao_knee_servo": [ddq1, ddq2]}}``, rad/s² per N·m.

    Parameters
    ----------
    models : ModelCache
        Compiles NAO's models (knee locked, knee servo; no Coulomb friction) once.

    Returns
    -------
    dict
        For ``"ankle"`` and ``"hip"`` (a unit torque there), the accelerations ``[ddq1, ddq2]``
        of each model, rad/s² per N·m.
    """
    nao = preset("nao")
    locked, servo = models.nao(knee="locked", coulomb=False), models.nao(coulomb=False)
    out = {}
    for name, u in (("ankle", (1.0, 0.0)), ("hip", (0.0, 1.0))):
        out[name] = {
            "two_link": np.linalg.solve(mass_matrix([0.0, 0.0], nao), u).tolist(),
            "nao_locked_knee": lumped_acceleration(u, model=locked).tolist(),
            "nao_knee_servo": lumped_acceleration(u, model=servo).tolist(),
        }
    return out

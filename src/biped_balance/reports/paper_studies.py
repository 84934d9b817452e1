"""The experiments behind ``biped-balance reproduce`` besides figs 2-5.

The R sweep (effort against oscillation), the friction sensitivity of the
hip-only design, and the mass-distribution study on NAO's limits; their
settings (:class:`ReproduceConfig`) and the paper's two disturbances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import cast

from tqdm import tqdm

from biped_balance.control.law import lqr_controller
from biped_balance.control.lqr import LQRDesign, lqr
from biped_balance.control.strategies import Strategy, StrategySettings, strategy_controller
from biped_balance.model.linearize import Model, linearize
from biped_balance.model.params import add_boots, preset
from biped_balance.reports.paper import FIGURES
from biped_balance.sim.result import Trajectory
from biped_balance.sim.simulate import simulate
from biped_balance.studies.search import basin
from biped_balance.studies.search.push import recoverable_push

__all__ = [
    "DISTURBANCES",
    "FrictionPoint",
    "MassPoint",
    "ReproduceConfig",
    "SweepPoint",
    "friction_sensitivity",
    "linear_run",
    "mass_distribution",
    "r_sweep",
]

DISTURBANCES = {"lower": (0.35, 0.0, 0.0, 0.0), "upper": (0.0, 0.35, 0.0, 0.0)}
"""Initial states x0 of the lower- and upper-body disturbances (rad, rad/s)."""


@dataclass(frozen=True)
class ReproduceConfig:
    """Settings of the reproduction.

    Attributes
    ----------
    duration : float
        Simulated time per case, s (long enough to see the paper's 60 s).
    dt : float
        Output sampling interval, s.
    r_values : tuple of float
        R of the sweep (R = r I).
    kp, kd : float
        Ankle PD gains of the LQR + PD case, N·m/rad, N·m·s/rad.
    coulomb_values : tuple of float
        Coulomb friction c1 = c2 of the friction-sensitivity study, N·m.
    boot_mass, boot_height : float
        The boots of the mass-distribution study: total mass on link 1 (kg)
        and its height above the ankle (m); the paper gives no values.
    limit_strategies : tuple of str
        Strategies of the study on NAO's limits.
    limit_grid : int
        Basin-map resolution (N x N over q1, q2) of that study.
    """

    duration: float = 80.0
    dt: float = 1e-3
    r_values: tuple[float, ...] = tuple(10.0**k for k in range(-11, 2))
    kp: float = 20.0
    kd: float = 2.0
    coulomb_values: tuple[float, ...] = (0.0, 0.005, 0.05)
    boot_mass: float = 0.2
    boot_height: float = 0.04
    limit_strategies: tuple[Strategy, ...] = ("combined", "lqr+pd")
    limit_grid: int = 21


@dataclass(frozen=True)
class SweepPoint:
    """One R of the R sweep (paper-mid, upper-body disturbance).

    Attributes
    ----------
    variant : str
        Design model.
    R : float
        R = r I.
    effort : float
        Hip effort of the linear run, N²·m²·s.
    peak_hip_torque : float
        N·m (linear run).
    zero_crossings : int
        Of q1 and q2 together (linear run).
    return_time : float or None
        s (linear run).
    spectral_radius, spectral_abscissa : float
        rad/s.
    nonlinear_return_time, nonlinear_divergence_time : float or None
        s, the same gain on the nonlinear robot.
    nonlinear_peak_hip_torque : float
        N·m.
    """

    variant: str
    R: float
    effort: float
    peak_hip_torque: float
    zero_crossings: int
    return_time: float | None
    spectral_radius: float
    spectral_abscissa: float
    nonlinear_return_time: float | None
    nonlinear_divergence_time: float | None
    nonlinear_peak_hip_torque: float


@dataclass(frozen=True)
class FrictionPoint:
    """The physical LQR on a robot with Coulomb friction ``coulomb`` (N·m) at both joints.

    ``return_time`` and ``event_time`` in s (None: no return / no fall), ``peak_hip_torque`` in N·m.
    """

    figure: int
    preset: str
    disturbance: str
    coulomb: float
    return_time: float | None
    event_time: float | None
    peak_hip_torque: float


@dataclass(frozen=True)
class MassPoint:
    """One robot variant and strategy of the mass-distribution study on NAO's limits.

    ``lc1`` in m, ``m1`` in kg, pushes in N·s at the trunk's CoM, ``basin_fraction`` the
    recovered share of the q1 x q2 grid, ``basin_area`` in rad².
    """

    variant: str
    strategy: str
    lc1: float
    m1: float
    push_forward: float
    push_backward: float
    failure_forward: str
    failure_backward: str
    basin_fraction: float
    basin_area: float


def linear_run(cfg: ReproduceConfig, design: LQRDesign, variant: str, x0: tuple[float, ...]) -> Trajectory:
    """The closed loop of ``design`` on its own linear model from ``x0`` (eq 24).

    Parameters
    ----------
    cfg : ReproduceConfig
        Horizon and output step, s.
    design : LQRDesign
        The LQR design; its linear model's parameters are simulated.
    variant : str
        Linearisation of the plant: ``"paper"`` (as printed) or ``"physical"``.
    x0 : tuple of float
        Initial state (q1, q2, dq1, dq2), rad and rad/s.

    Returns
    -------
    Trajectory
        The run, sampled every ``cfg.dt`` s over ``cfg.duration`` s (no divergence limit: a
        linear model has no floor to fall on).
    """
    # Eq (24) exactly (matrix exponential) on the design's own model, with no
    # range limit: a linear model has no floor to fall on.
    return simulate(
        design.linear_model.params,
        lqr_controller(design),
        x0,
        duration=cfg.duration,
        dt=cfg.dt,
        dynamics="linear",
        model=cast(Model, variant),
        divergence_limit=math.inf,
    )


def r_sweep(cfg: ReproduceConfig, *, progress: bool = False) -> tuple[SweepPoint, ...]:
    """The hip-only LQR over R on ``paper-mid`` (upper-body disturbance): effort against oscillation.

    Parameters
    ----------
    cfg : ReproduceConfig
        The R values (``cfg.r_values``), horizon and step, s.
    progress : bool
        Show a progress bar (one step per design).

    Returns
    -------
    tuple of SweepPoint
        One point per design variant (``"paper"``, then ``"physical"``) and R, in the order of
        ``cfg.r_values``: the linear run's effort, peak hip torque, zero crossings and return
        time, and the same gain on the nonlinear robot.
    """
    params = preset("paper-mid")
    x0 = DISTURBANCES["upper"]
    out = []
    models = {variant: linearize(params, model=variant) for variant in ("paper", "physical")}
    points = [(variant, r) for variant in models for r in cfg.r_values]
    for variant, r in tqdm(points, desc="R sweep", disable=not progress, unit="design", leave=False):
        design = lqr(models[variant], R=r)
        traj = linear_run(cfg, design, variant, x0)
        m = traj.metrics
        robot = simulate(params, lqr_controller(design), x0, duration=cfg.duration, dt=cfg.dt).metrics
        out.append(
            SweepPoint(
                variant=variant,
                R=r,
                effort=m.effort[1],
                peak_hip_torque=m.peak_torque[1],
                zero_crossings=sum(m.zero_crossings),
                return_time=m.return_time,
                spectral_radius=design.spectral_radius,
                spectral_abscissa=design.spectral_abscissa,
                nonlinear_return_time=robot.return_time,
                nonlinear_divergence_time=robot.event_time,
                nonlinear_peak_hip_torque=robot.peak_torque[1],
            )
        )
    return tuple(out)


def friction_sensitivity(cfg: ReproduceConfig) -> tuple[FrictionPoint, ...]:
    """The physical hip-only LQR on robots that differ only in Coulomb friction.

    Parameters
    ----------
    cfg : ReproduceConfig
        The Coulomb friction values (``cfg.coulomb_values``, N·m), horizon and step, s.

    Returns
    -------
    tuple of FrictionPoint
        One point per figure of the paper (2-5) and friction value, figure-major.
    """
    # The physical LQR designed for, and run on, robots that differ only in
    # Coulomb friction: how much the hip-only design leans on the linearised
    # (c alpha) ankle damping, which the saturating tanh cannot deliver.
    out = []
    for fig, (name, dist) in FIGURES.items():
        for c in cfg.coulomb_values:
            params = replace(preset(name), c1=c, c2=c)
            design = lqr(linearize(params, model="physical"))
            traj = simulate(params, lqr_controller(design), DISTURBANCES[dist], duration=cfg.duration, dt=cfg.dt)
            out.append(
                FrictionPoint(
                    figure=fig,
                    preset=name,
                    disturbance=dist,
                    coulomb=c,
                    return_time=traj.metrics.return_time,
                    event_time=traj.metrics.event_time,
                    peak_hip_torque=traj.metrics.peak_torque[1],
                )
            )
    return tuple(out)


def mass_distribution(cfg: ReproduceConfig) -> tuple[MassPoint, ...]:
    """Mid-link against golden-section mass centres as recoverable push and basin area on NAO's limits.

    Parameters
    ----------
    cfg : ReproduceConfig
        The boots (``boot_mass`` kg, ``boot_height`` m), the strategies and the basin grid of
        the study.

    Returns
    -------
    tuple of MassPoint
        One point per robot variant (``paper-mid``, ``paper-golden``, ``paper-mid + boots``,
        ``nao``, ``nao + boots``) and strategy, variant-major: the recoverable pushes (N·s) at
        the trunk's CoM and the recovered share and area (rad²) of the q1 x q2 basin.
    """
    # The paper's comparison redone as recoverable push and basin area on NAO's
    # torque, velocity, joint and foot limits (R = 1: cheap control saturates anyway).
    settings = StrategySettings(duration=3.0, dt=4e-3)
    variants = {
        "paper-mid": preset("paper-mid"),
        "paper-golden": preset("paper-golden"),
        "paper-mid + boots": add_boots(preset("paper-mid"), cfg.boot_mass, cfg.boot_height),
        "nao": preset("nao"),
        "nao + boots": add_boots(preset("nao"), cfg.boot_mass, cfg.boot_height),
    }
    out = []
    for label, params in variants.items():
        trunk = params.l1 + params.lc2
        for strategy in cfg.limit_strategies:
            controller = strategy_controller(strategy, params, settings)
            limits = recoverable_push(params, controller, [trunk], settings=settings, grid=12, refine=8)
            area = basin.compute(
                params,
                strategy,
                axes=("q1", "q2"),
                ranges=((-0.3, 0.3), (-0.5, 0.5)),
                grid=(cfg.limit_grid, cfg.limit_grid),
                settings=settings,
            )
            out.append(
                MassPoint(
                    variant=label,
                    strategy=strategy,
                    lc1=params.lc1,
                    m1=params.m1,
                    push_forward=limits[0].impulse,
                    push_backward=limits[1].impulse,
                    failure_forward=limits[0].failure,
                    failure_backward=limits[1].failure,
                    basin_fraction=area.recovered_fraction,
                    basin_area=area.recovered_area,
                )
            )
    return tuple(out)

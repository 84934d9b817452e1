"""``biped-balance reproduce``: the paper's experiments (figs 2-5), claims and verdicts.

For each of the paper's four cases (mass centres mid-link lc = 0.135 m or at
the golden section lc = 0.103 m; lower-body disturbance x0 = [0.35, 0, 0, 0]
or upper-body x0 = [0, 0.35, 0, 0]) an LQR with the paper's Q = I, R = 1e-11 I
is designed on each linearisation (printed and physical) and simulated

* on its own linear model (eq 24, exact matrix exponential, no range limit),
* on the nonlinear model (adaptive solve_ivp; stops at a fall, |q| > pi/2),
* on the nonlinear model with NAO's torque limits (saturation),

plus, on the nonlinear model, the physical LQR at the hip with the ankle PD of
section 5.  An R sweep shows effort against oscillation.  Everything is written
to ``out`` atomically: figures (PNG, SVG), ``results.json``, ``results.csv``,
``report.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from biped_balance.control.law import lqr_controller, lqr_plus_pd
from biped_balance.control.lqr import LQRDesign, lqr
from biped_balance.io.files import atomic_write_text, save_figure, write_csv, write_json
from biped_balance.model.linearize import linearize
from biped_balance.model.nao import NAO_TORQUE_LIMIT
from biped_balance.model.params import preset
from biped_balance.reports.paper import FIGURES, Claim, evaluate_claims, render_report
from biped_balance.reports.paper_studies import (
    DISTURBANCES,
    FrictionPoint,
    MassPoint,
    ReproduceConfig,
    SweepPoint,
    friction_sensitivity,
    linear_run,
    mass_distribution,
    r_sweep,
)
from biped_balance.reports.plotting import plot_r_sweep, plot_states
from biped_balance.sim.result import Trajectory
from biped_balance.sim.simulate import simulate
from biped_balance.studies.errata import AblationStep, Erratum, ablation, errata

if TYPE_CHECKING:
    from biped_balance.studies.validation.quick import QuickSummary

__all__ = [
    "CSV_COLUMNS",
    "FIGURES",
    "Case",
    "FrictionPoint",
    "MassPoint",
    "ReproduceConfig",
    "ReproduceResult",
    "SweepPoint",
    "figure_stems",
    "render",
    "run",
    "write",
]

CSV_COLUMNS = (
    "figure",
    "variant",
    "plant",
    "controller",
    "preset",
    "lc",
    "disturbance",
    "return_time",
    "spectral_radius",
    "spectral_abscissa",
    "peak_hip_torque",
    "peak_ankle_torque",
    "peak_q1",
    "peak_q2",
    "diverged",
    "event_time",
    "method",
)


@dataclass(frozen=True)
class Case:
    """One simulated case of figs 2-5 (a row of ``results.csv``).

    Attributes
    ----------
    figure : int
        The paper's figure (2-5).
    variant : str
        Design model: ``"paper"`` (as printed) or ``"physical"``.
    plant : str
        ``"linear"``, ``"nonlinear"`` or ``"nonlinear-saturated"`` (NAO's torque limits).
    controller : str
        ``"lqr"`` or ``"lqr+pd"``.
    preset : str
        ``"paper-mid"`` or ``"paper-golden"``.
    lc : float
        Mass-centre distance of both links, m.
    disturbance : str
        ``"lower"`` or ``"upper"`` body.
    return_time : float or None
        s; None when the state does not return within the horizon.
    spectral_radius, spectral_abscissa : float
        Of the design's closed loop, rad/s.
    peak_hip_torque, peak_ankle_torque : float
        N·m.
    peak_q1, peak_q2 : float
        Peak absolute angles, rad.
    diverged : bool
        Whether the run ended in a fall.
    event_time : float or None
        Time of the fall, s.
    method : str
        The integrator used.
    """

    figure: int
    variant: str
    plant: str
    controller: str
    preset: str
    lc: float
    disturbance: str
    return_time: float | None
    spectral_radius: float
    spectral_abscissa: float
    peak_hip_torque: float
    peak_ankle_torque: float
    peak_q1: float
    peak_q2: float
    diverged: bool
    event_time: float | None
    method: str


@dataclass(frozen=True, eq=False)
class ReproduceResult:
    """Everything the reproduction computed.

    Attributes
    ----------
    config : ReproduceConfig
    cases : tuple of Case
        Figs 2-5, 28 rows.
    r_sweep : tuple of SweepPoint
    friction_sensitivity : tuple of FrictionPoint
    mass_distribution : tuple of MassPoint
    claims : tuple of Claim
        The paper's claims with verdicts.
    errata, ablation : dict
        Per preset (``"paper-mid"``, ``"paper-golden"``).
    validation : QuickSummary or None
        :func:`biped_balance.studies.validation.quick.quick_summary` (None without the [mujoco] extra).
    elapsed_s : float
        Run time, s.
    trajectories : dict
        ``(figure, variant, plant, controller) -> Trajectory`` of the cases (for the figures;
        not written to ``results.json``).
    """

    config: ReproduceConfig
    cases: tuple[Case, ...]
    r_sweep: tuple[SweepPoint, ...]
    friction_sensitivity: tuple[FrictionPoint, ...]
    mass_distribution: tuple[MassPoint, ...]
    claims: tuple[Claim, ...]
    errata: Mapping[str, tuple[Erratum, ...]]
    ablation: Mapping[str, tuple[AblationStep, ...]]
    validation: QuickSummary | None
    elapsed_s: float
    trajectories: Mapping[tuple[int, str, str, str], Trajectory] = field(repr=False)

    @property
    def figures(self) -> tuple[str, ...]:
        """File names of the figures :func:`write` makes."""
        return tuple(f"{stem}.{fmt}" for stem in figure_stems() for fmt in ("png", "svg"))

    def as_dict(self) -> dict[str, Any]:
        """The ``results.json`` contents (JSON-ready up to numpy values)."""
        return {
            "config": asdict(self.config) | {"r_values": list(self.config.r_values)},
            "Q": np.eye(4),
            "R": 10e-12,
            "rows": [asdict(c) for c in self.cases],
            "r_sweep": [asdict(s) for s in self.r_sweep],
            "friction_sensitivity": [asdict(f) for f in self.friction_sensitivity],
            "mass_distribution": [asdict(m) for m in self.mass_distribution],
            "claims": [asdict(c) for c in self.claims],
            "errata": {name: [asdict(e) for e in rows] for name, rows in self.errata.items()},
            "ablation": {name: [asdict(a) for a in rows] for name, rows in self.ablation.items()},
            "figures": list(self.figures),
            "nao_torque_limit": NAO_TORQUE_LIMIT,
            "validation": None if self.validation is None else self.validation.as_dict(),
            "elapsed_s": self.elapsed_s,
        }


def figure_stems() -> tuple[str, ...]:
    """Stems of the figures: figs 2-5 and the two R sweeps."""
    cases = tuple(f"fig{n}_{name}_{dist}" for n, (name, dist) in FIGURES.items())
    return (*cases, "r_sweep_paper", "r_sweep_physical")


def _case(
    figure: int, variant: str, plant: str, controller: str, name: str, dist: str, design: LQRDesign, traj: Trajectory
) -> Case:
    m = traj.metrics
    return Case(
        figure=figure,
        variant=variant,
        plant=plant,
        controller=controller,
        preset=name,
        lc=preset(name).lc1,
        disturbance=dist,
        return_time=m.return_time,
        spectral_radius=design.spectral_radius,
        spectral_abscissa=design.spectral_abscissa,
        peak_hip_torque=m.peak_torque[1],
        peak_ankle_torque=m.peak_torque[0],
        peak_q1=m.peak_angle[0],
        peak_q2=m.peak_angle[1],
        diverged=m.diverged,
        event_time=m.event_time,
        method=traj.settings["method"],
    )


def _cases(cfg: ReproduceConfig) -> list[tuple[int, str, str, str, str, str]]:
    out = []
    for fig, (name, dist) in FIGURES.items():
        for variant in ("paper", "physical"):
            for plant, controller in (("linear", "lqr"), ("nonlinear", "lqr"), ("nonlinear-saturated", "lqr")):
                out.append((fig, name, dist, variant, plant, controller))
        out.append((fig, name, dist, "physical", "nonlinear", "lqr+pd"))
    return out


def _simulate_case(
    cfg: ReproduceConfig, design: LQRDesign, variant: str, plant: str, controller: str, x0: tuple[float, ...]
) -> Trajectory:
    params = design.linear_model.params
    if plant == "linear":
        return linear_run(cfg, design, variant, x0)
    if controller == "lqr+pd":
        return simulate(params, lqr_plus_pd(design, cfg.kp, cfg.kd), x0, duration=cfg.duration, dt=cfg.dt)
    limit = NAO_TORQUE_LIMIT if plant == "nonlinear-saturated" else None
    return simulate(params, lqr_controller(design, torque_limit=limit), x0, duration=cfg.duration, dt=cfg.dt)


def run(*, config: ReproduceConfig | None = None, progress: bool = True) -> ReproduceResult:
    """Run the reproduction (figs 2-5, R sweep, friction and mass studies, claims); write nothing.

    Parameters
    ----------
    config : ReproduceConfig or None
        Horizon, step and study settings; None: the defaults (80 s at 1 ms).
    progress : bool
        Show progress bars (one step per case, then per study).

    Returns
    -------
    ReproduceResult
        The cases, the studies, the claims with their verdicts, the errata, the MuJoCo
        validation summary (None without the [mujoco] extra), the run time (s) and the
        trajectories of the cases.
    """
    cfg = config or ReproduceConfig()
    start = time.perf_counter()
    designs = {
        (name, v): lqr(linearize(preset(name), model=v))
        for name in ("paper-mid", "paper-golden")
        for v in ("paper", "physical")
    }
    cases: list[Case] = []
    trajs: dict[tuple[int, str, str, str], Trajectory] = {}
    for fig, name, dist, variant, plant, controller in tqdm(
        _cases(cfg), desc="reproduce", disable=not progress, unit="case"
    ):
        design = designs[(name, variant)]
        traj = _simulate_case(cfg, design, variant, plant, controller, DISTURBANCES[dist])
        trajs[(fig, variant, plant, controller)] = traj
        cases.append(_case(fig, variant, plant, controller, name, dist, design, traj))
    # The studies after the cases take most of the time: one bar step each, named while it runs.
    studies: dict[str, Callable[[], Any]] = {
        "R sweep": lambda: r_sweep(cfg, progress=progress),
        "friction sensitivity": lambda: friction_sensitivity(cfg),
        "mass distribution": lambda: mass_distribution(cfg),
        "MuJoCo check": _validation_summary,
    }
    done: dict[str, Any] = {}
    bar = tqdm(studies.items(), desc="studies", disable=not progress, unit="study")
    for label, study in bar:
        bar.set_postfix_str(label)
        done[label] = study()
    sweep, friction_study, mass_study = done["R sweep"], done["friction sensitivity"], done["mass distribution"]
    presets = ("paper-mid", "paper-golden")
    return ReproduceResult(
        config=cfg,
        cases=tuple(cases),
        r_sweep=sweep,
        friction_sensitivity=friction_study,
        mass_distribution=mass_study,
        claims=evaluate_claims(cases, sweep),
        errata={name: tuple(errata(preset(name))) for name in presets},
        ablation={name: tuple(ablation(preset(name))) for name in presets},
        validation=done["MuJoCo check"],
        elapsed_s=time.perf_counter() - start,
        trajectories=trajs,
    )


def render(result: ReproduceResult) -> str:
    """The ``report.md`` text.

    Parameters
    ----------
    result : ReproduceResult
        A finished reproduction.

    Returns
    -------
    str
        The Markdown of ``report.md`` (:func:`biped_balance.reports.paper.render_report`).
    """
    return render_report(result)


def write(result: ReproduceResult, out: str | Path = "reproduce-output") -> list[Path]:
    """Write the figures, ``results.json``, ``results.csv`` and ``report.md`` into ``out``; return the paths.

    Parameters
    ----------
    result : ReproduceResult
        A finished reproduction.
    out : str or Path
        Output folder; created if needed. Each file is written atomically.

    Returns
    -------
    list of Path
        The figure files (PNG, SVG), then ``results.json``, ``results.csv`` and ``report.md``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = _write_figures(out, result.trajectories, result.r_sweep)
    paths.append(write_json(out / "results.json", result.as_dict()))
    paths.append(
        write_csv(out / "results.csv", CSV_COLUMNS, ([getattr(c, k) for k in CSV_COLUMNS] for c in result.cases))
    )
    paths.append(atomic_write_text(out / "report.md", render(result)))
    return paths


def _validation_summary() -> QuickSummary | None:
    """The MuJoCo validation summary (about a second) when the [mujoco] extra is installed, else None."""
    from biped_balance.mujoco.engine import load_mujoco

    try:
        load_mujoco()
    except ImportError:
        return None
    from biped_balance.studies.validation.quick import quick_summary

    return quick_summary(preset("nao"))


def _write_figures(
    out: Path, trajs: Mapping[tuple[int, str, str, str], Trajectory], sweep: tuple[SweepPoint, ...]
) -> list[Path]:
    paths: list[Path] = []
    labels = {
        ("paper", "linear", "lqr"): "printed model, linear (eq 24)",
        ("physical", "linear", "lqr"): "physical model, linear",
        ("paper", "nonlinear", "lqr"): "printed-model K on nonlinear robot",
        ("physical", "nonlinear", "lqr"): "physical K on nonlinear robot",
        ("physical", "nonlinear-saturated", "lqr"): "physical K, NAO torque limits",
        ("physical", "nonlinear", "lqr+pd"): "physical K hip + ankle PD",
    }
    styles: list[dict[str, Any]] = [
        {"lw": 1.6},
        {"lw": 1.6},
        {"ls": "--"},
        {"ls": "--"},
        {"ls": ":", "lw": 2.2},
        {"ls": "-."},
    ]
    for fig_no, (name, dist) in FIGURES.items():
        chosen = [(trajs[(fig_no, *key)], text) for key, text in labels.items()]
        lc = preset(name).lc1
        fig = plot_states(
            [c[0] for c in chosen],
            [c[1] for c in chosen],
            title=f"Fig. {fig_no} analogue: {dist}-body disturbance x0 = {list(DISTURBANCES[dist])}, "
            f"lc1 = lc2 = {lc:.3f} m",
            styles=styles,
        )
        ret = [c[0].metrics.return_time for c in chosen[:2]]
        horizon = max([10.0] + [1.5 * r for r in ret if r is not None])
        for ax in fig.axes:
            ax.set_xlim(0, min(horizon, chosen[0][0].t[-1]))
            ax.set_ylim(*_robust_ylim(ax))
        paths += save_figure(fig, out / f"fig{fig_no}_{name}_{dist}")
    for variant in ("paper", "physical"):
        pts = [s for s in sweep if s.variant == variant]
        fig = plot_r_sweep(
            [s.R for s in pts],
            [s.effort for s in pts],
            [s.zero_crossings for s in pts],
            [s.peak_hip_torque for s in pts],
            torque_limit=NAO_TORQUE_LIMIT[1],
        )
        fig.axes[0].set_title(f"R sweep, {variant} model, paper-mid, upper-body disturbance")
        paths += save_figure(fig, out / f"r_sweep_{variant}")
    return paths


def _robust_ylim(ax: Any) -> tuple[float, float]:
    # Clip to the spread of the physically meaningful curves: a linear run
    # whose trunk swings to several radians would flatten the rest.
    data = np.concatenate([np.asarray(line.get_ydata(), float) for line in ax.get_lines()])
    data = data[np.isfinite(data)]
    lo, hi = np.percentile(data, [0.5, 99.5]) if data.size else (-1.0, 1.0)
    pad = 0.1 * max(hi - lo, 1e-6)
    return float(lo - pad), float(hi + pad)

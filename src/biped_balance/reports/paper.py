"""The paper's claims with their verdicts, and the reproduction's ``report.md`` (pure formatting)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from biped_balance.io.tables import cell
from biped_balance.model.nao import NAO_TORQUE_LIMIT

if TYPE_CHECKING:
    from biped_balance.reports.paper_studies import SweepPoint
    from biped_balance.reports.reproduce import Case, ReproduceResult

__all__ = ["FIGURES", "Claim", "evaluate_claims", "render_report"]

FIGURES: dict[int, tuple[str, str]] = {
    2: ("paper-mid", "lower"),
    3: ("paper-golden", "lower"),
    4: ("paper-mid", "upper"),
    5: ("paper-golden", "upper"),
}
"""The paper's figures 2-5: (preset, disturbance)."""


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, the test applied and the verdict.

    Attributes
    ----------
    claim : str
        The claim, in the paper's words where possible.
    variant : str
        Design model the test used (``"paper"`` or ``"physical"``).
    criterion : str
        What counts as reproduced.
    measured : str
        The numbers the verdict rests on.
    verdict : str
        ``"reproduced"`` or ``"not reproduced"``.
    """

    claim: str
    variant: str
    criterion: str
    measured: str
    verdict: str


def _verdict(ok: bool) -> str:
    return "reproduced" if ok else "not reproduced"


def _return_time(rows: Sequence[Case], variant: str, name: str, dist: str, plant: str = "linear") -> float | None:
    """The LQR case's return time, s (None: it does not return)."""
    for r in rows:
        if (r.variant, r.preset, r.disturbance, r.plant, r.controller) == (variant, name, dist, plant, "lqr"):
            return r.return_time
    raise KeyError((variant, name, dist, plant))


def evaluate_claims(rows: Sequence[Case], sweep: Sequence[SweepPoint]) -> tuple[Claim, ...]:
    """The paper's claims, each with its criterion, what was measured and the verdict.

    Parameters
    ----------
    rows : sequence of Case
        The simulated cases of figs 2-5 (both design variants, every plant and controller).
    sweep : sequence of SweepPoint
        The R sweep (paper-mid, upper-body disturbance), both design variants.

    Returns
    -------
    tuple of Claim
        The return-time claims then the gain claims, for the ``"paper"`` then the
        ``"physical"`` design variant.

    Raises
    ------
    KeyError
        A case the claims need is missing from ``rows``.
    """
    claims: list[Claim] = []
    for variant in ("paper", "physical"):
        claims += _return_time_claims(rows, variant)
        claims += _gain_claims(rows, sweep, variant)
    return tuple(claims)


def _return_time_claims(rows: Sequence[Case], variant: str) -> list[Claim]:
    """The claims on return times: the mid/golden ratio, 35 s and 60 s, the lower/upper difference."""
    claims: list[Claim] = []
    ratios = {}
    for dist in ("lower", "upper"):
        mid, gold = _return_time(rows, variant, "paper-mid", dist), _return_time(rows, variant, "paper-golden", dist)
        ratios[dist] = None if mid is None or gold is None else mid / gold
    ok = any(r is not None and 3.5 <= r <= 14.0 for r in ratios.values())
    claims.append(
        Claim(
            claim="return time about 7 times longer with mid-link mass centres than with the golden section",
            variant=variant,
            criterion="mid/golden return-time ratio within a factor 2 of 7 (linear model, either disturbance)",
            measured=f"ratio lower-body {cell(ratios['lower'], '.3g')}, upper-body {cell(ratios['upper'], '.3g')}",
            verdict=_verdict(ok),
        )
    )
    times = {fig: _return_time(rows, variant, *FIGURES[fig]) for fig in FIGURES}
    ok = any(t is not None and 0.75 * 35 <= t <= 1.25 * 35 for t in times.values()) and any(
        t is not None and 0.75 * 60 <= t <= 1.25 * 60 for t in times.values()
    )
    claims.append(
        Claim(
            claim="return times of 35 s and 60 s (figs 2-3)",
            variant=variant,
            criterion="some case returns in 35 s ± 25 % and some in 60 s ± 25 % (linear model)",
            measured=", ".join(f"fig {f}: {cell(t, '.3g')} s" for f, t in times.items()),
            verdict=_verdict(ok),
        )
    )
    diff = {}
    for name in ("paper-mid", "paper-golden"):
        lo, up = _return_time(rows, variant, name, "lower"), _return_time(rows, variant, name, "upper")
        diff[name] = None if lo is None or up is None else abs(lo - up)
    ok = None not in diff.values() and diff["paper-golden"] < diff["paper-mid"]  # type: ignore[operator]
    claims.append(
        Claim(
            claim="with the golden section the lower- vs upper-body difference in return time is small "
            "compared with mid-link",
            variant=variant,
            criterion="|T_lower - T_upper| smaller for golden than for mid (linear model)",
            measured=f"mid {cell(diff['paper-mid'], '.3g')} s, golden {cell(diff['paper-golden'], '.3g')} s",
            verdict=_verdict(ok),
        )
    )
    return claims


def _gain_claims(rows: Sequence[Case], sweep: Sequence[SweepPoint], variant: str) -> list[Claim]:
    """The claims on the gains: spectral radius, the R sweep, recovery on the nonlinear model, motor limits."""

    def radius(variant: str, name: str) -> float:
        return next(r.spectral_radius for r in rows if r.variant == variant and r.preset == name)

    claims: list[Claim] = []
    rm, rg = radius(variant, "paper-mid"), radius(variant, "paper-golden")
    claims.append(
        Claim(
            claim="the spectral radius of A - BK decreases with the golden section",
            variant=variant,
            criterion="rho(golden) < rho(mid)",
            measured=f"rho mid {rm:.6g} rad/s, golden {rg:.6g} rad/s",
            verdict=_verdict(rg < rm),
        )
    )
    pts = [s for s in sweep if s.variant == variant]
    first, last = pts[0], pts[-1]
    ok = (
        last.effort < first.effort
        and 1 <= last.zero_crossings <= 6
        and last.zero_crossings > first.zero_crossings
        and last.return_time is not None
    )
    claims.append(
        Claim(
            claim="a larger R lowers the control effort and settles after a few oscillations",
            variant=variant,
            criterion="largest R of the sweep: less effort, more zero crossings than R = 1e-11 "
            "but at most 6, and it settles",
            measured=f"R={first.R:.0e}: effort {first.effort:.3g}, crossings {first.zero_crossings}; "
            f"R={last.R:.0e}: effort {last.effort:.3g}, crossings {last.zero_crossings}, "
            f"return {cell(last.return_time, '.3g')} s",
            verdict=_verdict(ok),
        )
    )
    nl = [r for r in rows if r.variant == variant and r.plant == "nonlinear" and r.controller == "lqr"]
    falls = sum(r.diverged for r in nl)
    claims.append(
        Claim(
            claim="the LQR (Q = I, R = 1e-11 I) recovers the robot from the four disturbances",
            variant=variant,
            criterion="no fall (|q| <= pi/2) on the nonlinear model in any of the four cases",
            measured=f"{falls} of {len(nl)} cases fall",
            verdict=_verdict(falls == 0),
        )
    )
    peak = max(r.peak_hip_torque for r in rows if r.variant == variant and r.plant == "linear")
    claims.append(
        Claim(
            claim="the gains respect the joint motor limits ('keeping in mind joint motor limitations')",
            variant=variant,
            criterion=f"peak hip torque <= NAO's {NAO_TORQUE_LIMIT[1]:.3f} N·m (two HipPitch joints, 3.023 N·m each)",
            measured=f"peak hip torque {peak:.3g} N·m = {peak / NAO_TORQUE_LIMIT[1]:.3g} x the limit",
            verdict=_verdict(peak <= NAO_TORQUE_LIMIT[1]),
        )
    )
    return claims


def _attributes(items: Sequence[Any], names: Sequence[str]) -> list[list[Any]]:
    """One table row per item: its attributes ``names`` in order."""
    return [[getattr(item, name) for name in names] for item in items]


def _table(header: list[str], rows: list[list[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return lines


def render_report(result: ReproduceResult) -> str:
    """The report.md text of a reproduction.

    Parameters
    ----------
    result : ReproduceResult
        A finished reproduction.

    Returns
    -------
    str
        The Markdown of ``report.md``: the model and settings, the claims, the cases, the R sweep,
        friction and mass studies, the errata, the validation summary, the figures and the run
        time, s; it ends in a newline.
    """
    lines = _intro(result)
    for part in (_cases_section, _sweep_section, _friction_section, _mass_section, _errata_section):
        lines += part(result)
    from biped_balance.reports.validate import render_summary

    lines += ["", *render_summary(result.validation)]
    lines += [
        "",
        "Figures: " + ", ".join(f"`{f}`" for f in result.figures),
        "",
        f"Run time {result.elapsed_s:.1f} s.",
        "",
    ]
    return "\n".join(lines)


def _intro(result: ReproduceResult) -> list[str]:
    """The model, the settings and the claims table."""
    cfg = result.config
    lines = [
        "# Reproduction of 'Strategies for Recovery and Maintain of A Biped Walking Robot Balance'",
        "",
        "Generated by `biped-balance reproduce`. Model: the sagittal two-link inverted pendulum with the paper's",
        "lengths (l1 = l2 = 0.27 m) and mass centres (lc = 0.135 m mid-link, lc = 0.27/2.618 = 0.1031 m golden",
        "section); the paper gives no masses, inertias or friction, so NAO V5's link masses (m1 = 1.3822 kg,",
        "m2 = 3.3112 kg), uniform-rod inertias J = m l²/12 and the toolkit's default friction (c = 0.05 N·m,",
        "v = 0.05 N·m·s/rad, alpha = 50) are used. LQR with the paper's Q = I, R = 1e-11 I (eq 23), hip actuation.",
        f"Horizon {cfg.duration} s, output step {cfg.dt} s; return time = first time after which |q1| and |q2|",
        "stay within 2 % of the initial disturbance (0.007 rad). 'printed' = the paper's eqs (2)-(15) as printed;",
        "'physical' = the exact linearisation of the nonlinear model. Peak angles beyond pi/2 on a linear model",
        "mean the linear response leaves the region where it describes a robot.",
        "",
        "## Claims",
        "",
    ]
    lines += _table(
        ["claim", "model", "criterion", "measured", "verdict"],
        [[c.claim, c.variant, c.criterion, c.measured, f"**{c.verdict}**"] for c in result.claims],
    )
    return lines


def _cases_section(result: ReproduceResult) -> list[str]:
    """The cases of figs 2-5."""
    lines: list[str] = ["", "## Cases (figs 2-5)", ""]
    lines += _table(
        [
            "fig",
            "design model",
            "plant",
            "controller",
            "lc (m)",
            "disturbance",
            "return (s)",
            "spectral radius",
            "spectral abscissa",
            "peak hip torque (N·m)",
            "peak ankle torque (N·m)",
            "peak |q1|",
            "peak |q2|",
            "fell at (s)",
        ],
        _attributes(
            result.cases,
            (
                "figure",
                "variant",
                "plant",
                "controller",
                "lc",
                "disturbance",
                "return_time",
                "spectral_radius",
                "spectral_abscissa",
                "peak_hip_torque",
                "peak_ankle_torque",
                "peak_q1",
                "peak_q2",
                "event_time",
            ),
        ),
    )
    return lines


def _sweep_section(result: ReproduceResult) -> list[str]:
    """NAO's torque limits and the R sweep."""
    limit = NAO_TORQUE_LIMIT
    lines: list[str] = [
        "",
        f"NAO's continuous limits for the two-link model: ankle {limit[0]:.3f} N·m, hip {limit[1]:.3f} N·m",
        "(2 x 3.023 N·m, the URDF effort limit of each AnklePitch/HipPitch joint). 'nonlinear-saturated' rows clip",
        "the LQR torque to these limits.",
        "",
        "## R sweep (paper-mid, upper-body disturbance; linear model and the same gain on the nonlinear robot)",
        "",
    ]
    lines += _table(
        [
            "model",
            "R",
            "effort ∫u²dt",
            "peak hip torque (N·m)",
            "zero crossings",
            "return (s)",
            "spectral radius",
            "spectral abscissa",
            "nonlinear robot: return (s)",
            "nonlinear robot: fell at (s)",
            "nonlinear peak hip torque (N·m)",
        ],
        _attributes(
            result.r_sweep,
            (
                "variant",
                "R",
                "effort",
                "peak_hip_torque",
                "zero_crossings",
                "return_time",
                "spectral_radius",
                "spectral_abscissa",
                "nonlinear_return_time",
                "nonlinear_divergence_time",
                "nonlinear_peak_hip_torque",
            ),
        ),
    )
    return lines


def _friction_section(result: ReproduceResult) -> list[str]:
    """The friction sensitivity study."""
    lines: list[str] = [
        "",
        "## Friction sensitivity (physical LQR, nonlinear robot, R = 1e-11)",
        "",
        "The design is redone for each friction value (so it always knows the friction it meets). The tanh friction",
        "c tanh(alpha dq) is linear only for |dq| << 1/alpha = 0.02 rad/s; beyond that the linear model's ankle",
        "damping c alpha + v overstates the real one, and the passive ankle is where the hip-only design needs it.",
        "",
    ]
    lines += _table(
        ["fig", "preset", "disturbance", "Coulomb c (N·m)", "return (s)", "fell at (s)", "peak hip torque (N·m)"],
        _attributes(
            result.friction_sensitivity,
            ("figure", "preset", "disturbance", "coulomb", "return_time", "event_time", "peak_hip_torque"),
        ),
    )
    return lines


def _mass_section(result: ReproduceResult) -> list[str]:
    """Mass distribution and boots on NAO's limits."""
    lines: list[str] = [
        "",
        "## Mass distribution and boots on NAO's limits",
        "",
        "The paper compares return times only. Here the same designs face NAO's torque (6.05 N·m), velocity,",
        "joint-range and foot limits (LQR with R = 1, Q = I; strategies of `biped-balance strategies`):",
        "largest recoverable impulse at the trunk's CoM height, and the share of the q1 x q2 grid",
        "(|q1| <= 0.3 rad, |q2| <= 0.5 rad) that recovers within 3 s.",
        "",
    ]
    lines += _table(
        [
            "variant",
            "strategy",
            "lc1 (m)",
            "m1 (kg)",
            "push fwd (N·s)",
            "push back (N·s)",
            "fails by (fwd/back)",
            "basin share",
            "basin area (rad²)",
        ],
        [
            [
                m.variant,
                m.strategy,
                m.lc1,
                m.m1,
                m.push_forward,
                m.push_backward,
                f"{m.failure_forward}/{m.failure_backward}",
                m.basin_fraction,
                m.basin_area,
            ]
            for m in result.mass_distribution
        ],
    )
    return lines


def _errata_section(result: ReproduceResult) -> list[str]:
    """The errata (paper-mid) and the ablation."""
    lines: list[str] = ["", "## Errata: printed equations against the physical model (paper-mid parameters)", ""]
    for e in result.errata["paper-mid"]:
        lines += [
            f"### {e.key} — {e.equation}",
            "",
            f"- printed: {e.printed}",
            f"- physical: {e.physical}",
            f"- effect: {e.effect}",
            "- evidence: " + ", ".join(f"`{k}` = {_evidence(v)}" for k, v in e.evidence.items()),
            "",
        ]
    lines += ["## Ablation: correcting the printed model one error at a time (paper-mid)", ""]
    lines += _table(
        ["model", "open-loop poles", "LQR abscissa (own design)", "abscissa with the printed-model K"],
        [
            [s.label, _poles(s.open_loop_poles), s.lqr_spectral_abscissa, s.paper_gain_spectral_abscissa]
            for s in result.ablation["paper-mid"]
        ],
    )
    return lines


def _poles(poles: list[list[float]]) -> str:
    return ", ".join(f"{re:.4g}{im:+.3g}j" if im else f"{re:.4g}" for re, im in poles)


def _evidence(v: Any) -> str:
    if isinstance(v, float):
        return format(v, ".6g")
    if isinstance(v, list):
        return "[" + ", ".join(_evidence(x) for x in v) + "]"
    return str(v)

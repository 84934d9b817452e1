"""``biped-balance validate``: the toolkit's two-link predictions against two MuJoCo models, as a report.

The protocol and its numbers are :mod:`biped_balance.studies.validation.study`; the
figures :mod:`biped_balance.reports.validation_figures`.  This module is the
report: ``run(params, ...) -> Validation``, ``render(result) -> str`` (the
markdown, with the findings: where and why the two-link model fails to
predict NAO, with this run's numbers) and ``write(result, out)``:
``validation.json``, ``validation.md`` and the figures ``validation_overlay``,
``validation_paper_cases``, ``validation_outcomes`` (PNG and SVG).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from biped_balance.io.files import atomic_write_text, save_figure, write_json
from biped_balance.io.tables import cell
from biped_balance.model.params import TwoLinkParams
from biped_balance.reports.validation_figures import plot_outcomes, plot_overlay, plot_paper_cases
from biped_balance.studies.validation.grid import TrialResult
from biped_balance.studies.validation.parts import COULOMB_MODES, DT, IMPULSES
from biped_balance.studies.validation.policies import PolicyGrid
from biped_balance.studies.validation.quick import QuickSummary
from biped_balance.studies.validation.study import Validation, ValidationSpec, run_validation

__all__ = ["IMPULSES", "PAPER_DURATION", "document", "findings", "render", "render_summary", "run", "write"]

PAPER_DURATION = 10.0
"""s per run of the paper's cases (:func:`run`'s default)."""


def run(
    params: TwoLinkParams,
    *,
    period: float = 0.01,
    duration: float = 3.0,
    delay: int = 0,
    impulses: tuple[float, ...] = IMPULSES,
    paper_duration: float | None = None,
    policies: bool = True,
    progress: bool = True,
) -> Validation:
    """Run the comparison (:func:`biped_balance.studies.validation.study.run_validation`).

    ``paper_duration`` None: :data:`PAPER_DURATION`.  The other options are
    :class:`~biped_balance.studies.validation.study.ValidationSpec`'s (checked there).

    Parameters
    ----------
    params : TwoLinkParams
        Body parameters of the two-link predictions.
    period : float
        Controller period, s: a whole number of the 1 ms steps (0.01: NAO V5's DCM).
    duration : float
        Simulated time per push trial, s.
    delay : int
        Measurement delay in controller periods, >= 0.
    impulses : tuple of float
        The push grid, N·s at the trunk's CoM height (finite, at least one).
    paper_duration : float or None
        Simulated time per run of the paper's cases, s; None: :data:`PAPER_DURATION`.
    policies : bool
        Also run the policy strategies (MPC, capture point).
    progress : bool
        Show progress bars.

    Returns
    -------
    Validation
        The overlay, the paper's cases, the Coulomb-friction runs, the push grid and the
        policies of the two predictions and the MuJoCo models, with the run time, s.

    Raises
    ------
    ParameterError
        An option out of range (see ``ValidationSpec``).
    """
    spec = ValidationSpec(
        period=period,
        duration=duration,
        delay=delay,
        impulses=impulses,
        paper_duration=PAPER_DURATION if paper_duration is None else paper_duration,
        policies=policies,
    )
    return run_validation(params, spec, progress=progress)


def document(result: Validation) -> dict[str, Any]:
    """The ``validation.json`` document: the result's numbers, the findings and the run time.

    Parameters
    ----------
    result : Validation
        A finished comparison.

    Returns
    -------
    dict of str to object
        ``result.as_dict()`` with ``findings`` (list of str) and ``elapsed_s`` (s) added.
    """
    doc = result.as_dict()
    doc["findings"] = findings(result)
    doc["elapsed_s"] = result.elapsed_s
    return doc


def write(result: Validation, out: str | Path) -> list[Path]:
    """Write ``validation.{json,md}`` and the figures (PNG, SVG) into ``out``; return the paths.

    Parameters
    ----------
    result : Validation
        A finished comparison.
    out : str or Path
        Output folder; created if needed. Each file is written atomically.

    Returns
    -------
    list of Path
        ``validation.json``, ``validation_overlay``, ``validation_paper_cases`` and
        ``validation_outcomes`` (``.png`` and ``.svg`` each), then ``validation.md``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [write_json(out / "validation.json", document(result))]
    paths += save_figure(plot_overlay(result.overlay, result.period), out / "validation_overlay")
    paths += save_figure(plot_paper_cases(result.paper_cases, result.period), out / "validation_paper_cases")
    paths += save_figure(plot_outcomes(result.rows), out / "validation_outcomes")
    paths.append(atomic_write_text(out / "validation.md", render(result)))
    return paths


def render_summary(summary: QuickSummary | None) -> list[str]:
    """Markdown lines of the report's validation section from a :class:`QuickSummary`.

    ``None``: the extra is not installed.

    Parameters
    ----------
    summary : QuickSummary or None
        The quick MuJoCo check; None when the ``[mujoco]`` extra is not installed.

    Returns
    -------
    list of str
        The heading, the setting (period ms, push height m, standing offset rad) and a table
        row per impulse (N·s; differences rad; peak torques N·m), or the note that it did not
        run; the last line is empty.
    """
    lines = ["## Validation in MuJoCo (summary; `biped-balance validate` runs the full comparison)", ""]
    if summary is None:
        return [*lines, "Not run: the `[mujoco]` extra is not installed (`pip install 'biped-balance[mujoco]'`).", ""]
    eq = summary.standing_offset
    lines += [
        f"Combined LQR on NAO's two-link model, controller every {1000 * summary.period:.0f} ms, pushes at the "
        f"trunk's CoM ({summary.push_height:.4f} m), {summary.duration:g} s. NAO (multi-body: two legs, knee "
        f"servos, soles on a floor) stands at q = ({eq[0]:+.4f}, {eq[1]:+.4f}) rad, not 0: its link CoMs are off "
        "the link lines. The paper's R = 1e-11 hip design sampled at this period has spectral radius "
        f"{summary.paper_R_sampled_spectral_radius:.3g} (unstable), so validate runs R = 1 designs.",
        "",
        "| impulse (N·s) | toolkit (nonlinear) | twin | NAO | max abs(Δq) twin / NAO (rad), up to the toolkit's "
        "event | peak torque toolkit (before its event) / twin / NAO (N·m) |",
        "|---|---|---|---|---|---|",
    ]
    for r in summary.rows:
        lines.append(
            f"| {r.impulse:g} | {r.toolkit} | {r.twin} | {r.nao} | "
            f"{r.twin_max_difference:.4f} / {r.nao_max_difference:.4f} | {cell(r.peak_torque, '.2f')} |"
        )
    return [*lines, ""]


def findings(result: Validation) -> list[str]:
    """Where and why the two-link model fails to predict the robot, with the numbers of ``result``.

    Parameters
    ----------
    result : Validation
        A finished comparison.

    Returns
    -------
    list of str
        One Markdown paragraph per finding: the body's differences first, then the predictions'.
    """
    return _body_findings(result) + _prediction_findings(result)


def _body_findings(result: Validation) -> list[str]:
    """What the two-link body leaves out: the standing offset, the knee (over time, instantly, over the grid)."""
    rows, o = result.rows, result.overlay
    out = []
    eq = result.standing_offset["combined"]
    out.append(
        f"Standing offset: NAO settles at q = ({eq[0]:+.4f}, {eq[1]:+.4f}) rad under the combined LQR, the two-link "
        "model at 0: the real link CoMs are not on the link lines (torso, hips and feet CoMs lie behind or ahead "
        f"of the joint axes) and a proportional law leaves the gravity torque as an offset; standing CoP "
        f"{result.standing_cop['combined']:+.4f} m from the ankle."
    )
    out.append(
        f"Knee: the servo-held knee bends up to {o.peak_knee:.4f} rad ({o.peak_knee_torque:.2f} N·m servo "
        f"torque) in the {o.push} N·s overlay push; servo against welded knees differs by up to "
        f"{max(o.max_angle_difference['nao_servo_minus_locked']):.4f} rad; the two-link model has no knee."
    )
    ir = result.instant_response
    out.append(
        "Knee, instantly: per N·m of lumped torque at rest, ddq1, ddq2 (rad/s²) are "
        + "; ".join(
            f"{j}: two-link {cell(ir[j]['two_link'], '+.1f')}, NAO welded knees "
            f"{cell(ir[j]['nao_locked_knee'], '+.1f')}, NAO knee servo {cell(ir[j]['nao_knee_servo'], '+.1f')}"
            for j in ("ankle", "hip")
        )
        + ". With servo-held knees a torque step first bends the knee (the servo acts through its stiffness, not "
        "as a constraint), so the leg line's first response departs from the rigid-leg model until the servo "
        "takes the load."
    )
    standing_knee = [_knee(r.nao) for r in rows if not r.nao.falls]
    out.append(
        f"Largest knee bend over the push grid: {max(standing_knee, default=0.0):.3f} rad in the pushes NAO "
        f"survives, {max(_knee(r.nao) for r in rows):.3f} rad in all (up to the fall detection)."
    )
    return out


def _knee(trial: TrialResult) -> float:
    """NAO's peak knee bend of a trial, rad (NAO's trials always have one)."""
    assert trial.peak_knee is not None, "a NAO trial records its knee"
    return trial.peak_knee


def _prediction_findings(result: Validation) -> list[str]:
    """How the predictions miss: falls, the instant impulse, Coulomb friction, the linear model, the CoP."""
    rows, o, conf, cs = result.rows, result.overlay, result.confusion, result.coulomb
    out = []
    d = conf["nonlinear_vs_nao"]
    c = d.counts
    wrong = [r for r in rows if r.nonlinear.falls != r.nao.falls]
    out.append(
        f"Falls: the nonlinear two-link prediction agrees with NAO in {100 * d.agreement:.0f} % of "
        f"{d.rows} pushes ({c['nonlinear_falls_nao_stands']} predicted falls NAO survives, "
        f"{c['nonlinear_stands_nao_falls']} predicted recoveries NAO does not)."
    )
    if wrong:
        examples = ", ".join(
            f"{r.strategy} {r.impulse:+.2f} N·s (toolkit {r.nonlinear.event}, NAO {r.nao.event})" for r in wrong[:6]
        )
        out.append(
            "Feet and contact: the toolkit counts a fall as soon as the flat-foot conditions fail (CoP at the toe "
            "or heel edge, slip, lift-off); on MuJoCo's soft contact the foot may rotate onto its edge and come "
            f"back, or the knee and the second leg change the load. Disagreements: {examples}."
        )
    instant = [r for r in rows if r.nonlinear.falls and (r.nonlinear.event_time or 0.0) <= 2 * DT]
    out.append(
        f"{len(instant)} of the {sum(r.nonlinear.falls for r in rows)} falls the nonlinear model predicts happen "
        f"within {1000 * 2 * DT:.0f} ms of the impulse: the toolkit applies the impulse as an instant velocity jump, "
        "and the flat-foot CoP check fails in the first steps of the answer to it; MuJoCo applies a 10 ms force "
        "on a foot that may rock on its edge and come back."
    )
    fq = o.final_q
    out.append(
        f"Coulomb friction: as frictionloss (exact stiction) the twin's trunk stops short of upright, q2 = "
        f"{fq['twin'][1]:+.4f} rad at {result.duration:g} s after the {o.push} N·s push, where the toolkit's "
        f"tanh friction creeps on to {fq['nonlinear'][1]:+.4f} rad; frictionloss against no Coulomb friction changes "
        f"the trajectories by up to {cs.twin_max_difference:.4f} rad (twin) and "
        f"{cs.nao_max_difference:.4f} rad (NAO) and flips "
        f"{cs.twin_outcome_flips} (twin) and {cs.nao_outcome_flips} (NAO) "
        f"of {len(cs.rows)} fall outcomes."
    )
    rep = {(r.push, r.floor, r.coulomb): r.max_difference for r in cs.representation}
    out.append(
        "Coulomb representation explains most of the twin's q2 difference from the toolkit: pinned twin against the "
        f"kernel, {o.push} N·s as MuJoCo's 10 ms force pulse on both, max abs(Δq1), abs(Δq2) = "
        + "; ".join(f"{m} {cell(rep[('force', False, m)], '.4f')}" for m in COULOMB_MODES)
        + " rad; with the toolkit's instant impulse instead, tanh leaves "
        f"{cell(rep[('impulse', False, 'tanh')], '.4f')} rad (the push representation)."
    )
    lin, pk = conf["linear_vs_nao"], o.peak_q1
    out.append(
        f"Linear prediction: {100 * lin.agreement:.0f} % fall agreement with NAO. Its linearised tanh Coulomb "
        f"term acts as viscous damping (F = {o.linear_damping[0]:.2f} N·m·s/rad against v = "
        f"{result.params.v1:g}), so it under-predicts the {o.push} N·s excursion: peak q1 "
        f"{pk['linear']:.4f} rad against {pk['nonlinear']:.4f} (nonlinear), {pk['twin']:.4f} (twin), "
        f"{pk['nao']:.4f} (NAO, from standing)."
    )
    out.append(
        f"CoP (from {1000 * o.cop_from:.0f} ms, after the push pulse): NAO's contact CoP differs from the "
        f"toolkit's foot CoP by up to {o.nao_cop_minus_toolkit_cop:.4f} m "
        f"({o.nao_cop_minus_toolkit_cop_from_standing:.4f} m once the standing offset is removed) and from the "
        f"toolkit's ZMP (links only, no foot mass) by up to {o.nao_cop_minus_zmp:.4f} m; the twin's CoP differs "
        f"from the toolkit's foot CoP by {o.twin_cop_minus_toolkit_cop:.4f} m."
    )
    return out


def render(result: Validation) -> str:
    """Markdown summary (also the validation section of the report).

    Parameters
    ----------
    result : Validation
        A finished comparison.

    Returns
    -------
    str
        The Markdown of ``validation.md``, ending in a newline.
    """
    lines = _render_intro(result)
    for part in (_render_overlay, _render_paper_cases, _render_coulomb, _render_grid):
        lines += part(result)
    lines += _render_policies(result.policies, result.policies_note)
    lines += ["", f"Run time {result.elapsed_s:.1f} s.", ""]
    return "\n".join(lines)


def _render_intro(result: Validation) -> list[str]:
    """The set-up, the findings and the confusion tables."""
    p = result.params
    lines = [
        "# Validation: two-link predictions against the MuJoCo twin and the MuJoCo NAO",
        "",
        f"Pushes {result.impulses[0]:g} … {result.impulses[-1]:g} N·s at the trunk's CoM "
        f"({result.push_height:.4f} m above the ankle), {result.duration} s per trial; every controller "
        f"runs every {1000 * result.period:.0f} ms with zero-order hold, measurement delay "
        f"{result.delay} period(s). Toolkit: linear and nonlinear two-link model (pinned ankle, flat-foot checks "
        "as failure criteria). Twin: the two-link body on a foot box on a floor (soft contact, μ = 0.7, Coulomb as "
        "frictionloss). NAO: the V5 multi-body model, lumped torques split over both legs, knees held by a "
        "3.023 N·m-saturated position servo, lumped state from the torso IMU and the leg encoders. The NAO model is "
        "always NAO V5; the predictions, the twin and the designs use the given two-link parameters (m1 = "
        f"{p.m1:g}, m2 = {p.m2:g} kg, l1 = {p.l1:g}, lc1 = {p.lc1:g}, lc2 = {p.lc2:g} m).",
        "",
        "## Where the two-link model fails to predict the robot",
        "",
        *[f"- {f}" for f in findings(result)],
        "",
        "## Fall / no fall (confusion tables)",
        "",
        "| prediction vs model | both fall | prediction falls, model stands | prediction stands, model falls "
        "| both stand | agreement |",
        "|---|---|---|---|---|---|",
    ]
    for key, d in result.confusion.items():
        a, b = key.split("_vs_")
        c = d.counts
        lines.append(
            f"| {a} vs {b} | {c[f'{a}_falls_{b}_falls']} | {c[f'{a}_falls_{b}_stands']} | "
            f"{c[f'{a}_stands_{b}_falls']} | {c[f'{a}_stands_{b}_stands']} | {100 * d.agreement:.0f} % |"
        )
    return lines


def _render_overlay(result: Validation) -> list[str]:
    """The overlay of one push on every model."""
    o = result.overlay
    md, rt, pt = o.max_angle_difference, o.return_time, o.peak_torque
    lines = [
        "",
        f"## Overlay: {o.push} N·s push, combined LQR",
        "",
        "| | linear | nonlinear | twin | NAO | NAO, knees welded |",
        "|---|---|---|---|---|---|",
        f"| max abs(q - q_nonlinear) q1 / q2 (rad) | {cell(md['linear'], '.4f')} | 0 | {cell(md['twin'], '.4f')} | "
        f"{cell(md['nao'], '.4f')} (from standing {cell(md['nao_from_standing'], '.4f')}) | "
        f"{cell(md['nao_locked_knee_from_standing'], '.4f')} (from standing) |",
        f"| return time (s) | {cell(rt['linear'], '.3f')} | {cell(rt['nonlinear'], '.3f')} | "
        f"{cell(rt['twin'], '.3f')} | {cell(rt['nao'], '.3f')} | {cell(rt['nao_locked_knee'], '.3f')} |",
        f"| peak torque ankle / hip (N·m) | {cell(pt['linear'], '.2f')} | {cell(pt['nonlinear'], '.2f')} | "
        f"{cell(pt['twin'], '.2f')} | {cell(pt['nao'], '.2f')} | — |",
        "",
        f"Contact CoP against the toolkit: twin − ZMP {o.twin_cop_minus_zmp:.4f} m, twin − foot CoP "
        f"{o.twin_cop_minus_toolkit_cop:.4f} m, NAO − ZMP {o.nao_cop_minus_zmp:.4f} m, NAO − foot CoP "
        f"{o.nao_cop_minus_toolkit_cop:.4f} m (max from {1000 * o.cop_from:.0f} ms on, after the push pulse: "
        "the toolkit's impulse is instantaneous, MuJoCo's a 10 ms force). NAO return times are to its own standing "
        "equilibrium.",
        "",
    ]
    return lines


def _render_paper_cases(result: Validation) -> list[str]:
    """The paper's four cases at the DCM period."""
    pc = result.paper_cases
    radius = ", ".join(f"{k} {v:.3g}" for k, v in pc.sampled_spectral_radius_R_1e_11.items())
    lines = [
        "## The paper's four cases at the DCM period (pinned twin)",
        "",
        f"The paper's R = 1e-11 design cannot run at {1000 * result.period:.0f} ms: sampled with zero-order hold "
        f"its closed loop has spectral radius {radius} (> 1: unstable). So 'hip' and 'lqr+pd' use R = 1 (Q = I, hip "
        "actuation; LQR + PD with kp = 20, kd = 2); 'dlqr' is the discrete LQR with the paper's own Q = I, "
        f"R = 1e-11 designed for the sampled plant. No torque limit; pinned twin (foot welded, as the paper's "
        f"model) for {pc.duration:g} s; disturbance 0.35 rad on q1 (lower) or q2 (upper). 'diverged' is "
        "|q| > pi/2: with the ankle passive, the hip laws throw the trunk past pi/2 to move the legs (the linear "
        "response does too); the twin falls in the same cases, and where both settle their return times agree.",
        "",
        "| preset | controller | disturbance | sampled spectral radius | toolkit at the period | toolkit continuous "
        "| twin | peak torque toolkit / twin (N·m) | max abs(Δq) q1 / q2 (rad) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def outcome(event: str, ret: float | None) -> str:
        return event if event != "none" else ("not settled" if ret is None else f"returns {ret:.2f} s")

    for r in pc.rows:
        twin = "falls" if r.twin_fell else outcome("none", r.return_time_twin)
        lines.append(
            f"| {r.preset} | {r.controller} | {r.disturbance} | {r.sampled_spectral_radius:.4f} | "
            f"{outcome(r.toolkit_event, r.return_time_toolkit)} | "
            f"{outcome(r.toolkit_continuous_event, r.return_time_toolkit_continuous)} | {twin} | "
            f"{max(r.peak_torque_toolkit):.2f} / {max(r.peak_torque_twin):.2f} | "
            f"{cell(r.max_angle_difference, '.2e')} |"
        )
    return lines


def _render_coulomb(result: Validation) -> list[str]:
    """Coulomb friction: frictionloss against none, and by representation."""
    o = result.overlay
    cs = result.coulomb
    lines = [
        "",
        "## Coulomb friction: frictionloss against none (combined LQR, the push grid)",
        "",
        f"c = {cs.c[0]:g}, {cs.c[1]:g} N·m. Max abs(Δq) over the pushes where neither falls: twin "
        f"{cs.twin_max_difference:.2e} rad, NAO {cs.nao_max_difference:.2e} rad; outcome flips: twin "
        f"{cs.twin_outcome_flips}, NAO {cs.nao_outcome_flips}. The toolkit's tanh-smoothed Coulomb against "
        f"none: {cs.toolkit_max_difference:.2e} rad, {cs.toolkit_outcome_flips} flips.",
        "",
        f"Twin against the toolkit's nonlinear kernel ({o.push} N·s at the trunk's CoM, combined LQR), by Coulomb "
        "representation: MuJoCo `frictionloss` (exact stiction), the toolkit's `c tanh(alpha dq)` applied to the "
        "MuJoCo joints, or none.",
        "",
        "| push | twin | Coulomb | max abs(Δq1) / abs(Δq2) (rad) | twin q2 at the end (rad) |",
        "|---|---|---|---|---|",
        *[
            f"| {'toolkit instant, twin 10 ms pulse' if r.push == 'impulse' else '10 ms force on both'} | "
            f"{'on the floor' if r.floor else 'pinned'} | {r.coulomb} | {cell(r.max_difference, '.4f')} | "
            f"{r.final_q2:+.4f} |"
            for r in cs.representation
        ],
        "",
    ]
    return lines


def _render_grid(result: Validation) -> list[str]:
    """The push grid, one row per strategy and impulse."""
    lines = [
        "## Push grid",
        "",
        "| strategy | impulse (N·s) | linear | nonlinear | twin | NAO | return nonlinear / twin / NAO (s) | "
        "peak ankle torque nonlinear / twin / NAO (N·m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in result.rows:
        models = (r.nonlinear, r.twin, r.nao)
        lines.append(
            f"| {r.strategy} | {r.impulse:+.2f} | {r.linear.event} | {r.nonlinear.event} | "
            f"{r.twin.event} | {r.nao.event} | "
            f"{cell([m.return_time for m in models], '.2f')} | "
            f"{cell([m.peak_torque[0] for m in models], '.2f')} |"
        )
    return lines


def _render_policies(grid: PolicyGrid | None, note: str) -> list[str]:
    """The policy strategies' section: the same policy on the nonlinear two-link model, the twin and NAO."""
    head = ["", "## Policies: MPC and capture point on every model", ""]
    if grid is None:
        return [*head, f"Not run: {note}."]
    lines = [
        *head,
        f"Each policy is built once and called every {1000 * grid.period:.0f} ms on each model's sensed state (the "
        "MuJoCo loops call the same object as the two-link policy loop). A policy has no linear prediction. "
        "Fall / no-fall agreement of the nonlinear two-link prediction: "
        + "; ".join(f"{k} twin {100 * v['twin']:.0f} %, NAO {100 * v['nao']:.0f} %" for k, v in grid.agreement.items())
        + ".",
        "",
        "| strategy | impulse (N·s) | nonlinear | twin | NAO | return nonlinear / twin / NAO (s) | "
        "peak ankle torque nonlinear / twin / NAO (N·m) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in grid.rows:
        models = (r.nonlinear, r.twin, r.nao)
        lines.append(
            f"| {r.strategy} | {r.impulse:+.2f} | {r.nonlinear.event} | {r.twin.event} | "
            f"{r.nao.event} | {cell([m.return_time for m in models], '.2f')} | "
            f"{cell([m.peak_torque[0] for m in models], '.2f')} |"
        )
    return lines

"""How much of a design's push recovery survives the real robot.

A fixed, seeded set of pushes (impulses forward and backward, several
magnitudes, at the trunk's CoM and at the hip) is simulated for every
controller design under each perturbation family, each at several levels; the
score of a (design, family, level) is the fraction of the trials that
recovered (no failure event, both angles back within the band at the end of
the horizon).  Every design meets the same absolute pushes on the same robot.

The families and how each perturbs the trials are in
:mod:`biped_balance.studies.robustness.trials` (what a design is to a trial: a
:class:`~biped_balance.studies.robustness.trials.TrialDesign`); the spec
(families, levels, pushes) in :mod:`biped_balance.studies.robustness.spec`; the
fixed-gain designs in :mod:`biped_balance.studies.robustness.gains`, the policy
strategies in :mod:`biped_balance.studies.robustness.policies`.

Engines: the compiled two-link kernel (``two-link``, default); the NAO V5
multi-body MuJoCo model (``mujoco``: :func:`biped_balance.mujoco.nao.run_nao`,
both legs with feet on a floor, knees on a servo, the lumped torques split
over the two AnklePitch and HipPitch motors, torso-IMU sensing, the DCM
period); or the MuJoCo floor twin of the two-link model (``mujoco-twin``:
:func:`biped_balance.mujoco.twin.run_twin`, one foot box on a floor), each
with a smaller push set.  On MuJoCo a trial recovers when it does not fall
within the horizon and both joint rates end below ``REST_RATE`` (the
multi-body robot rests a few centirad away from the two-link upright, so
the angle band would misjudge it).  What a model cannot represent is
reported as not applicable: on NAO the model error (its bodies are fixed),
noise, lag and torque limits above its motors' 3.023 N·m; on the twin noise,
lag and delays other than 0 or 1 period.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from tqdm import tqdm

from biped_balance.control.strategies import StrategySettings
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.events import Outcome, outcome_codes
from biped_balance.model.nao import JOINT_STALL_TORQUE, JOINT_TORQUE, NAO_TORQUE_LIMIT
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.sim.result import Trajectory
from biped_balance.studies.robustness.gains import GainDesign
from biped_balance.studies.robustness.spec import FAMILIES, MUJOCO_FAMILIES, RobustnessSpec
from biped_balance.studies.robustness.trials import TrialBatch, TrialDesign

__all__ = [
    "ENGINE_NOTES",
    "REST_RATE",
    "RobustnessResult",
    "ScoreRow",
    "default_designs",
    "run_robustness",
    "unique_labels",
]

REST_RATE = 0.05
"""rad/s: a MuJoCo trial that ends with both joint rates below this (and no fall) recovered."""
ENGINE_NOTES = {
    "two-link": "engine: compiled two-link kernel (RK4, control held per update, the toolkit's failure events)",
    "mujoco": "engine: MuJoCo NAO V5 multi-body model (biped_balance.mujoco.nao.run_nao: both legs, feet on a floor, "
    "knee servo, torso-IMU sensing; its bodies are its own, the robot parameters shape only the designs); a trial "
    "fails when it falls or ends with a joint rate above "
    f"{REST_RATE} rad/s",
    "mujoco-twin": "engine: MuJoCo floor twin of the two-link model (biped_balance.mujoco.twin.run_twin: foot box "
    f"on a floor); a trial fails when it falls or ends with a joint rate above {REST_RATE} rad/s",
}


@dataclass(frozen=True)
class ScoreRow:
    """One (design, family, level) score.

    Attributes
    ----------
    design, strategy, family : str
    level : float
        In the family's unit.
    score : float
        Fraction of trials recovered, 0 … 1 (NaN when not applicable).
    recovered, trials : int
    nominal : bool
        The level reproduces the design's unperturbed run.
    failures : dict of str to int
        Trials per outcome other than recovered (:class:`~biped_balance.model.events.Outcome` labels).
    """

    design: str
    strategy: str
    family: str
    level: float
    score: float
    recovered: int
    trials: int
    nominal: bool
    failures: dict[str, int]

    @property
    def failure(self) -> str:
        """The most frequent failure ("" if none)."""
        return max(self.failures, key=lambda k: self.failures[k]) if self.failures else ""


@dataclass(frozen=True, eq=False)
class RobustnessResult:
    """Result of :func:`run_robustness`.

    Attributes
    ----------
    spec : RobustnessSpec
    designs : tuple of str
        Design names in input order.
    rows : tuple of ScoreRow
        Design-major, then family, then level.
    nominal : dict of str to float
        Each design's score without perturbation.
    nominal_failures : dict of str to dict of str to int
        Each design's unperturbed trials per failure outcome.
    notes : tuple of str
        Caveats of this run (engine, families not applicable, models).
    elapsed_s : float
    """

    spec: RobustnessSpec
    designs: tuple[str, ...]
    rows: tuple[ScoreRow, ...]
    nominal: dict[str, float]
    nominal_failures: dict[str, dict[str, int]]
    notes: tuple[str, ...]
    elapsed_s: float

    def table(self) -> list[dict[str, Any]]:
        """The rows as tidy dicts (one per design, family and level)."""
        return [
            {
                "design": r.design,
                "strategy": r.strategy,
                "family": r.family,
                "level": r.level,
                "unit": FAMILIES[r.family].unit,
                "score": r.score,
                "recovered": r.recovered,
                "trials": r.trials,
                "nominal": r.nominal,
                "failure": r.failure,
                "failures": r.failures,
            }
            for r in self.rows
        ]

    def scores(self, design: str, family: str) -> FloatArray:
        """Scores of one design over the levels of one family, (levels,).

        Parameters
        ----------
        design : str
            A design's label (one of ``designs``).
        family : str
            A family's name.

        Returns
        -------
        ndarray, shape (levels,)
            Fraction of trials recovered at each level, 0 … 1 (NaN: not applicable); empty for
            an unknown design or family.
        """
        return np.array([r.score for r in self.rows if r.design == design and r.family == family])


def _outcomes_two_link(design: TrialDesign[Any], batch: TrialBatch[Any], spec: RobustnessSpec) -> list[str]:
    """Outcome labels of the trials on the two-link engine (the design's: the kernel or the policy loop)."""
    result = design.run_trials(batch, spec)
    return [Outcome(int(k)).label for k in outcome_codes(result.event, result.recovered)]


def _outcomes_mujoco(design: TrialDesign[Any], batch: TrialBatch[Any], spec: RobustnessSpec) -> list[str]:
    """Outcome labels of the trials on a MuJoCo model (one run each); settled: joint rates below REST_RATE."""
    s = spec.settings
    names = []
    for params, push in zip(batch.params, batch.pushes, strict=True):
        period = batch.period or spec.base_period()
        if spec.engine == "mujoco":
            from biped_balance.mujoco.nao import run_nao

            run: Trajectory = run_nao(
                batch.controller, push=push, duration=s.duration, period=period, delay=batch.delay
            )
        else:
            from biped_balance.mujoco.twin import run_twin

            options: dict[str, Any] = {} if batch.torque_limit is None else {"torque_limit": batch.torque_limit}
            run = run_twin(
                params,
                batch.controller,
                np.zeros(4),
                duration=s.duration,
                period=period,
                push=push,
                delay=bool(batch.delay),
                foot=s.foot,
                model_options=options,
            )
        settled = bool(np.all(np.abs(run.dq[-1]) <= REST_RATE))
        names.append(Outcome.of(run.event, settled).label)
    return names


def _row(design: TrialDesign[Any], family: str, level: float, outcomes: list[str] | None, nominal: bool) -> ScoreRow:
    if outcomes is None:
        return ScoreRow(design.name, design.strategy, family, level, math.nan, 0, 0, nominal, {})
    recovered = outcomes.count("recovered")
    failures: dict[str, int] = {}
    for name in outcomes:
        if name != "recovered":
            failures[name] = failures.get(name, 0) + 1
    return ScoreRow(
        design=design.name,
        strategy=design.strategy,
        family=family,
        level=level,
        score=recovered / len(outcomes),
        recovered=recovered,
        trials=len(outcomes),
        nominal=nominal,
        failures=dict(sorted(failures.items())),
    )


def run_robustness(
    designs: Sequence[TrialDesign[Any]], spec: RobustnessSpec | None = None, *, progress: bool = False
) -> RobustnessResult:
    """Score every design under every family and level of ``spec``.

    Parameters
    ----------
    designs : sequence of TrialDesign
        Compared side by side (fixed gains: :class:`~biped_balance.studies.robustness.gains.GainDesign`, a
        policy: :class:`~biped_balance.studies.robustness.policies.PolicyDesign`); each runs on
        ``spec.robot``.  Designs that share a name are labelled apart
        (:func:`unique_labels`).
    spec : RobustnessSpec, optional
        What to simulate; default ``RobustnessSpec()``.
    progress : bool, keyword-only
        Show a progress bar.

    Returns
    -------
    RobustnessResult
        One score row per design, family and level, each design's nominal score, and notes.

    Raises
    ------
    ParameterError
        When ``designs`` is empty.
    """
    spec = spec or RobustnessSpec()
    if not designs:
        raise ParameterError("give at least one design")
    names = unique_labels([d.name for d in designs])
    notes: list[str] = [
        f"two designs are named {d.name!r}: this one is labelled {label!r}"
        for d, label in zip(designs, names, strict=True)
        if label != d.name
    ]
    designs = [d.labelled(label) for d, label in zip(designs, names, strict=True)]
    start = time.perf_counter()
    outcomes_of = _outcomes_two_link if spec.engine == "two-link" else _outcomes_mujoco
    rows: list[ScoreRow] = []
    nominal: dict[str, float] = {}
    nominal_failures: dict[str, dict[str, int]] = {}
    jobs = [(d, f, lv) for d in designs for f in spec.families for lv in spec.levels[f]]
    for design, family, level in tqdm(jobs, desc="robustness", disable=not progress, unit="level"):
        batch = design.trial_batch(spec, family, level)
        row = _row(design, family, level, None if batch is None else outcomes_of(design, batch, spec), False)
        rows.append(replace(row, nominal=design.is_nominal(spec, family, level)))
    for design in designs:
        base = _row(design, "nominal", 0.0, outcomes_of(design, design.nominal_batch(spec), spec), True)
        nominal[design.name], nominal_failures[design.name] = base.score, base.failures
        if design.params != spec.robot:
            notes.append(f"design {design.name!r} was designed for other model parameters than the simulated robot")
        na = [f"{r.family} {r.level:g}" for r in rows if r.design == design.name and math.isnan(r.score)]
        if na:
            notes.append(f"design {design.name!r}: not applicable: {', '.join(na)}")
    notes.append(
        "torque-limit levels are per pitch joint; the two-link model lumps both legs, so its ankle and hip limits "
        f"are 2x the level (NAO_TORQUE_LIMIT = {NAO_TORQUE_LIMIT[0]:.3f} N·m = 2 x {JOINT_TORQUE} N·m, "
        f"the continuous limit; stall 2 x {JOINT_STALL_TORQUE} N·m)"
    )
    notes.append(ENGINE_NOTES[spec.engine])
    left_out = [f for f in FAMILIES if f not in spec.families and f not in MUJOCO_FAMILIES.get(spec.engine, FAMILIES)]
    if left_out:
        notes.append(f"not run: the {spec.engine} engine cannot model {', '.join(left_out)}")
    return RobustnessResult(
        spec=spec,
        designs=tuple(names),
        rows=tuple(rows),
        nominal=nominal,
        nominal_failures=nominal_failures,
        notes=tuple(notes),
        elapsed_s=time.perf_counter() - start,
    )


def unique_labels(names: Sequence[str]) -> tuple[str, ...]:
    """The names, each repeat labelled apart: ``"a", "a"`` -> ``"a", "a (2)"`` (never an existing name).

    Parameters
    ----------
    names : sequence of str
        The designs' names, in order.

    Returns
    -------
    tuple of str
        One distinct label per name, in order; a name's first use keeps it.

    Examples
    --------
    >>> unique_labels(["a", "a", "b", "a (2)"])
    ('a', 'a (3)', 'b', 'a (2)')
    """
    taken = set(names)  # a repeat is never labelled as another design's own name
    seen: set[str] = set()
    out = []
    for name in names:
        label, k = name, 1
        while label in seen or (label != name and label in taken):
            k += 1
            label = f"{name} ({k})"
        seen.add(label)
        out.append(label)
    return tuple(out)


def default_designs(robot: TwoLinkParams, settings: StrategySettings | None = None) -> list[GainDesign]:
    """The designs every run compares, on NAO's limits.

    The paper's (hip LQR with Q = I, R = 1e-11, plus the ankle PD of its
    section 5), a plain ankle PD (kp = 20 N·m/rad, kd = 2 N·m·s/rad, hip
    passive) and, as a reference, the toolkit's combined LQR (both torques,
    Q = I, R = 1).

    Parameters
    ----------
    robot : TwoLinkParams
        The robot the designs are for.
    settings : StrategySettings or None
        Limits and support of the designs; None: the defaults (NAO's limits).

    Returns
    -------
    list of GainDesign
        The paper's design, ``ankle-pd`` and ``combined``, in that order.
    """
    from biped_balance.io.designs import design_for, paper_design

    return [
        GainDesign(paper_design(robot, settings)),
        GainDesign(design_for("pd", robot, settings, name="ankle-pd")),
        GainDesign(design_for("combined", robot, settings, name="combined")),
    ]

"""The validation protocol: the toolkit's two-link predictions against two MuJoCo models.

Models (:mod:`biped_balance.mujoco`):

* the **twin**: the two-link model itself as a MuJoCo body on a foot box that
  rests on a floor through soft contact (Coulomb joint friction as
  ``frictionloss``);
* **NAO**: the NAO V5 multi-body model (two legs, knees held by a saturated
  position servo, arms and head rigid, two soles on the floor), the lumped
  torques split over both legs, the lumped state sensed from the torso IMU and
  the leg encoders.

Both run the controllers at NAO's DCM period (10 ms, 12 ms for V6 with
``period=0.012``) with zero-order hold.  The toolkit predicts each run twice:
linear plant and nonlinear plant (pinned ankle, flat-foot checks as failure
criteria), both with the same period.  What a run does is a frozen, validated
:class:`ValidationSpec`; four parts (:func:`run_validation`), all in its
frozen result :class:`Validation`:

1. a push grid (strategies x impulses at the trunk's CoM): fall / no fall on
   every model and prediction (confusion tables), return times, peak torques
   (:mod:`biped_balance.studies.validation.grid`);
2. one recovering push overlaid on all of them, plus NAO with the knees
   welded to isolate the knee (:func:`overlay`);
3. the paper's four cases on the pinned twin at the DCM period; the paper's
   R = 1e-11 cannot run at 10 ms (its sampled closed loop is unstable), so
   R = 1 (:func:`paper_cases`);
4. the Coulomb study: frictionloss against none on both models over the
   grid, and the twin's three Coulomb representations against the kernel
   (:func:`coulomb_study`).

and, with the ``mpc`` extra (DAQP), the policy strategies (MPC, capture point)
under the same push grid on the nonlinear prediction, the twin and NAO, the
MuJoCo loops calling the same policy every period
(:func:`biped_balance.studies.validation.policies.policy_grid`).

Each MuJoCo model variant is compiled once per validation (:class:`~biped_balance.mujoco.cache.ModelCache`).
The figures and the prose are in :mod:`biped_balance.reports.validate`; a cheap
subset for the reproduction report is :mod:`biped_balance.studies.validation.quick`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from tqdm import tqdm

from biped_balance.control.strategies import Strategy, StrategySettings, strategy_controller
from biped_balance.model.params import ParameterError, TwoLinkParams
from biped_balance.mujoco.cache import ModelCache
from biped_balance.mujoco.multibody import NaoRun
from biped_balance.mujoco.nao import run_nao
from biped_balance.studies.validation.coulomb import CoulombStudy, coulomb_study
from biped_balance.studies.validation.grid import Confusion, GridRow, confusion, push_grid
from biped_balance.studies.validation.parts import (
    DT,
    IMPULSES,
    MODELS,
    PREDICTIONS,
    VALIDATED_STRATEGIES,
    Overlay,
    PaperCases,
    instant_response,
    overlay,
    paper_cases,
)
from biped_balance.studies.validation.policies import PolicyGrid, policy_grid

__all__ = ["PAPER_DURATION", "Validation", "ValidationSpec", "run_validation"]

PAPER_DURATION = 10.0
"""s per run of the paper's cases (default)."""


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} must be finite and > 0 s (got {value!r})")


@dataclass(frozen=True)
class ValidationSpec:
    """What a validation runs (see the module docstring); checked on construction (:class:`ParameterError`).

    Attributes
    ----------
    period : float
        Controller period, s: a whole number of the 1 ms steps (0.01: NAO V5's DCM; 0.012: V6).
    duration : float
        s per push trial.
    delay : int
        Measurement delay in controller periods (every model and the nonlinear prediction; the linear
        prediction has none), >= 0.
    impulses : tuple of float
        The push grid, N·s at the trunk's CoM height (finite, at least one).
    paper_duration : float
        s per run of the paper's cases.
    policies : bool
        Also run the policy strategies (MPC, capture point; needs DAQP).
    """

    period: float = 0.01
    duration: float = 3.0
    delay: int = 0
    impulses: tuple[float, ...] = IMPULSES
    paper_duration: float = PAPER_DURATION
    policies: bool = True

    def __post_init__(self) -> None:
        _positive("period", self.period)
        if abs(round(self.period / DT) * DT - self.period) > 1e-12:
            raise ParameterError(f"period must be a whole number of {DT * 1e3:g} ms steps (got {self.period} s)")
        _positive("duration", self.duration)
        _positive("paper_duration", self.paper_duration)
        if isinstance(self.delay, bool) or not isinstance(self.delay, int) or self.delay < 0:
            raise ParameterError(f"delay must be a whole number of periods >= 0 (got {self.delay!r})")
        impulses = tuple(self.impulses)
        if not impulses or not all(isinstance(v, int | float) and math.isfinite(v) for v in impulses):
            raise ParameterError(f"impulses must be one or more finite N·s values (got {self.impulses!r})")
        object.__setattr__(self, "impulses", impulses)


@dataclass(frozen=True, eq=False)
class Validation:
    """Everything :func:`run_validation` measured (see the module docstring for the parts).

    Attributes
    ----------
    params : TwoLinkParams
    period, duration : float
        s.
    delay : int
        Controller periods.
    push_height : float
        m above the ankle.
    impulses : tuple of float
        N·s.
    standing_offset, standing_cop : mapping of strategy
        NAO's standing lumped angles (rad) and CoP (m) under each strategy.
    rows, confusion, overlay, paper_cases, coulomb, instant_response
        The four parts and the instant response.
    elapsed_s : float
    policies : PolicyGrid or None
        The policy strategies under the push grid (None: not run, see ``policies_note``).
    policies_note : str
        Why the policies were not run ("" when they were).
    """

    params: TwoLinkParams
    period: float
    delay: int
    duration: float
    push_height: float
    impulses: tuple[float, ...]
    standing_offset: Mapping[str, list[float]]
    standing_cop: Mapping[str, float]
    rows: tuple[GridRow, ...]
    confusion: Mapping[str, Confusion]
    overlay: Overlay
    paper_cases: PaperCases
    coulomb: CoulombStudy
    instant_response: Mapping[str, Mapping[str, list[float]]]
    models_compiled: int
    elapsed_s: float
    policies: PolicyGrid | None = None
    policies_note: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (the ``validation.json`` layout, without the findings)."""
        return {
            "instant_response": {k: dict(v) for k, v in self.instant_response.items()},
            "params": self.params.as_dict(),
            "period": self.period,
            "delay": self.delay,
            "duration": self.duration,
            "push_height": self.push_height,
            "impulses": list(self.impulses),
            "strategies": list(VALIDATED_STRATEGIES),
            "standing_offset": dict(self.standing_offset),
            "standing_cop": dict(self.standing_cop),
            "rows": [r.as_dict() for r in self.rows],
            "confusion": {k: v.as_dict() for k, v in self.confusion.items()},
            "overlay": self.overlay.as_dict(),
            "paper_cases": self.paper_cases.as_dict(),
            "coulomb": self.coulomb.as_dict(),
            "policies": None if self.policies is None else self.policies.as_dict(),
            "policies_note": self.policies_note,
        }


def run_validation(params: TwoLinkParams, spec: ValidationSpec | None = None, *, progress: bool = True) -> Validation:
    """Run the whole protocol of ``spec`` (default :class:`ValidationSpec`; see the module docstring).

    Parameters
    ----------
    params : TwoLinkParams
        Two-link model of the predictions, the twin and the controller designs
        (the NAO multi-body model is always NAO V5).
    spec : ValidationSpec, optional
        Period, durations, delay, push grid, and whether to run the policies.
    progress : bool, keyword-only
        Show a progress bar (on stderr) over the protocol's parts.

    Returns
    -------
    Validation
        Every part's results (push grid, confusion tables, overlay, paper cases, Coulomb
        study, instant response, policies), with the settings and the run time, s.
    """
    spec = spec or ValidationSpec()
    period, duration, delay, impulses = spec.period, spec.duration, spec.delay, spec.impulses
    start = time.perf_counter()
    models = ModelCache()
    settings = StrategySettings(duration=duration, dt=DT)
    steps = tqdm(total=len(VALIDATED_STRATEGIES) + 4, desc="validate", disable=not progress, unit="part")
    standing = _standing(params, settings, period=period, delay=delay, models=models)
    rows = push_grid(
        params,
        period=period,
        duration=duration,
        delay=delay,
        impulses=impulses,
        standing=standing,
        models=models,
        progress=steps,
    )
    tables = {f"{p}_vs_{m}": confusion(rows, p, m) for p in PREDICTIONS for m in MODELS}
    tables["twin_vs_nao"] = confusion(rows, "twin", "nao")
    over = overlay(params, period=period, duration=duration, delay=delay, standing=standing["combined"], models=models)
    steps.update()
    paper = paper_cases(period, spec.paper_duration, models=models)
    steps.update()
    coulomb = coulomb_study(params, period=period, duration=duration, impulses=impulses, models=models)
    steps.update()
    grid, note = _policies(params, period, duration, delay, impulses, models) if spec.policies else (None, "not asked")
    steps.update()
    steps.close()
    response = instant_response(models)
    return Validation(
        params=params,
        period=period,
        delay=delay,
        duration=duration,
        push_height=params.l1 + params.lc2,
        impulses=tuple(impulses),
        standing_offset={k: v.q[-1].tolist() for k, v in standing.items()},
        standing_cop={k: float(v.cop[-1]) for k, v in standing.items()},
        rows=rows,
        confusion=tables,
        overlay=over,
        paper_cases=paper,
        coulomb=coulomb,
        instant_response=response,
        models_compiled=len(models),
        elapsed_s=time.perf_counter() - start,
        policies=grid,
        policies_note=note,
    )


def _policies(
    params: TwoLinkParams, period: float, duration: float, delay: int, impulses: tuple[float, ...], models: ModelCache
) -> tuple[PolicyGrid | None, str]:
    """The policy part, or None and why (DAQP not installed)."""
    try:
        import daqp  # noqa: F401
    except ImportError:
        return None, "the policies (mpc, capture-point) need the [mpc] extra (DAQP)"
    grid = policy_grid(params, period=period, duration=duration, delay=delay, impulses=impulses, models=models)
    return grid, ""


def _standing(
    params: TwoLinkParams, settings: StrategySettings, *, period: float, delay: int, models: ModelCache
) -> dict[Strategy, NaoRun]:
    """NAO standing under each validated strategy: its equilibria (the real CoMs are not on the link lines)."""
    return {
        name: run_nao(
            strategy_controller(name, params, settings),
            duration=settings.duration,
            period=period,
            delay=delay,
            model=models.nao(),
        )
        for name in VALIDATED_STRATEGIES
    }

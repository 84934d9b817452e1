"""The policy strategies (MPC, capture point) in the validation: the same policy on the two-link model and MuJoCo.

Each policy of :data:`VALIDATED_POLICIES` is made once by
:func:`biped_balance.control.strategies.strategy_law` at the validation's
controller period and run under the push grid on the toolkit's nonlinear
two-link model (the policy loop, :func:`biped_balance.sim.policy_loop.run_closed_loop`),
the MuJoCo twin and the NAO multi-body model; the MuJoCo loops call the very
same policy every period on their sensed state
(:class:`~biped_balance.sim.policy_loop.PolicyLaw`), with the same measurement
delay.  A policy has no linear-plant prediction (its constraints are what it
is for), so only the nonlinear prediction is compared.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from biped_balance.control.strategies import POLICY_STRATEGIES, Strategy, StrategySettings, strategy_law
from biped_balance.model.params import TwoLinkParams
from biped_balance.model.pushes import Push
from biped_balance.sim.kernel import Imperfections
from biped_balance.sim.policy_loop import run_closed_loop
from biped_balance.studies.validation.grid import TrialResult, model_runs
from biped_balance.studies.validation.parts import DT

if TYPE_CHECKING:
    from biped_balance.mujoco.cache import ModelCache

__all__ = ["VALIDATED_POLICIES", "PolicyGrid", "PolicyRow", "policy_grid"]

VALIDATED_POLICIES: tuple[Strategy, ...] = POLICY_STRATEGIES
"""The policy strategies the validation runs on every model."""


@dataclass(frozen=True)
class PolicyRow:
    """One (policy, impulse): the nonlinear two-link prediction, the twin and NAO."""

    strategy: str
    impulse: float
    nonlinear: TrialResult
    twin: TrialResult
    nao: TrialResult

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping."""
        return {"strategy": self.strategy, "impulse": self.impulse} | {
            k: getattr(self, k).as_dict() for k in ("nonlinear", "twin", "nao")
        }


@dataclass(frozen=True)
class PolicyGrid:
    """The policies under the push grid.

    Attributes
    ----------
    rows : tuple of PolicyRow
    agreement : mapping
        Fall / no-fall agreement of the nonlinear prediction with ``"twin"``
        and ``"nao"``, per policy and over all (``"all"``), fraction.
    period : float
        Controller period, s.
    """

    rows: tuple[PolicyRow, ...]
    agreement: Mapping[str, Mapping[str, float]]
    period: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping."""
        return {
            "period": self.period,
            "agreement": {k: dict(v) for k, v in self.agreement.items()},
            "rows": [r.as_dict() for r in self.rows],
        }


def _agreement(rows: list[PolicyRow]) -> dict[str, float]:
    return {m: float(np.mean([r.nonlinear.falls == getattr(r, m).falls for r in rows])) for m in ("twin", "nao")}


def policy_grid(
    params: TwoLinkParams,
    *,
    period: float,
    duration: float,
    delay: int,
    impulses: tuple[float, ...],
    models: ModelCache,
) -> PolicyGrid:
    """Every policy under every impulse at the trunk's CoM on the nonlinear prediction, the twin and NAO.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants of the predictions, the twin and the controller designs.
    period : float, keyword-only
        Controller period, s (a multiple of the 1 ms step).
    duration : float, keyword-only
        Simulated time of each push, s.
    delay : int, keyword-only
        Measurement delay, controller periods (on the kernel, the twin and NAO).
    impulses : tuple of float, keyword-only
        The pushes at the trunk's CoM, N·s (signed: > 0 forward).
    models : ModelCache, keyword-only
        Compiles each MuJoCo model once for every run of the protocol.

    Returns
    -------
    PolicyGrid
        One row per (policy, impulse) of :data:`VALIDATED_POLICIES`, with the outcome on each.
    """
    from biped_balance.mujoco.nao import run_nao

    settings = StrategySettings(duration=duration, dt=DT)
    height = params.l1 + params.lc2

    pushes: list[Push | None] = [Push("impulse", p, height) for p in impulses]
    rows: list[PolicyRow] = []
    for name in VALIDATED_POLICIES:
        law = strategy_law(name, params, settings, period=period)
        batch = run_closed_loop(
            params,
            law,
            np.zeros((len(impulses), 4)),
            duration=duration,
            dt=DT,
            pushes=pushes,
            criteria=settings.criteria,
            band=settings.band,
            period=period,
            imperfections=Imperfections(delay=delay),
        )
        standing = run_nao(law, duration=duration, period=period, delay=delay, model=models.nao()).q[-1]
        for i, impulse in enumerate(impulses):
            twin, nao = model_runs(params, law, pushes[i], duration, period, delay, models)
            predicted = TrialResult.of_batch(batch, i)
            rows.append(
                PolicyRow(
                    strategy=name,
                    impulse=impulse,
                    nonlinear=predicted,
                    twin=TrialResult.of(twin, settings.band),
                    nao=TrialResult.of(nao, settings.band, standing),
                )
            )
    agreement: dict[str, Mapping[str, float]] = {
        name: _agreement([r for r in rows if r.strategy == name]) for name in VALIDATED_POLICIES
    }
    agreement["all"] = _agreement(rows)
    return PolicyGrid(rows=tuple(rows), agreement=agreement, period=period)

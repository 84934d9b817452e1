"""A cheap subset of the validation (:mod:`biped_balance.studies.validation.study`) for the reproduction report.

The combined LQR under three pushes on the nonlinear two-link model, the
MuJoCo twin and NAO, and the sampled spectral radius of the paper's hip
design (:func:`quick_summary`, about a second).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_balance.control.strategies import StrategySettings, strategy_controller
from biped_balance.model.params import TwoLinkParams
from biped_balance.model.pushes import Push
from biped_balance.mujoco.cache import ModelCache
from biped_balance.mujoco.nao import run_nao
from biped_balance.mujoco.twin import run_twin
from biped_balance.studies.validation.parts import DT, kernel_run, paper_r_radius

__all__ = ["QuickRow", "QuickSummary", "quick_summary"]


@dataclass(frozen=True)
class QuickRow:
    """One push of :func:`quick_summary`: outcomes (Event labels), angle differences (rad), peak torques (N·m)."""

    impulse: float
    toolkit: str
    twin: str
    nao: str
    twin_max_difference: float
    nao_max_difference: float
    peak_torque: list[float]


@dataclass(frozen=True)
class QuickSummary:
    """A cheap subset of the validation for the reproduction report (see :func:`quick_summary`)."""

    period: float
    duration: float
    push_height: float
    standing_offset: list[float]
    rows: tuple[QuickRow, ...]
    paper_R_sampled_spectral_radius: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping."""
        return dict(self.__dict__, rows=[r.__dict__ for r in self.rows])


def quick_summary(params: TwoLinkParams, *, period: float = 0.01, duration: float = 2.0) -> QuickSummary:
    """A cheap subset of :func:`run_validation` for the reproduction report (about a second).

    The combined LQR under three pushes at the trunk's CoM (1, 2 and 3 N·s)
    on the nonlinear two-link model, the twin and NAO at ``period``: falls,
    max angle difference to the two-link model (NAO from its standing
    equilibrium), peak torques; and the sampled spectral radius of the
    paper's R = 1e-11 hip design.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants of the two-link model, the twin and the controller design.
    period : float, keyword-only
        Controller period, s (a multiple of the 1 ms step).
    duration : float, keyword-only
        Simulated time of each push, s.

    Returns
    -------
    QuickSummary
        One row per push (events, max angle differences in rad, peak torques in N·m), NAO's
        standing offset (rad) and the paper's sampled spectral radius.
    """
    models = ModelCache()
    settings = StrategySettings(duration=duration, dt=DT)
    controller = strategy_controller("combined", params, settings)
    height = params.l1 + params.lc2
    standing = run_nao(controller, duration=duration, period=period, model=models.nao())
    stride = round(period / DT)
    rows = []
    for impulse in (1.0, 2.0, 3.0):
        push = Push("impulse", impulse, height)
        batch = kernel_run(params, controller, push, duration, period, settings)
        model = batch.member(0)  # compared up to the toolkit's failure event (its state is frozen after it)
        twin = run_twin(
            params, controller, np.zeros(4), duration=duration, period=period, push=push, model=models.twin(params)
        )
        nao = run_nao(controller, push=push, duration=duration, period=period, model=models.nao())
        ref = model.x[::stride, :2]
        n_twin, n_nao = min(len(twin.t), len(ref)), min(len(nao.t), len(ref))
        rows.append(
            QuickRow(
                impulse=impulse,
                toolkit=model.event.label,
                twin=twin.event.label,
                nao=nao.event.label,
                twin_max_difference=float(np.abs(twin.x[:n_twin, :2] - ref[:n_twin]).max()),
                nao_max_difference=float(np.abs(nao.q[:n_nao] - standing.q[-1] - ref[:n_nao]).max()),
                peak_torque=[
                    float(batch.peak_torque[0].max()),
                    float(np.abs(twin.u).max()),
                    float(np.abs(nao.u).max()),
                ],
            )
        )
    return QuickSummary(
        period=period,
        duration=duration,
        push_height=height,
        standing_offset=standing.q[-1].tolist(),
        rows=tuple(rows),
        paper_R_sampled_spectral_radius=paper_r_radius("paper-mid", period),
    )

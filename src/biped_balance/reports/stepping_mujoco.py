"""The MuJoCo check of ``biped-balance stepping``: the one-step prediction against the scripted step, and its section.

The check runs :func:`biped_balance.mujoco.step.check.one_step_limit` (the ``mujoco``
extra) forward and backward; its section of ``stepping.md`` tabulates the
bisection and every trial.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from tqdm import tqdm

from biped_balance.model.lip import StepLimits
from biped_balance.model.params import TwoLinkParams

if TYPE_CHECKING:
    from biped_balance.mujoco.step.check import OneStepCheck

__all__ = ["mujoco_check", "mujoco_section"]


def mujoco_check(
    params: TwoLinkParams, steps: StepLimits, height: float, iterations: int, progress: bool
) -> tuple[OneStepCheck, ...]:
    """The one-step limit on the planar MuJoCo NAO forward and backward, ``iterations`` bisection steps each.

    Parameters
    ----------
    params : TwoLinkParams
        Body parameters of the pendulum prediction.
    steps : StepLimits
        Step length (m) and step time (s) limits.
    height : float
        Push height above the ankle, m.
    iterations : int
        Bisection steps on the impulse in each direction.
    progress : bool
        Show a progress bar (one step per direction).

    Returns
    -------
    tuple of OneStepCheck
        The forward then the backward check: predicted and simulated one-step limits (N·s) and
        the trials.
    """
    from biped_balance.mujoco.step.check import one_step_limit
    from biped_balance.mujoco.step.planar import planar_nao_model

    model = planar_nao_model()
    return tuple(
        one_step_limit(params, height=height, direction=d, steps=steps, iterations=iterations, model=model)
        for d in tqdm((1, -1), desc="mujoco one-step check", disable=not progress, unit="direction")
    )


def mujoco_section(checks: Sequence[OneStepCheck], note: str) -> list[str]:
    """The MuJoCo check's section of ``stepping.md`` (lines); ``note``: why it did not run, when ``checks`` is empty.

    Parameters
    ----------
    checks : sequence of OneStepCheck
        The checks of :func:`mujoco_check`, or empty.
    note : str
        Why the check did not run (used only when ``checks`` is empty).

    Returns
    -------
    list of str
        Markdown lines, starting with an empty line: the heading, then either the note or the
        limits table (N·s), the trials table (impulses N·s, positions m) and the comparison.
    """
    lines = ["", "## MuJoCo check of the one-step prediction", ""]
    if not checks:
        return [*lines, f"The MuJoCo check was {note}."]
    lines += [
        "The multi-body NAO (mujoco.nao, its torso held in the sagittal plane: the model has no roll joints and "
        "would tip sideways in single support) takes the impulse as a 10 ms force pulse at the trunk's CoM and "
        "steps at once with its right leg (mujoco.step): planar-IK swing to the predicted step (the capture point "
        "at touchdown, clipped to the step length) at the step time, the stance CoP at the pendulum's reach, then "
        "both legs hold their touchdown angles. Prediction and script keep 10 % of the toe/heel free. Bisection "
        "on the impulse:",
        "",
        "| direction | predicted one-step limit (N·s) | simulated (N·s) | bracket (N·s) | agreement | runs |",
        "|---|---|---|---|---|---|",
    ]
    for c in checks:
        lines.append(
            f"| {'forward' if c.direction > 0 else 'backward'} | {c.predicted:.3f} | {c.simulated:.3f} | "
            f"[{c.bracket[0]:.3f}, {c.bracket[1]:.3f}] | {100 * c.agreement:.0f} % | {len(c.trials)} |"
        )
    lines += [
        "",
        "| direction | impulse (N·s) | planned step (m) | landed at (m) | capture point at touchdown: pendulum "
        "(m) | MuJoCo (m) | outcome |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in checks:
        for t in c.trials:
            landed, icp = ("—" if math.isnan(v) else f"{v:.3f}" for v in (t.landed_at, t.touchdown_icp))
            outcome = "recovered" if t.recovered else t.event
            lines.append(
                f"| {'forward' if c.direction > 0 else 'backward'} | {t.impulse:.3f} | {t.step_length:.3f} | "
                f"{landed} | {t.predicted_icp:.3f} | {icp} | {outcome} |"
            )
    lines += [
        "",
        *_landing_check(checks),
        "Where they differ: the capture points at touchdown above show it. The pendulum has no centroidal angular "
        "momentum (the push spins the trunk, the hips hold it upright and swing the leg, which moves the "
        "centroidal moment pivot away from the CoP), a massless swing leg (NAO's, a fifth of its mass, carries the "
        "CoM forward), a constant CoM height (the straight stance leg drops it, the landing knee bends), and a "
        "step that lands exactly where planned (the scripted swing overshoots by 1–2 cm).",
    ]
    return lines


def _landing_check(checks: Sequence[OneStepCheck]) -> list[str]:
    """At the simulated limit, how far beyond the new ankle the robot's capture point landed, against r_1."""
    lines = []
    for c in checks:
        ok = [t for t in c.trials if t.recovered and not math.isnan(t.touchdown_icp)]
        if not ok:
            continue
        best = max(ok, key=lambda t: abs(t.impulse))
        beyond = c.direction * (best.touchdown_icp - best.landed_at)
        lines.append(
            f"At the simulated {'forward' if c.direction > 0 else 'backward'} limit ({abs(best.impulse):.3f} N·s) "
            f"the robot's capture point at touchdown is {beyond:.3f} m beyond its new ankle; the pendulum catches "
            f"up to r1 = {c.landed_reach:.3f} m."
        )
    return [*lines, ""] if lines else []

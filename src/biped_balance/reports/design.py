"""``biped-balance design``: the linearisation and the LQR of one robot, as text or JSON."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_balance.control.lqr import LQRDesign, lqr
from biped_balance.model.linearize import Actuation, LinearModel, Model, linearize
from biped_balance.model.params import TwoLinkParams

__all__ = ["DesignReport", "as_dict", "render", "run"]


@dataclass(frozen=True, eq=False)
class DesignReport:
    """A linearisation and its LQR.

    Attributes
    ----------
    params : TwoLinkParams
    model : str
        Linearisation (``"physical"`` or ``"paper"``).
    actuation : str
        Actuated joints of the design.
    Q : tuple of float
        Diagonal of the state weight (4,).
    R : float
        R = r I.
    linear_model : LinearModel
    design : LQRDesign
    """

    params: TwoLinkParams
    model: Model
    actuation: Actuation
    Q: tuple[float, float, float, float]
    R: float
    linear_model: LinearModel
    design: LQRDesign


def run(
    params: TwoLinkParams, *, model: Model, actuation: Actuation, Q: tuple[float, float, float, float], R: float
) -> DesignReport:
    """Linearise ``params`` and design the LQR with ``Q = diag(Q)`` and ``R = R I``.

    Parameters
    ----------
    params : TwoLinkParams
        Body parameters.
    model : str
        Linearisation: ``"physical"`` (the exact Jacobian) or ``"paper"`` (the printed equations).
    actuation : str
        Actuated joints: ``"hip"``, ``"ankle"`` or ``"ankle+hip"``.
    Q : tuple of float
        Diagonal of the state weight, one entry per state (q1, q2, dq1, dq2).
    R : float
        Torque weight r of ``R = r I`` (> 0).

    Returns
    -------
    DesignReport
        The inputs, the linear model and the LQR design.

    Examples
    --------
    >>> from biped_balance.model.params import preset
    >>> report = run(preset("nao"), model="physical", actuation="ankle+hip", Q=(1.0, 1.0, 1.0, 1.0), R=1.0)
    >>> report.design.K.shape, report.design.controllable, report.design.spectral_abscissa < 0
    ((2, 4), True, True)
    >>> render(report, label="nao").splitlines()[0]
    'preset nao, model physical, actuation ankle+hip, Q = diag(1,1,1,1), R = 1 I'
    """
    lin = linearize(params, model=model, actuation=actuation)
    return DesignReport(params, model, actuation, Q, R, lin, lqr(lin, Q=list(Q), R=R))


def as_dict(report: DesignReport) -> dict[str, Any]:
    """The JSON of ``design --json`` (poles as [re, im] pairs, rad/s).

    Parameters
    ----------
    report : DesignReport
        A design.

    Returns
    -------
    dict of str to object
        ``params``, ``model``, ``actuation``, the matrices ``A`` (4, 4), ``B`` (4, m) and the
        gain ``K`` (m, 4) as arrays, ``closed_loop_poles``, ``spectral_radius`` and
        ``spectral_abscissa`` (rad/s) and ``controllable``.
    """
    d = report.design
    return {
        "params": report.params.as_dict(),
        "model": report.model,
        "actuation": report.actuation,
        "A": report.linear_model.A,
        "B": report.linear_model.B,
        "K": d.K,
        "closed_loop_poles": [[float(np.real(z)), float(np.imag(z))] for z in d.poles],
        "spectral_radius": d.spectral_radius,
        "spectral_abscissa": d.spectral_abscissa,
        "controllable": d.controllable,
    }


def render(report: DesignReport, *, label: str) -> str:
    """The text of ``design``; ``label`` names the robot (e.g. the preset).

    Parameters
    ----------
    report : DesignReport
        A design.
    label : str
        Name of the robot printed on the first line.

    Returns
    -------
    str
        Several lines: the settings, A, B, K, the closed-loop poles, spectral radius and
        abscissa (rad/s), damping ratios and controllability; no final newline.
    """
    d, lin = report.design, report.linear_model
    with np.printoptions(precision=6, suppress=False, linewidth=120):
        q = ",".join(f"{v:g}" for v in report.Q)
        return "\n".join(
            [
                f"preset {label}, model {report.model}, actuation {report.actuation}, Q = diag({q}), "
                f"R = {report.R:g} I",
                f"A =\n{lin.A}\nB =\n{lin.B}\nK =\n{d.K}",
                "closed-loop poles: " + ", ".join(f"{z.real:.6g}{z.imag:+.6g}j" for z in d.poles),
                f"spectral radius {d.spectral_radius:.6g} rad/s, spectral abscissa {d.spectral_abscissa:.6g} rad/s",
                f"damping ratios {np.round(d.damping_ratios, 4).tolist()}, controllable {d.controllable}",
            ]
        )

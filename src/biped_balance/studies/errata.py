"""Where the paper's printed equations differ from the physical model, with numbers.

Every entry is computed from the code's own matrices for the given parameters,
so the evidence changes with the model instead of being quoted.  The
``ablation`` shows what each correction does to stability: starting from the
model as printed, the errors are corrected one at a time (sign of G, the
missing m2 g l1, the friction slope, the full M^-1 F), and for every step the
open-loop poles and the closed loop of the paper-designed LQR gain on that
model are listed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_balance.control.analysis import spectral_measures
from biped_balance.control.lqr import PAPER_Q, PAPER_R, lqr
from biped_balance.model.dynamics import FloatArray, friction
from biped_balance.model.linearize import (
    Actuation,
    LinearModel,
    assemble,
    linearize,
    stiffness_paper,
    stiffness_physical,
)
from biped_balance.model.params import TwoLinkParams

__all__ = ["AblationStep", "Erratum", "ablation", "errata"]


@dataclass(frozen=True)
class Erratum:
    """One difference between the printed equations and the physical model.

    Attributes
    ----------
    key : str
        Short identifier, e.g. ``"G-sign"``.
    equation : str
        Where in the paper, e.g. ``"eq (6)"``.
    printed : str
        What the paper prints.
    physical : str
        What the physics gives.
    evidence : dict
        Numbers computed for the parameters at hand.
    effect : str
        What the difference does, in one or two sentences.
    """

    key: str
    equation: str
    printed: str
    physical: str
    evidence: dict[str, Any]
    effect: str


def _c(z: complex) -> list[float]:
    return [float(np.real(z)), float(np.imag(z))]


def _poles(A: FloatArray) -> list[list[float]]:
    return [_c(z) for z in sorted(np.linalg.eigvals(A), key=lambda z: (z.real, z.imag))]


def errata(params: TwoLinkParams, *, actuation: Actuation = "hip") -> list[Erratum]:
    """The list of printed errors, with evidence for ``params``.

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    actuation : {"hip", "ankle", "ankle+hip"}, keyword-only
        Which joint torques are actuated (the paper's is the hip alone).

    Returns
    -------
    list of Erratum
        The errors of eq (6) (stiffness), of the friction terms, of the LQR design and of the text,
        in that order, each with its evidence computed for ``params``.
    """
    paper = linearize(params, model="paper", actuation=actuation)
    phys = linearize(params, model="physical", actuation=actuation)
    return [
        *_stiffness_errata(params, paper, phys),
        *_friction_errata(params, paper, phys, actuation),
        *_design_errata(paper, phys),
        *_text_errata(),
    ]


def _stiffness_errata(p: TwoLinkParams, paper: LinearModel, phys: LinearModel) -> list[Erratum]:
    """Eq (6): the sign of G and the missing m2 g l1."""
    g_paper, g_phys = stiffness_paper(p), stiffness_physical(p)
    return [
        Erratum(
            key="G-sign",
            equation="eqs (1), (6)",
            printed="M ddq = -F dq - G q with G positive definite: gravity restoring, a hanging pendulum",
            physical="about upright gravity is destabilising: M ddq = ... + |G| q "
            "(G negative definite in eq (1)'s form)",
            evidence={
                "eig_Minv_G_printed": sorted(np.linalg.eigvals(np.linalg.inv(paper.M) @ g_paper).real.tolist()),
                "eig_Minv_G_physical": sorted(np.linalg.eigvals(np.linalg.inv(phys.M) @ g_phys).real.tolist()),
                "open_loop_poles_printed": _poles(paper.A),
                "open_loop_poles_physical": _poles(phys.A),
            },
            effect="Printed, M^-1 G has positive eigenvalues (gravity restoring, as for a hanging pendulum); "
            "physically both are negative and the upright is a saddle with two real unstable modes. "
            "The printed model's own open-loop instability is a different, oscillatory one, created by the "
            "non-physical damping of eq (12) (see the ablation).",
        ),
        Erratum(
            key="G-m2gl1",
            equation="eq (6), entry (1,1)",
            printed="G11 = m1 g lc1 + m2 g lc2",
            physical="G11 = m1 g lc1 + m2 g (l1 + lc2): the trunk's weight acts at the hip, l1 above the ankle",
            evidence={
                "G11_printed": float(g_paper[0, 0]),
                "G11_physical_magnitude": float(-g_phys[0, 0]),
                "missing_m2_g_l1": float(p.m2 * p.g * p.l1),
                "relative_error": float((-g_phys[0, 0] - g_paper[0, 0]) / -g_phys[0, 0]),
            },
            effect="The ankle's gravity stiffness is underestimated by the trunk's full weight times the leg length.",
        ),
    ]


def _friction_errata(p: TwoLinkParams, paper: LinearModel, phys: LinearModel, actuation: Actuation) -> list[Erratum]:
    """Eqs (4), (5), (12): the friction slope, its range of validity, the truncated M^-1 F."""
    eps = 1e-7
    slope_fd = (friction(np.array([eps, eps]), p) - friction(np.array([-eps, -eps]), p)) / (2 * eps)
    minvf = phys.Minv_F
    g_paper = stiffness_paper(p)
    return [
        Erratum(
            key="friction-slope",
            equation="eq (4)",
            printed="f_i = c_i alpha / 2 + v_i",
            physical="d/d(dq) [c tanh(alpha dq) + v dq] at dq = 0 is c_i alpha + v_i",
            evidence={
                "f_printed": (np.array([p.c1, p.c2]) * p.alpha / 2 + np.array([p.v1, p.v2])).tolist(),
                "f_physical": (np.array([p.c1, p.c2]) * p.alpha + np.array([p.v1, p.v2])).tolist(),
                "f_finite_difference": slope_fd.tolist(),
            },
            effect="The printed model has roughly half the small-motion joint damping of the tanh friction model.",
        ),
        Erratum(
            key="friction-validity",
            equation="eqs (4)-(5)",
            printed="the tanh friction is replaced by its slope at dq = 0 (either slope)",
            physical="c tanh(alpha dq) is linear only for |dq| << 1/alpha; beyond it the torque saturates at c",
            evidence={"velocity_scale_1_over_alpha": 1.0 / p.alpha, "coulomb_saturation": [p.c1, p.c2]},
            effect="Not a printing error but a limit of both linearisations: a passive ankle gets damping "
            "c alpha + v only while |dq1| stays below about 1/alpha (0.02 rad/s for alpha = 50); "
            "the report's friction-sensitivity table shows what that does to the hip-only LQR.",
        ),
        Erratum(
            key="MinvF-diagonal",
            equation="eq (12)",
            printed="M^-1 F = diag(mf1, mf2)",
            physical="M^-1 is full, so M^-1 F = [[m11 f1, m12 f2], [m21 f1, m22 f2]] is not diagonal",
            evidence={
                "open_loop_poles_printed": _poles(paper.A),
                "open_loop_poles_printed_with_full_Minv_F": _poles(
                    assemble(
                        p,
                        actuation=actuation,
                        G=g_paper,
                        friction_slope=p.alpha / 2,
                        diagonal_minv_f=False,
                        model="printed, full M^-1 F",
                    ).A
                ),
                "Minv_F": minvf.tolist(),
                "offdiag_over_diag": float(np.abs(minvf[~np.eye(2, dtype=bool)]).max() / np.abs(np.diag(minvf)).min()),
            },
            effect="Dropping the off-diagonal entries removes the friction coupling between the joints and "
            "is not harmless: it is what makes the printed model's open loop oscillate unstably (compare its "
            "poles with and without the truncation).",
        ),
    ]


def _design_errata(paper: LinearModel, phys: LinearModel) -> list[Erratum]:
    """Eqs (16), (23), (24) and section 6: the design and its claimed measures."""
    design_paper = lqr(paper, Q=PAPER_Q, R=PAPER_R)
    on_physical = phys.A - phys.B @ design_paper.K
    rho_on_phys, abscissa_on_phys, _ = spectral_measures(np.linalg.eigvals(on_physical))
    return [
        Erratum(
            key="Bu-dimensions",
            equation="eq (16)",
            printed="Bu written as (4x2)(2x4), a 4x4 matrix with m12 tau2, m22 tau2 in its first column",
            physical="u = [tau1, tau2]^T is 2x1, Bu = [0, 0, m12 tau2, m22 tau2]^T is 4x1 (hip actuation)",
            evidence={"B_times_unit_hip_torque": (paper.B @ np.array([0.0, 1.0])).tolist()},
            effect="Notation only: with u a vector, eq (15) is right and the code uses it.",
        ),
        Erratum(
            key="R-penalty",
            equation="eq (23) and the sentence after it",
            printed="Q = I, R = (10e-12) I, 'a higher penalty is placed on the control effort'",
            physical="R = 1e-11 I penalises torque 1e11 times less than the state: nearly free control",
            evidence={
                "R": 10e-12,
                "fastest_pole_paper_design": float(design_paper.spectral_radius),
                "K_hip_row_paper_design": design_paper.K[1].tolist(),
            },
            effect="Cheap control puts one closed-loop pole near -1/sqrt(R) scale (~1e7 rad/s) and demands "
            "torques far beyond any actuator (see the report's peak torques against NAO's limits).",
        ),
        Erratum(
            key="spectral-radius",
            equation="section 6 (conclusions)",
            printed="a smaller spectral radius of A - BK means a more stable robot",
            physical="for dx/dt = (A - BK) x stability and decay rate are set by the spectral abscissa "
            "max Re(λ); the radius max|λ| is the fastest pole (a discrete-time measure)",
            evidence={
                "paper_design_spectral_radius": design_paper.spectral_radius,
                "paper_design_spectral_abscissa": design_paper.spectral_abscissa,
            },
            effect="The radius follows R (the fast pole), not how quickly the robot returns (the slow pole).",
        ),
        Erratum(
            key="paper-gain-on-physical-plant",
            equation="eqs (14), (15), (24)",
            printed="K designed on the printed A, B stabilises the robot",
            physical=f"the same K on the physical linearisation has spectral abscissa {abscissa_on_phys:+.4g} rad/s",
            evidence={
                "closed_loop_poles_on_physical": _poles(on_physical),
                "spectral_abscissa_on_physical": abscissa_on_phys,
                "spectral_radius_on_physical": rho_on_phys,
            },
            effect="stable"
            if abscissa_on_phys < 0
            else "Unstable: the paper's gain, applied to the physical model, does not balance the robot.",
        ),
        Erratum(
            key="oscillations-with-R",
            equation="section 6 (conclusions)",
            printed="a larger R makes the robot settle after a few oscillations",
            physical=f"largest |Im λ| of the physical hip-only LQR for R = 1e-11 … 1e6: "
            f"{_max_imag_over_r(phys):.3g} rad/s (printed model: {_max_imag_over_r(paper):.3g} rad/s)",
            evidence={
                "R_values": _R_SCAN,
            },
            effect="Where the physical poles stay real, oscillation with larger R is a property of the "
            "printed (erroneous) model only.",
        ),
    ]


def _text_errata() -> list[Erratum]:
    """Section 3, 5 and the text: the 1.57 set-point and inconsistencies of wording."""
    return [
        Erratum(
            key="equilibrium-1.57",
            equation="section 3 and the PD law of section 5",
            printed="equilibrium q1 = 1.57 and tau1 = Kp1 (1.57 - q1) - Kd1 dq1",
            physical="upright is pi/2 = 1.5707963…; the toolkit maps the paper's angle as theta1 = pi/2 + q1",
            evidence={"pi_over_2_minus_1.57": math.pi / 2 - 1.57},
            effect="A PD with the literal 1.57 applies a constant kp * 0.8 mrad torque (set-point option).",
        ),
        Erratum(
            key="text-inconsistencies",
            equation="sections 1, 4, 4.2, 5",
            printed="'ZMP (zero momentum point)'; eq (1) called four first-order and eq (8) two second-order "
            "equations; return time 'about 7 times' higher yet 'from 35 sec to 60 sec'; section 5 proposes an "
            "ankle PD while the ankle is passive (tau1 = 0)",
            physical="zero-moment point; eq (1) is two second-order and eq (8) four first-order equations; "
            "35 s to 60 s is a ratio of 1.7; an ankle PD needs an ankle actuator",
            evidence={"ratio_60_over_35": 60 / 35},
            effect="Text only; the toolkit reads section 5 as 'hip LQR plus ankle PD' (controller lqr+pd).",
        ),
    ]


_R_SCAN = [10.0**k for k in range(-11, 7)]


def _max_imag_over_r(model: LinearModel) -> float:
    return float(max(np.abs(lqr(model, R=r).poles.imag).max() for r in _R_SCAN))


@dataclass(frozen=True)
class AblationStep:
    """One intermediate model between the printed and the physical linearisation.

    Attributes
    ----------
    label : str
    open_loop_poles : list of [re, im]
    lqr_spectral_abscissa : float
        Of the LQR closed loop designed on this model (Q, R of the paper).
    paper_gain_spectral_abscissa : float
        Of this model closed with the gain designed on the printed model.
    """

    label: str
    open_loop_poles: list[list[float]]
    lqr_spectral_abscissa: float
    paper_gain_spectral_abscissa: float


def ablation(params: TwoLinkParams, *, actuation: Actuation = "hip") -> list[AblationStep]:
    """Correct the printed model one error at a time (see module docstring).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    actuation : {"hip", "ankle", "ankle+hip"}, keyword-only
        Which joint torques are actuated (the paper's is the hip alone).

    Returns
    -------
    list of AblationStep
        The five models from as printed to physical: each one's open-loop poles (rad/s), the
        spectral abscissa (rad/s) of its own LQR and that of the printed model's LQR gain on it.
    """
    p = params
    g_printed = stiffness_paper(p)
    g_flipped = -g_printed
    g_true = stiffness_physical(p)
    steps: list[tuple[str, FloatArray, float, bool]] = [
        ("as printed (eqs 2-15)", g_printed, p.alpha / 2, True),
        ("+ gravity sign", g_flipped, p.alpha / 2, True),
        ("+ m2 g l1 in G11", g_true, p.alpha / 2, True),
        ("+ friction slope c alpha", g_true, p.alpha, True),
        ("+ full M^-1 F (= physical)", g_true, p.alpha, False),
    ]
    models: list[LinearModel] = [
        assemble(p, actuation=actuation, G=G, friction_slope=s, diagonal_minv_f=d, model=label)
        for label, G, s, d in steps
    ]
    k_paper = lqr(models[0]).K
    out = []
    for m in models:
        out.append(
            AblationStep(
                label=m.model,
                open_loop_poles=_poles(m.A),
                lqr_spectral_abscissa=lqr(m).spectral_abscissa,
                paper_gain_spectral_abscissa=float(np.linalg.eigvals(m.A - m.B @ k_paper).real.max()),
            )
        )
    return out

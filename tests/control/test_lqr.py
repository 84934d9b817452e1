"""Continuous LQR against python-control, scipy and the Riccati equation."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.analysis import DesignError
from biped_balance.control.lqr import lqr, lqr_batch
from biped_balance.model.linearize import linearize
from biped_balance.model.params import preset

control = pytest.importorskip("control")

CASES = [
    (name, model, act, r)
    for name in ("nao", "paper-mid")
    for model in ("paper", "physical")
    for act in ("hip", "ankle", "ankle+hip")
    for r in (1e-3, 1.0)
]


@pytest.mark.parametrize("name, model, actuation, r", CASES)
def test_lqr_matches_python_control(name, model, actuation, r):
    lin = linearize(preset(name), model=model, actuation=actuation)
    design = lqr(lin, Q=np.eye(4), R=r)
    act = np.flatnonzero(np.diag(lin.B_N))
    K_ref, S_ref, E_ref = control.lqr(lin.A, lin.B[:, act], np.eye(4), r * np.eye(act.size))
    assert_allclose(design.K[act], K_ref, rtol=1e-7, atol=1e-9 * np.abs(K_ref).max())
    assert_allclose(design.P, S_ref, rtol=1e-7, atol=1e-9 * np.abs(S_ref).max())
    assert_allclose(np.sort_complex(design.poles), np.sort_complex(E_ref), rtol=1e-6)
    inactive = [j for j in range(2) if j not in act]
    assert np.all(design.K[inactive] == 0)


@pytest.mark.parametrize("model", ["paper", "physical"])
@pytest.mark.parametrize("name", ["nao", "paper-mid", "paper-golden"])
def test_paper_weights_riccati_residual_and_stability(name, model):
    lin = linearize(preset(name), model=model)
    design = lqr(lin)  # Q = I, R = 1e-11 I (eq 23)
    assert_allclose(design.R, 1e-11 * np.eye(2), rtol=1e-15)
    assert design.riccati_residual < 1e-7
    # independent residual of eq (19), relative to the size of its terms
    B = lin.B[:, 1:]
    P = design.P
    res = lin.A.T @ P + P @ lin.A + np.eye(4) - P @ B @ B.T @ P / 1e-11
    assert np.linalg.norm(res) / np.linalg.norm(P @ B @ B.T @ P / 1e-11) < 1e-7
    assert design.spectral_abscissa < 0
    assert_allclose(design.poles, np.linalg.eigvals(lin.A - lin.B @ design.K), rtol=1e-9)
    assert design.spectral_radius == pytest.approx(np.abs(design.poles).max())
    assert design.controllable
    assert np.all((design.damping_ratios > 0) & (design.damping_ratios <= 1 + 1e-12))


def test_full_weights_are_accepted():
    lin = linearize(preset("nao"), actuation="ankle+hip")
    Q = np.array([[2, 0.5, 0, 0], [0.5, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    R = np.array([[1.0, 0.2], [0.2, 2.0]])
    design = lqr(lin, Q=Q, R=R)
    K_ref, _, _ = control.lqr(lin.A, lin.B, Q, R)
    assert_allclose(design.K, K_ref, rtol=1e-8)


def test_batched_lqr_matches_scipy_entry_by_entry():
    import scipy.linalg

    rng = np.random.default_rng(4)
    base = preset("nao")
    variants = [
        dataclasses.replace(
            base,
            m1=base.m1 * rng.uniform(0.7, 1.3),
            m2=base.m2 * rng.uniform(0.7, 1.3),
            lc2=base.lc2 * rng.uniform(0.7, 1.3),
            v1=rng.uniform(0, 0.2),
        )
        for _ in range(1200)  # above the size that splits the batch over threads
    ]
    for actuation, r, rtol in (("hip", 1.0, 1e-9), ("ankle+hip", 0.1, 1e-9), ("hip", 1e-11, 1e-4)):
        models = [linearize(p, actuation=actuation) for p in variants]
        K, P = lqr_batch(models, R=r)
        act = np.flatnonzero(np.diag(models[0].B_N))
        for i in range(0, 1200, 97):
            m = models[i]
            Ba = m.B[:, act]
            P_ref = scipy.linalg.solve_continuous_are(m.A, Ba, np.eye(4), r * np.eye(act.size))
            K_ref = Ba.T @ P_ref / r
            # scipy itself is only ~1e-6 accurate at R = 1e-11 (ill-conditioned): looser there
            assert_allclose(K[i, act], K_ref, rtol=rtol, atol=rtol * np.abs(K_ref).max())
            assert_allclose(P[i], P_ref, rtol=rtol, atol=rtol * np.abs(P_ref).max())
        assert np.all(K[:, [j for j in range(2) if j not in act]] == 0)


def test_batched_lqr_names_a_failing_system():

    bad = dataclasses.replace(preset("nao"), g=0.0, c1=0.0, c2=0.0, v1=0.0, v2=0.0)
    with pytest.raises(DesignError, match=r"not stabilisable: system\(s\) \[1\]"):
        lqr_batch([linearize(preset("nao")), linearize(bad)], R=1.0)

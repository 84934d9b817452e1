"""Controllability, the PBH test, weights and the closed-loop matrix."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.analysis import (
    DesignError,
    closed_loop_matrix,
    is_controllable,
    is_stabilisable,
    loop_spectrum,
    sampled_abscissa,
    sampled_closed_loop_matrix,
    unstabilisable_modes,
    weight_matrix,
    zoh,
)
from biped_balance.control.law import ankle_pd, lqr_controller, lqr_plus_pd
from biped_balance.control.lqr import lqr
from biped_balance.model.linearize import linearize
from biped_balance.model.params import preset


def test_unstabilisable_model_is_a_design_error():
    p = dataclasses.replace(preset("nao"), g=0.0, c1=0.0, c2=0.0, v1=0.0, v2=0.0)
    lin = linearize(p, model="physical", actuation="hip")
    assert not is_controllable(lin.A, lin.B[:, 1:])
    assert not is_stabilisable(lin.A, lin.B[:, 1:])
    with pytest.raises(DesignError, match="not stabilisable"):
        lqr(lin)


def test_weights():
    assert_allclose(weight_matrix(2.0, 4, "Q"), 2 * np.eye(4))
    assert_allclose(weight_matrix([1, 2, 3, 4], 4, "Q"), np.diag([1, 2, 3, 4]))
    with pytest.raises(DesignError, match="Q"):
        weight_matrix([1, 2], 4, "Q")
    with pytest.raises(DesignError, match="symmetric"):
        weight_matrix([[1, 2], [0, 1]], 2, "R")
    lin = linearize(preset("nao"))
    with pytest.raises(DesignError, match="positive semi-definite"):
        lqr(lin, Q=[1, -1, 1, 1])
    with pytest.raises(DesignError, match="positive definite"):
        lqr(lin, R=0.0)
    with pytest.raises(DesignError, match="finite"):
        lqr(lin, R=math.nan)


def test_closed_loop_matrix_of_a_pd_on_the_full_input():
    lin = linearize(preset("nao"))
    pd = ankle_pd(20.0, 2.0)
    expected = lin.A.copy()
    expected[2:, 0] -= lin.B_torque[2:, 0] * 20.0
    expected[2:, 2] -= lin.B_torque[2:, 0] * 2.0
    assert_allclose(closed_loop_matrix(lin, pd), expected, rtol=1e-14)


def test_one_pbh_test_for_one_system_a_batch_and_the_z_plane():

    free = dataclasses.replace(preset("nao"), g=0.0, c1=0.0, c2=0.0, v1=0.0, v2=0.0)
    models = [linearize(preset("nao")), linearize(free), linearize(preset("paper-mid"))]
    A = np.stack([m.A for m in models])
    B = np.stack([m.B[:, 1:] for m in models])
    lam, stuck = unstabilisable_modes(A, B)
    assert stuck.any(axis=1).tolist() == [False, True, False]
    for i, m in enumerate(models):
        lam_i, stuck_i = unstabilisable_modes(m.A, m.B[:, 1:])
        assert_allclose(lam_i, lam[i], rtol=0, atol=0)
        assert np.array_equal(stuck_i, stuck[i])
    # the free pendulum's stuck modes sit at s = 0 (double integrators of the unactuated ankle)
    assert_allclose(lam[1][stuck[1]], 0.0, atol=1e-9)
    # sampled, s = 0 becomes z = e^0 = 1, on the unit circle: still stuck in the z-plane test
    Ad, Bd = zoh(models[1].A, models[1].B[:, 1:], 0.01)
    z, stuck_z = unstabilisable_modes(Ad, Bd, discrete=True)
    assert stuck_z.any()
    assert_allclose(np.abs(z[stuck_z]), 1.0, atol=1e-9)
    # the unstable nao modes (Re s > 0) map outside the unit disc, and the hip moves them
    Ad, Bd = zoh(models[0].A, models[0].B[:, 1:], 0.01)
    z, stuck_z = unstabilisable_modes(Ad, Bd, discrete=True)
    assert (np.abs(z) > 1).any() and not stuck_z.any()


def test_zoh_against_the_block_matrix_exponential():
    import scipy.linalg

    lin = linearize(preset("nao"), actuation="ankle+hip")
    T = 0.01
    big = np.zeros((6, 6))
    big[:4, :4], big[:4, 4:] = lin.A, lin.B_torque
    E = scipy.linalg.expm(big * T)  # [[e^AT, ∫e^As ds B], [0, I]]
    Ad, Bd = zoh(lin.A, lin.B_torque, T)
    assert_allclose(Ad, E[:4, :4], rtol=1e-13, atol=1e-15)
    assert_allclose(Bd, E[:4, 4:], rtol=1e-11, atol=1e-15)


def _paper_and_tame():
    """The paper's section-5 law (hip LQR R = 1e-11 + ankle PD) and a tame LQR (R = 1), on NAO."""
    nao = preset("nao")
    paper = lqr_plus_pd(lqr(linearize(nao), Q=np.eye(4), R=1e-11), 20.0, 2.0)
    tame = lqr_controller(lqr(linearize(nao, actuation="ankle+hip"), Q=np.eye(4), R=1.0))
    return linearize(nao, actuation="ankle+hip"), paper, tame


@pytest.mark.parametrize("period", [0.002, 0.01])
def test_sampled_abscissa_matches_python_control_c2d(period):
    control = pytest.importorskip("control")
    lin, paper, tame = _paper_and_tame()
    sysd = control.c2d(control.ss(lin.A, lin.B_torque, np.eye(4), 0), period, method="zoh")
    for ctrl in (paper, tame):
        z = np.linalg.eigvals(sysd.A - sysd.B @ ctrl.K)
        spectrum = loop_spectrum(lin, ctrl, period=period)
        assert_allclose(spectrum.sampled_abscissa, np.log(np.abs(z)).max() / period, rtol=1e-9)
        assert_allclose(spectrum.sampled_radius, np.abs(z).max(), rtol=1e-9)
        assert spectrum.spectral_abscissa == spectrum.sampled_abscissa
        assert_allclose(sampled_closed_loop_matrix(lin, ctrl, period), sysd.A - sysd.B @ ctrl.K, rtol=1e-9, atol=1e-12)


def test_sampled_abscissa_of_an_exact_exponential_is_the_continuous_abscissa():
    import scipy.linalg

    lin, paper, tame = _paper_and_tame()
    # the paper's |K| ~ 1e7 leaves its closed-loop eigenvalues conditioned to ~1e-6 only
    for ctrl, rtol in ((tame, 1e-10), (paper, 1e-5)):
        Acl = closed_loop_matrix(lin, ctrl)
        for T in (1e-4, 1e-3):
            z = np.linalg.eigvals(scipy.linalg.expm(Acl * T))  # e^(λT): log|z| / T = Re λ exactly
            assert_allclose(sampled_abscissa(z, T), np.linalg.eigvals(Acl).real.max(), rtol=rtol)
    assert sampled_abscissa([0.0, 0.5], 0.01) == pytest.approx(np.log(0.5) / 0.01)  # a deadbeat mode is -inf
    with pytest.raises(DesignError, match="period"):
        sampled_abscissa([0.5], 0.0)


def test_sampled_abscissa_tends_to_the_continuous_one_at_first_order():
    lin, _, tame = _paper_and_tame()
    continuous = loop_spectrum(lin, tame)
    assert continuous.period is None and continuous.sampled_abscissa is None
    assert continuous.spectral_abscissa == continuous.continuous_abscissa < 0
    periods = 1e-2 / 2.0 ** np.arange(5)
    err = np.array(
        [abs(loop_spectrum(lin, tame, period=T).sampled_abscissa - continuous.continuous_abscissa) for T in periods]
    )
    order = np.log2(err[:-1] / err[1:])  # the held law lags by T/2: the abscissa moves O(T)
    assert_allclose(order[-2:], 1.0, atol=0.05)


def test_the_paper_law_is_stable_continuous_and_unstable_held_at_the_dcm_period():
    """Regression: the sampled loop decides stability once a controller period is set."""
    lin, paper, tame = _paper_and_tame()
    held = loop_spectrum(lin, paper, period=0.01)
    assert held.continuous_abscissa < 0  # what the continuous measure alone reported
    assert held.sampled_radius > 1e4 and held.spectral_abscissa > 900  # |z| ~ 1e5: log(1e5) / 0.01 = 1151 rad/s
    assert loop_spectrum(lin, tame, period=0.01).spectral_abscissa < 0

"""Linearisation: the printed equations entry by entry, and the physical Jacobian by finite differences."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.model.dynamics import forward_dynamics
from biped_balance.model.linearize import linearize
from biped_balance.model.params import preset

PRESETS = ["nao", "paper-mid", "paper-golden"]
# rotor inertias (armature) on the preset, and point masses at the link ends with them
VARIANTS = {
    "nao+armature": dataclasses.replace(preset("nao"), Ja1=0.02, Ja2=0.01),
    "point-masses+armature": dataclasses.replace(
        preset("paper-mid"), J1=0.0, J2=0.0, lc1=0.27, lc2=0.27, Ja1=0.004, Ja2=0.002
    ),
}


def _params(name):
    return VARIANTS.get(name) or preset(name)


def _printed(p):
    """Eqs (2)-(7), (10)-(15) transcribed symbol by symbol from the paper."""
    g = p.g
    M = np.array(
        [
            [
                p.J1 + p.m1 * p.lc1**2 + p.m2 * p.l1**2 + 2 * p.m2 * p.l1 * p.lc2 + p.J2 + p.m2 * p.lc2**2,
                p.J2 + p.m2 * p.l1 * p.lc2 + p.m2 * p.lc2**2,
            ],
            [p.J2 + p.m2 * p.l1 * p.lc2 + p.m2 * p.lc2**2, p.J2 + p.m2 * p.lc2**2],
        ]
    )  # eq (2)
    M = M + np.diag([p.Ja1, p.Ja2])  # the rotors' reflected inertia, which the paper has not: on the diagonal
    f1, f2 = p.c1 * p.alpha / 2 + p.v1, p.c2 * p.alpha / 2 + p.v2  # eq (4)
    F = np.diag([f1, f2])  # eq (3)
    G = np.array(
        [[p.m1 * g * p.lc1 + p.m2 * g * p.lc2, p.m2 * g * p.lc2], [p.m2 * g * p.lc2, p.m2 * g * p.lc2]]
    )  # eq (6)
    (m11, m12), (_m21, m22) = np.linalg.inv(M)  # eq (10)
    (mg11, mg12), (mg21, mg22) = np.linalg.inv(M) @ G  # eq (11)
    mf1, mf2 = m11 * f1, m22 * f2  # eq (12): the diagonal of M^-1 F
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-mg11, -mg12, -mf1, 0], [-mg21, -mg22, 0, -mf2]])  # eq (14)
    B = np.array([[0, 0], [0, 0], [0, m12], [0, m22]])  # eq (15)
    return M, F, G, A, B


@pytest.mark.parametrize("name", [*PRESETS, *VARIANTS])
def test_paper_variant_reproduces_the_printed_equations(name):
    p = _params(name)
    lin = linearize(p, model="paper", actuation="hip")
    M, F, G, A, B = _printed(p)
    assert_allclose(lin.M, M, rtol=1e-14, atol=0)
    assert_allclose(lin.F, F, rtol=1e-14, atol=0)
    assert_allclose(lin.G, G, rtol=1e-14, atol=0)
    assert_allclose(lin.A, A, rtol=1e-13, atol=1e-13)
    assert_allclose(lin.B, B, rtol=1e-13, atol=0)
    assert_allclose(lin.C, [[1, 0, 0, 0]])
    # eq (12) drops the off-diagonal entries of a full product
    assert np.abs(lin.Minv_F - np.diag(np.diag(lin.Minv_F))).max() > 0
    assert_allclose(lin.Minv_F_used, np.diag(np.diag(lin.Minv_F)), rtol=0, atol=0)


def _fd_jacobian(p, h=1e-6):
    f = lambda x, u: forward_dynamics(x, u, p)  # noqa: E731
    A = np.column_stack([(f(h * e, np.zeros(2)) - f(-h * e, np.zeros(2))) / (2 * h) for e in np.eye(4)])
    B = np.column_stack([(f(np.zeros(4), h * e) - f(np.zeros(4), -h * e)) / (2 * h) for e in np.eye(2)])
    return A, B


@pytest.mark.parametrize("name", [*PRESETS, *VARIANTS])
def test_physical_variant_is_the_jacobian_of_the_nonlinear_model(name):
    p = _params(name)
    A_fd, B_fd = _fd_jacobian(p)
    lin = linearize(p, model="physical", actuation="ankle+hip")
    scale = np.abs(lin.A).max()
    assert_allclose(lin.A, A_fd, rtol=1e-7, atol=1e-7 * scale)
    assert_allclose(lin.B, B_fd, rtol=1e-8, atol=1e-9)
    assert_allclose(lin.B_torque, B_fd, rtol=1e-8, atol=1e-9)


def test_physical_upright_is_unstable_and_gravity_destabilising():
    lin = linearize(preset("nao"), model="physical")
    assert np.all(np.linalg.eigvals(np.linalg.inv(lin.M) @ lin.G).real < 0)
    assert lin.open_loop_poles.real.max() > 0


@pytest.mark.parametrize("actuation, columns", [("hip", [1]), ("ankle", [0]), ("ankle+hip", [0, 1])])
def test_actuation_selects_input_columns(actuation, columns):
    lin = linearize(preset("nao"), model="physical", actuation=actuation)
    for j in range(2):
        if j in columns:
            assert_allclose(lin.B[:, j], lin.B_torque[:, j], rtol=0, atol=0)
        else:
            assert np.all(lin.B[:, j] == 0)


def test_bad_options_are_rejected():
    with pytest.raises(ValueError, match="model"):
        linearize(preset("nao"), model="exact")
    with pytest.raises(ValueError, match="actuation"):
        linearize(preset("nao"), actuation="knee")

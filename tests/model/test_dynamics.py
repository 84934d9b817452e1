"""Dynamics against independent routes: a sympy Lagrangian, MuJoCo, energy conservation.

Armature (rotor inertia), point masses and CoMs at the link ends are covered by the same routes.
"""

import dataclasses

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import solve_ivp

from biped_balance.model.dynamics import bias, energy, forward_dynamics, friction, mass_matrix
from biped_balance.model.linearize import linearize
from biped_balance.model.params import TwoLinkParams, preset

NAO = preset("nao")
FRICTIONLESS = dataclasses.replace(NAO, c1=0.0, c2=0.0, v1=0.0, v2=0.0)
# reflected rotor inertias of the order of a small geared servo (1e-7 kg·m² behind ~130:1, x some)
ARMATURE = dataclasses.replace(NAO, Ja1=0.012, Ja2=0.004)
# point masses at the link ends, with armature
POINT_MASSES = dataclasses.replace(NAO, J1=0.0, J2=0.0, lc1=NAO.l1, lc2=NAO.l2, Ja1=0.003, Ja2=0.001)


def _random_states(n, seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, (n, 4)) * [1.5, 1.5, 6.0, 6.0]
    u = rng.uniform(-6.0, 6.0, (n, 2))
    return x, u


def _sympy_dynamics(p):
    """M ddq = u - f - b from T - V written directly in Cartesian CoM coordinates."""
    q1, q2, dq1, dq2, t1, t2 = sp.symbols("q1 q2 dq1 dq2 t1 t2")
    m1, m2, l1, lc1, lc2, J1, J2, g = (sp.Float(v) for v in (p.m1, p.m2, p.l1, p.lc1, p.lc2, p.J1, p.J2, p.g))
    Ja1, Ja2 = sp.Float(p.Ja1), sp.Float(p.Ja2)
    q, dq = sp.Matrix([q1, q2]), sp.Matrix([dq1, dq2])
    # CoM positions (x forward, z up); q1 from vertical, q2 relative.
    p1 = sp.Matrix([lc1 * sp.sin(q1), lc1 * sp.cos(q1)])
    p2 = sp.Matrix([l1 * sp.sin(q1) + lc2 * sp.sin(q1 + q2), l1 * sp.cos(q1) + lc2 * sp.cos(q1 + q2)])
    v1, v2 = p1.jacobian(q) * dq, p2.jacobian(q) * dq
    # the rotors turn with the joint rates (reflected through their gears)
    rotors = Ja1 * dq1**2 + Ja2 * dq2**2
    T = (m1 * v1.dot(v1) + m2 * v2.dot(v2) + J1 * dq1**2 + J2 * (dq1 + dq2) ** 2 + rotors) / 2
    V = g * (m1 * p1[1] + m2 * p2[1])
    L = T - V
    M = sp.hessian(T, dq)
    # Euler-Lagrange: M ddq + (d/dt dL/ddq - M ddq) - dL/dq = u - friction
    dLdq = sp.Matrix([sp.diff(L, s) for s in q])
    dLddq = sp.Matrix([sp.diff(L, s) for s in dq])
    bias_expr = dLddq.jacobian(q) * dq - dLdq
    fr = sp.Matrix([p.c1 * sp.tanh(p.alpha * dq1) + p.v1 * dq1, p.c2 * sp.tanh(p.alpha * dq2) + p.v2 * dq2])
    ddq = M.LUsolve(sp.Matrix([t1, t2]) - fr - bias_expr)
    args = (q1, q2, dq1, dq2, t1, t2)
    return sp.lambdify(args, M, "numpy"), sp.lambdify(args, bias_expr, "numpy"), sp.lambdify(args, ddq, "numpy")


@pytest.mark.parametrize("name", ["nao", "paper-mid", "paper-golden", "armature", "point-masses"])
def test_against_sympy_lagrangian(name):
    p = {"armature": ARMATURE, "point-masses": POINT_MASSES}.get(name) or preset(name)
    M_f, b_f, a_f = _sympy_dynamics(p)
    x, u = _random_states(50, seed=1)
    for xi, ui in zip(x, u, strict=True):
        args = (*xi, *ui)
        assert_allclose(mass_matrix(xi[:2], p), np.array(M_f(*args), float), rtol=1e-12, atol=1e-14)
        assert_allclose(bias(xi, p), np.array(b_f(*args), float).ravel(), rtol=1e-11, atol=1e-12)
        assert_allclose(forward_dynamics(xi, ui, p)[2:], np.array(a_f(*args), float).ravel(), rtol=1e-10, atol=1e-10)


def _mujoco_model(p):
    mujoco = pytest.importorskip("mujoco")
    # Hinges about +y: a positive angle tilts +z towards +x (forward), as q1, q2.
    xml = f"""
    <mujoco>
      <option gravity="0 0 -{p.g!r}" integrator="RK4"/>
      <worldbody>
        <body name="leg">
          <joint name="ankle" type="hinge" axis="0 1 0" damping="{p.v1!r}"/>
          <inertial pos="0 0 {p.lc1!r}" mass="{p.m1!r}" diaginertia="{p.J1!r} {p.J1!r} {p.J1!r}"/>
          <body name="trunk" pos="0 0 {p.l1!r}">
            <joint name="hip" type="hinge" axis="0 1 0" damping="{p.v2!r}"/>
            <inertial pos="0 0 {p.lc2!r}" mass="{p.m2!r}" diaginertia="{p.J2!r} {p.J2!r} {p.J2!r}"/>
          </body>
        </body>
      </worldbody>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    return mujoco, model, mujoco.MjData(model)


@pytest.mark.parametrize("viscous", [0.0, 0.3])
def test_against_mujoco_at_100_random_states(viscous):
    # Coulomb friction has no smooth MuJoCo counterpart; viscous friction is joint damping.
    p = dataclasses.replace(FRICTIONLESS, v1=viscous, v2=viscous)
    mujoco, model, data = _mujoco_model(p)
    x, u = _random_states(100, seed=2)
    M_mj = np.zeros((2, 2))
    for xi, ui in zip(x, u, strict=True):
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = xi[:2], xi[2:], ui
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, M_mj)
        assert_allclose(forward_dynamics(xi, ui, p)[2:], data.qacc, rtol=1e-9, atol=1e-9)
        assert_allclose(mass_matrix(xi[:2], p), M_mj, rtol=1e-12, atol=1e-14)
        assert_allclose(bias(xi, p), data.qfrc_bias, rtol=1e-10, atol=1e-12)


def test_batched_calls_equal_single_calls():
    x, u = _random_states(7, seed=3)
    batch = forward_dynamics(x.reshape(7, 1, 4), u.reshape(7, 1, 2), NAO)
    assert batch.shape == (7, 1, 4)
    for i in range(7):
        assert_allclose(batch[i, 0], forward_dynamics(x[i], u[i], NAO), rtol=0, atol=0)
    # u broadcasts against x
    assert forward_dynamics(x, np.zeros(2), NAO).shape == (7, 4)
    with pytest.raises(ValueError, match="shape"):
        forward_dynamics(np.zeros(3), np.zeros(2), NAO)


def test_friction_model():
    dq = np.array([[0.3, -2.0]])
    expected = [NAO.c1 * np.tanh(NAO.alpha * 0.3) + NAO.v1 * 0.3, NAO.c2 * np.tanh(-NAO.alpha * 2.0) - NAO.v2 * 2.0]
    assert_allclose(friction(dq, NAO)[0], expected, rtol=1e-15)


def test_mass_matrix_is_symmetric_positive_definite():
    x, _ = _random_states(50, seed=4)
    M = mass_matrix(x[:, :2], NAO)
    assert_allclose(M, np.swapaxes(M, -1, -2), rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def _rk4_energy_drift(x0, dt, duration=1.0):
    x = np.array(x0, float)
    e0 = energy(x, FRICTIONLESS)
    f = lambda z: forward_dynamics(z, np.zeros(2), FRICTIONLESS)  # noqa: E731
    for _ in range(round(duration / dt)):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return abs(float(energy(x, FRICTIONLESS) - e0))


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
)
def test_energy_is_conserved_without_friction_or_torque(q1, q2, dq1, dq2):
    x0 = [q1, q2, dq1, dq2]
    # Over 0.3 s (before the unconstrained pendulum has fallen far, where the
    # energy error changes sign and single ratios become meaningless).
    coarse, fine = _rk4_energy_drift(x0, 4e-3, 0.3), _rk4_energy_drift(x0, 1e-3, 0.3)
    scale = 1.0 + abs(float(energy(np.array(x0), FRICTIONLESS)))
    assert fine <= 1e-7 * scale
    # RK4 is 4th order: dt / 4 should shrink the drift ~256x; demand 50x
    # unless at the rounding floor.
    assert fine <= coarse / 50 or fine < 1e-12 * scale


def _passive(x, p):
    return forward_dynamics(x, np.zeros(2), p)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(
    masses=st.tuples(st.floats(0.2, 5.0), st.floats(0.2, 5.0)),
    lengths=st.tuples(st.floats(0.1, 0.5), st.floats(0.1, 0.5)),
    # CoM as a fraction of its link, the ends included (1.0: CoM at the far end)
    com=st.tuples(st.sampled_from([0.3, 0.5, 1.0]), st.sampled_from([0.3, 0.5, 1.0])),
    # J as a fraction of m l² / 12 (0: point mass); armature in kg·m²
    inertia=st.tuples(st.sampled_from([0.0, 0.5, 1.0]), st.sampled_from([0.0, 0.5, 1.0])),
    armature=st.tuples(st.sampled_from([0.0, 1e-3, 0.02]), st.sampled_from([0.0, 1e-3, 0.02])),
    x0=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
)
def test_energy_is_conserved_for_any_model(masses, lengths, com, inertia, armature, x0):
    (m1, m2), (l1, l2) = masses, lengths
    p = TwoLinkParams(
        m1=m1, m2=m2, l1=l1, l2=l2, lc1=com[0] * l1, lc2=com[1] * l2,
        J1=inertia[0] * m1 * l1**2 / 12, J2=inertia[1] * m2 * l2**2 / 12,
        Ja1=armature[0], Ja2=armature[1], c1=0.0, c2=0.0, v1=0.0, v2=0.0,
    )  # fmt: skip
    # an adaptive 8th-order integrator (independent of the toolkit's RK4) over 0.3 s
    sol = solve_ivp(lambda t, x: _passive(x, p), (0.0, 0.3), x0, method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success
    e = energy(sol.y.T, p)
    scale = 1.0 + abs(float(e[0]))
    assert np.max(np.abs(e - e[0])) <= 1e-8 * scale
    # and dE/dt = 0 pointwise (a central difference along the flow)
    x, h = np.asarray(x0), 1e-6
    xdot = _passive(x, p)
    assert abs(float(energy(x + h * xdot, p) - energy(x - h * xdot, p)) / (2 * h)) <= 1e-6 * scale


def test_armature_adds_to_the_diagonal_only():
    x, _ = _random_states(20, seed=8)
    difference = mass_matrix(x[:, :2], ARMATURE) - mass_matrix(x[:, :2], NAO)
    assert_allclose(difference, np.broadcast_to(np.diag([0.012, 0.004]), difference.shape), rtol=1e-12, atol=1e-15)
    assert_allclose(bias(x, ARMATURE), bias(x, NAO), rtol=0, atol=0)  # no velocity or gravity terms


# Computed by the code at commit 96523fe, before the armature fields existed (float.hex):
# accelerations at two states and the lower half of A and B (actuation "ankle+hip"); with the
# default armature 0 every bit must stay.
BEFORE_ARMATURE = {
    ("nao", "accel"): (
        "0x1.3b8b0f8af1c80p+5",
        "-0x1.60ee069bf3599p+6",
        "-0x1.3806ede9e5ea2p+6",
        "0x1.277805914eb64p+7",
    ),
    ("nao", "physical"): (
        "0x1.b4b751670f45fp+5",
        "-0x1.c3a38370adca7p+5",
        "-0x1.1975c0ab1beaep+5",
        "0x1.1a18f1030ec36p+6",
        "-0x1.e6dde5e537163p+5",
        "0x1.437779001d1d4p+7",
        "0x1.1a18f1030ec35p+6",
        "-0x1.578b9b4686365p+7",
        "0x1.b9817e89e5848p+3",
        "-0x1.ba817a0ed5e73p+4",
        "-0x1.ba817a0ed5e72p+4",
        "0x1.0d7283d2ebc64p+6",
    ),
    ("nao", "paper"): (
        "0x1.22c0132c30c09p+5",
        "0x1.c3a38370adca7p+5",
        "-0x1.1efa92400862fp+4",
        "-0x0.0p+0",
        "-0x1.e5ae397f7209bp+6",
        "-0x1.437779001d1d4p+7",
        "-0x0.0p+0",
        "-0x1.5e4811c565b4fp+6",
        "0x1.b9817e89e5848p+3",
        "-0x1.ba817a0ed5e73p+4",
        "-0x1.ba817a0ed5e72p+4",
        "0x1.0d7283d2ebc64p+6",
    ),
    ("paper-golden", "accel"): (
        "0x1.f0311706814ccp+4",
        "-0x1.7dc490aba753ep+6",
        "-0x1.b9d63d674478dp+5",
        "0x1.1dc9b8d594b37p+7",
    ),
    ("paper-golden", "physical"): (
        "0x1.4b05ade19d6e5p+5",
        "-0x1.92dc9cf939c22p+5",
        "-0x1.701183cf96eebp+4",
        "0x1.eab002f8f1341p+5",
        "-0x1.8e4415a7c11e0p+5",
        "0x1.859e8dd2a2e3cp+7",
        "0x1.eab002f8f1340p+5",
        "-0x1.a33ec95538be4p+7",
        "0x1.20ae5d57856ffp+3",
        "-0x1.80da5caf2b9c5p+4",
        "-0x1.80da5caf2b9c4p+4",
        "0x1.48d1df29be12cp+6",
    ),
    ("paper-golden", "paper"): (
        "0x1.2df0311190109p+5",
        "0x1.92dc9cf939c22p+5",
        "-0x1.774912f1c7119p+3",
        "-0x0.0p+0",
        "-0x1.4258bded451f2p+7",
        "-0x1.859e8dd2a2e3cp+7",
        "-0x0.0p+0",
        "-0x1.ab773bb643e53p+6",
        "0x1.20ae5d57856ffp+3",
        "-0x1.80da5caf2b9c5p+4",
        "-0x1.80da5caf2b9c4p+4",
        "0x1.48d1df29be12cp+6",
    ),
}


@pytest.mark.parametrize("key", sorted(BEFORE_ARMATURE))
def test_default_armature_changes_no_bit(key):
    name, what = key
    p = preset(name)
    if what == "accel":
        x = [[0.1, -0.2, 0.3, -0.4], [-0.7, 1.1, -2.5, 4.0]]
        got = forward_dynamics(x, [[1.0, -0.5], [-3.0, 2.0]], p)[:, 2:].ravel()
    else:
        lin = linearize(p, model=what, actuation="ankle+hip")
        got = np.concatenate([lin.A[2:].ravel(), lin.B[2:].ravel()])
    assert_array_equal(got, [float.fromhex(v) for v in BEFORE_ARMATURE[key]])


def test_friction_dissipates_energy():
    x = np.array([0.05, -0.05, 0.5, -0.8])
    xdot = forward_dynamics(x, np.zeros(2), NAO)
    # dE/dt = -dq . f(dq) for the passive system; check against a finite difference of E.
    h = 1e-7
    de_dt = (energy(x + h * xdot, NAO) - energy(x - h * xdot, NAO)) / (2 * h)
    assert_allclose(de_dt, -x[2:] @ friction(x[2:], NAO), rtol=1e-6)
    assert de_dt < 0

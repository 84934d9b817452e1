"""The coupled bound: its limits against the per-plane bounds, the re-simulation, its argument checks.

The model alone (settings, the per-foot statics, the torque bounds): test_coupled_model.py.
"""

import dataclasses
import math

import numpy as np
import pytest

from biped_balance.model.frontal import theta_range
from biped_balance.model.frontal_params import NAO_FRONTAL
from biped_balance.model.nao import JOINT_TORQUE
from biped_balance.model.params import ParameterError, preset
from biped_balance.studies.bound.coupled import coupled_bound, per_plane_start
from biped_balance.studies.bound.coupled_model import CoupledSettings
from biped_balance.studies.bound.lateral import LateralBoundSettings, lateral_bound
from biped_balance.studies.bound.ocp import RecoveryProblem
from biped_balance.studies.bound.recovery_model import OcpSettings, unit_push_velocity

NAO = preset("nao")
FRONTAL = NAO_FRONTAL
HEIGHT = NAO.l1 + NAO.lc2
# Coarse, so that each solve takes seconds: 20 holds of 40 ms, one RK4 step each.
OCP = OcpSettings(horizon=0.8, dt=0.04, substeps=1, jit=False)
MARGIN = 1e-4
# The lateral bound's load floor (margin x half the weight per foot), for the 90-degree comparison.
LATERAL_FLOOR = OcpSettings(
    horizon=0.8, dt=0.04, substeps=1, jit=False, min_normal_force=MARGIN * FRONTAL.total_mass * FRONTAL.g
)


@pytest.fixture(scope="module")
def planes():
    """The sagittal ankle+hip optimum (forward) and the lateral bound, with the coupled problem's discretisation."""
    v = unit_push_velocity(NAO, "ankle+hip", HEIGHT)
    sag = RecoveryProblem(NAO, "ankle+hip", OCP).maximize(v, upper=10.0, smooth=1e-6)
    assert sag.success
    lat = lateral_bound(FRONTAL, settings=LateralBoundSettings(horizon=0.8, dt=0.04, substeps=1, margin=MARGIN))
    assert lat.verified
    return (sag.x, sag.control, sag.impulse), (lat.x, lat.tau, lat.impulse)


@pytest.fixture(scope="module")
def diagonal(planes):
    """The coupled optimum at 45 degrees."""
    return _coupled(planes, 45.0)


def _coupled(planes, deg, **settings):
    phi = math.radians(deg)
    s = CoupledSettings(**({"sagittal": OCP, "margin": MARGIN} | settings))
    return coupled_bound(NAO, FRONTAL, phi, height=HEIGHT, settings=s, warm=per_plane_start(phi, *planes))


@pytest.mark.parametrize("motor_limit", [None, JOINT_TORQUE])
def test_forward_the_coupled_bound_is_the_sagittal_one(planes, motor_limit):
    """At 0 the equal split is feasible whatever the per-motor limit: the sagittal bound, to 0.1 %."""
    b = _coupled(planes, 0.0, motor_limit=motor_limit)
    assert b.verified
    np.testing.assert_allclose(b.impulse, planes[0][2], rtol=1e-3)
    assert np.all(np.abs(b.x[:, 4:]) < 1e-6)  # nothing moves sideways
    if motor_limit is not None:
        assert np.all(np.abs(b.tau[:, :2]) <= JOINT_TORQUE + 1e-9)


def test_sideways_the_coupled_bound_is_the_lateral_one(planes):
    """At 90 degrees with lateral.py's load floor: the lateral bound, to 0.1 % (the roll range binds)."""
    b = _coupled(planes, 90.0, sagittal=LATERAL_FLOOR)
    assert b.verified
    np.testing.assert_allclose(b.impulse, planes[1][2], rtol=1e-3)
    assert b.peak_tilt[1] == pytest.approx(theta_range(FRONTAL)[1] * (1 - MARGIN), abs=1e-3)


def test_the_diagonal_is_at_most_the_per_plane_combination(planes, diagonal):
    """Coupling only adds constraints: at 45 degrees at most the per-plane minimum (+0.1 %)."""
    b = diagonal
    assert b.verified
    c = math.cos(math.radians(45.0))
    per_plane = min(planes[0][2], planes[1][2]) / c
    assert 0.9 * per_plane < b.impulse <= per_plane * (1 + 1e-3)
    assert np.all(np.abs(b.tau[:, :2]) <= JOINT_TORQUE + 1e-9)
    assert np.all(np.abs(b.tau[:, 0] + b.tau[:, 1]) <= 2 * JOINT_TORQUE + 1e-9)


def test_the_re_simulation_catches_a_violated_limit(diagonal):
    """The optimum re-simulates; the same torques past a motor's limit, or from a larger push, do not."""
    b = diagonal
    assert b.verified and b.resimulated_failure == "none"
    from biped_balance.studies.bound.coupled import _start
    from biped_balance.studies.bound.coupled_model import resimulate

    s = CoupledSettings(sagittal=OCP, margin=MARGIN)
    v = _start(NAO, FRONTAL, math.radians(45.0), HEIGHT)
    final, failure, _ = resimulate(NAO, FRONTAL, b.impulse * v, b.tau, s)
    assert failure == "none" and np.all(np.abs(final) < 1e-6)
    # the "at rest" test is final_tolerance's: below the replay's own final state it fails, and only it
    strict = dataclasses.replace(s, final_tolerance=0.5 * float(np.abs(final).max()))
    assert resimulate(NAO, FRONTAL, b.impulse * v, b.tau, strict)[1] == "final-state"
    assert resimulate(NAO, FRONTAL, 1.05 * b.impulse * v, b.tau, s)[1] != "none"  # not recovered
    # the same motion against a motor limit 1 % below its largest pitch torque: only the torque check fails
    tighter = dataclasses.replace(s, motor_limit=0.99 * float(np.abs(b.tau[:, :2]).max()))
    assert resimulate(NAO, FRONTAL, b.impulse * v, b.tau, tighter)[1] == "torque"


@pytest.mark.parametrize(
    ("phi", "kwargs", "match"),
    [
        (math.nan, {}, "phi"),
        (0.0, {"height": 0.0}, "height"),
        (0.0, {"guess": -1.0}, "guess"),
        (0.0, {"warm": (np.zeros((3, 6)), np.zeros((2, 7)), 1.0)}, "warm"),
        (0.0, {"frontal": dataclasses.replace(FRONTAL, g=3.7)}, "frontal.g"),
    ],
)
def test_bad_arguments_are_refused_in_one_line(phi, kwargs, match):
    s = CoupledSettings(sagittal=OCP)
    with pytest.raises(ParameterError, match=match) as err:
        args = {"height": HEIGHT, "settings": s} | kwargs
        coupled_bound(NAO, args.pop("frontal", FRONTAL), phi, **args)
    assert "\n" not in str(err.value)


def test_a_maximum_that_does_not_re_simulate_is_certified_just_below_it(planes, diagonal, monkeypatch):
    """The fallback: the maximisation's point refused (as an 'acceptable' IPOPT stop that does not re-simulate
    would be), a fixed-push solve at (1 - 1e-3) x its optimum converges and re-simulates, and is the bound."""
    import biped_balance.studies.bound.coupled as coupled

    real, calls = coupled.resimulate, []

    def refuse_first(*args):
        calls.append(args)
        final, failure, peak = real(*args)
        return (final, "final-state", peak) if len(calls) == 1 else (final, failure, peak)

    monkeypatch.setattr(coupled, "resimulate", refuse_first)
    b = _coupled(planes, 45.0)
    assert b.fixed_solves == 1 and len(calls) == 2
    assert b.verified and b.status == "Solve_Succeeded"
    np.testing.assert_allclose(b.maximised, diagonal.maximised, rtol=1e-9)
    np.testing.assert_allclose(b.impulse, (1 - 1e-3) * b.maximised, rtol=1e-12)
    # the certificate: the fixed solve's own torques recover that push on the numpy models
    v = coupled._start(NAO, FRONTAL, math.radians(45.0), HEIGHT)
    final, failure, _ = real(NAO, FRONTAL, b.impulse * v, b.tau, CoupledSettings(sagittal=OCP, margin=MARGIN))
    assert failure == "none" and np.all(np.abs(final) < 1e-6)


def test_a_converged_maximum_needs_no_fixed_solve(diagonal):
    assert diagonal.fixed_solves == 0 and diagonal.impulse == diagonal.maximised

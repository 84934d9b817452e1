"""The cross-robot study: dimensionless pushes are invariant under a change of mass, and the report writes."""

import dataclasses

from numpy.testing import assert_allclose

from biped_balance.reports import robots as study
from biped_balance.robots import robot_preset


def _heavier(robot, k):
    """``robot`` with every mass, inertia, torque and friction times k: the same dimensionless robot."""
    p = robot.params
    params = dataclasses.replace(
        p, m1=k * p.m1, m2=k * p.m2, J1=k * p.J1, J2=k * p.J2, c1=k * p.c1, c2=k * p.c2, v1=k * p.v1, v2=k * p.v2
    )
    foot = dataclasses.replace(robot.foot, mass=k * robot.foot.mass)
    torque = (k * robot.torque_limit[0], k * robot.torque_limit[1])
    return dataclasses.replace(robot, name="heavy", params=params, foot=foot, torque_limit=torque)


def test_normalised_push_is_invariant_under_mass_scaling(tmp_path):
    nao = robot_preset("nao-v5")
    result = study.run([nao, _heavier(nao, 3.0)], reference=nao, strategies=("ankle", "combined"), progress=False)
    light, heavy = result.rows
    assert_allclose((heavy.scale, light.scale), (3.0, 1.0), rtol=1e-14)
    for name in result.strategies:
        assert_allclose(heavy.normalised[name], light.normalised[name], rtol=1e-9, atol=1e-12)
        assert_allclose(heavy.impulse[name], [3.0 * v for v in light.impulse[name]], rtol=1e-9)
    assert light.normalised["combined"][0] > 0.15  # NAO's combined LQR: 1.72 N·s forward = 0.21 m sqrt(gh)
    assert light.normalised["combined"][0] < light.lip[0]  # below the capture-point bound
    paths = study.write(result, tmp_path)
    assert {p.name for p in paths} >= {"robots.json", "robots.csv", "robots.md", "robots.png", "robots.svg"}
    assert "| heavy |" in study.render(result)


def test_the_shipped_bound_appears_for_its_robot_only():
    nao = robot_preset("nao-v5")
    result = study.run([nao, _heavier(nao, 3.0)], reference=nao, strategies=("combined",), progress=False)
    light, heavy = result.rows
    assert heavy.bound is None  # no record for a robot nobody computed
    assert light.bound is not None
    for i in range(2):  # no controller recovers more than the largest push any torque history recovers
        assert light.normalised["combined"][i] < light.bound[i]
    md = study.render(result)
    assert f"{light.bound[0]:.3f} / {light.bound[1]:.3f}" in md and "| — |" in md

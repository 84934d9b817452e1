"""Parameters: validation, presets, golden section, boots (parallel-axis theorem)."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.model.dynamics import mass_matrix
from biped_balance.model.params import (
    GOLDEN_RATIO,
    PRESETS,
    RANGES,
    ParameterError,
    TwoLinkParams,
    add_boots,
    golden_section,
    preset,
    reflected_inertia,
)

NAO = preset("nao")


@pytest.mark.parametrize("field", ["m1", "m2", "l1", "l2", "alpha"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_positive_fields_are_checked(field, value):
    with pytest.raises(ParameterError, match=field):
        dataclasses.replace(NAO, **{field: value})


@pytest.mark.parametrize("field", ["J1", "J2", "c1", "c2", "v1", "v2", "g", "Ja1", "Ja2"])
def test_nonnegative_fields_are_checked(field):
    dataclasses.replace(NAO, **{field: 0.0})  # zero is allowed
    with pytest.raises(ParameterError, match=field):
        dataclasses.replace(NAO, **{field: -0.1})


@pytest.mark.parametrize("field", TwoLinkParams.field_names())
@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_values_are_rejected(field, value):
    with pytest.raises(ParameterError, match=field):
        dataclasses.replace(NAO, **{field: value})


@pytest.mark.parametrize("field", sorted(RANGES))
@pytest.mark.parametrize("side", ["low", "high"])
def test_each_field_is_refused_outside_its_physical_range(field, side):
    low, high, unit, what = RANGES[field]
    bad = np.nextafter(high, math.inf) if side == "high" else (low / 10 if low > 0 else -1e-300)
    with pytest.raises(ParameterError) as info:
        dataclasses.replace(NAO, **{field: bad})
    message = str(info.value)
    assert message.startswith(f"{field} ({what}) must be within") and unit in message and f"{high:g}" in message


@pytest.mark.parametrize("change", [{"l1": 1e308}, {"m1": 1e300}, {"m1": 1e-300}, {"J2": 1e308}, {"Ja2": 1e308}])
def test_extreme_values_are_refused_by_name_not_by_overflow(change):
    (field,) = change
    with pytest.raises(ParameterError, match=rf"^{field} \("):
        dataclasses.replace(NAO, **change)


def test_the_range_ends_are_allowed():
    for field, (low, high, _, _) in RANGES.items():
        assert getattr(dataclasses.replace(NAO, **{field: high}), field) == high
        if field not in ("l1", "l2", "alpha"):  # a link shorter than its CoM distance; alpha is > 0
            assert getattr(dataclasses.replace(NAO, **{field: low}), field) == low


@pytest.mark.parametrize("lc, length", [("lc1", "l1"), ("lc2", "l2")])
def test_mass_centre_must_lie_on_the_link(lc, length):
    l_value = getattr(NAO, length)
    for good in (0.0, l_value):  # at either end of the link
        assert getattr(dataclasses.replace(NAO, **{lc: good}), lc) == good
    for bad in (1.5 * l_value, np.nextafter(l_value, 1.0), -0.01):
        with pytest.raises(ParameterError, match=f"0 <= {lc} <= {length}"):
            dataclasses.replace(NAO, **{lc: bad})


def test_point_masses_at_the_link_ends_are_allowed():
    p = dataclasses.replace(NAO, J1=0.0, J2=0.0, lc1=NAO.l1, lc2=NAO.l2)
    M = np.array([mass_matrix([0.0, q2], p) for q2 in np.linspace(-np.pi, np.pi, 73)])
    assert np.all(np.linalg.eigvalsh(M) > 0)


@pytest.mark.parametrize(
    "change, message",
    [
        # link 2 without any inertia about the hip
        ({"J2": 0.0, "lc2": 0.0}, "no inertia about the hip"),
        # a point-mass trunk on a leg whose mass sits on the ankle axis: singular at q2 = pi
        # (det M = m2² l1² lc2² sin² q2 without armature)
        ({"J1": 0.0, "lc1": 0.0, "J2": 0.0}, "singular at q2 = pi"),
        # with a hip rotor, det M(pi) = Ja2 m2 (l1 - lc2)²: zero when the trunk's mass reaches the ankle
        ({"J1": 0.0, "lc1": 0.0, "J2": 0.0, "Ja2": 1e-3, "l2": 0.3, "lc2": NAO.l1}, "singular at q2 = pi"),
    ],
)
def test_a_singular_mass_matrix_is_refused(change, message):
    with pytest.raises(ParameterError, match=message):
        dataclasses.replace(NAO, **change)


@pytest.mark.parametrize(
    "rescue", [{"J1": 1e-4}, {"lc1": 0.01}, {"Ja1": 1e-4}, {"J2": 1e-4}, {"Ja2": 1e-4, "lc2": 0.05}]
)
def test_any_one_inertia_makes_the_mass_matrix_regular(rescue):
    p = dataclasses.replace(NAO, **{"J1": 0.0, "lc1": 0.0, "J2": 0.0, **rescue})
    M = np.array([mass_matrix([0.0, q2], p) for q2 in np.linspace(-np.pi, np.pi, 73)])
    assert np.all(np.linalg.det(M) > 0)


def test_the_determinant_bound_is_the_minimum_over_q2():
    # the class Notes' det M(pi) formula, against M(q) itself
    rng = np.random.default_rng(5)
    for _ in range(20):
        p = dataclasses.replace(NAO, **dict(zip(("J1", "J2", "Ja1", "Ja2"), rng.uniform(0.0, 0.02, 4), strict=True)))
        q2 = np.linspace(-np.pi, np.pi, 721)
        det = np.linalg.det(mass_matrix(np.stack([np.zeros_like(q2), q2], -1), p))
        a, c = p.J1 + p.m1 * p.lc1**2 + p.Ja1, p.J2 + p.m2 * p.lc2**2
        bound = a * c + p.m2 * p.l1**2 * p.J2 + p.Ja2 * (a + p.J2 + p.m2 * (p.l1 - p.lc2) ** 2)
        assert_allclose(det.min(), bound, rtol=1e-12)
        assert_allclose(det[0], bound, rtol=1e-12)  # at q2 = -pi


def test_reflected_inertia():
    # NAO's leg gear: a 1e-6 kg·m² rotor appears as 130.85² = 17122 times that at the joint
    assert_allclose(reflected_inertia(1e-6, 130.85), 0.0171217225, rtol=1e-15)  # 1e-6 x 17122.1725
    assert reflected_inertia(0.0, 100.0) == 0.0
    with pytest.raises(ParameterError, match="rotor_inertia"):
        reflected_inertia(-1e-6, 100.0)
    with pytest.raises(ParameterError, match="gear_ratio"):
        reflected_inertia(1e-6, 0.0)


def test_joint_inertia_constructor_round_trip():
    rng = np.random.default_rng(6)
    names = ("m1", "m2", "J1", "J2", "Ja1", "Ja2")
    for _ in range(50):
        values = rng.uniform(0.01, 3.0, 6) * [1, 1, 0.01, 0.01, 0.01, 0.01]
        p = dataclasses.replace(NAO, **dict(zip(names, values, strict=True)))
        I1, I2 = p.joint_inertias
        assert_allclose((I1, I2), (p.J1 + p.m1 * p.lc1**2, p.J2 + p.m2 * p.lc2**2), rtol=1e-15)  # parallel axes
        kept = ("m1", "m2", "l1", "l2", "lc1", "lc2", "Ja1", "Ja2", "c1", "c2", "v1", "v2", "alpha", "g")
        back = TwoLinkParams.from_joint_inertias(I1=I1, I2=I2, **{n: getattr(p, n) for n in kept})
        assert_allclose(list(back.as_dict().values()), list(p.as_dict().values()), rtol=1e-12, atol=1e-17)
        assert back.joint_inertias == pytest.approx((I1, I2), rel=1e-15)


def test_joint_inertia_constructor_limits():
    base = {"m1": 1.0, "m2": 2.0, "l1": 0.3, "l2": 0.4, "lc1": 0.3, "lc2": 0.2}
    point = TwoLinkParams.from_joint_inertias(I1=1.0 * 0.3 * 0.3, I2=2.0 * 0.2 * 0.2, **base)
    assert (point.J1, point.J2) == (0.0, 0.0)  # point masses at lc
    # a shortfall at the rounding level is a point mass, not an error
    nudged = TwoLinkParams.from_joint_inertias(I1=np.nextafter(0.09, 0.0), I2=0.08, **base)
    assert nudged.J1 == 0.0
    with pytest.raises(ParameterError, match=r"I2 must be >= m2 lc2²"):
        TwoLinkParams.from_joint_inertias(I1=0.1, I2=0.07, **base)
    with pytest.raises(ParameterError, match=r"m1 \(leg mass\) must be within \[0.001, 10000\] kg"):
        TwoLinkParams.from_joint_inertias(I1=0.1, I2=0.1, **{**base, "m1": -1.0})
    with pytest.raises(ParameterError, match="I1 must be a finite"):
        TwoLinkParams.from_joint_inertias(I1=math.nan, I2=0.1, **base)


def test_non_numbers_are_rejected():
    with pytest.raises(ParameterError, match="m1"):
        dataclasses.replace(NAO, m1="heavy")
    with pytest.raises(ParameterError, match="m1"):
        dataclasses.replace(NAO, m1=True)


def test_params_are_frozen_and_have_16_fields():
    with pytest.raises(dataclasses.FrozenInstanceError):
        NAO.m1 = 2.0  # type: ignore[misc]
    assert len(NAO.as_dict()) == 16
    assert (NAO.Ja1, NAO.Ja2) == (0.0, 0.0)  # no armature unless given
    assert list(NAO.as_dict()) == list(TwoLinkParams.field_names())


def test_nao_preset_matches_the_data_sheet():
    # ../shared/nao-data.md, "Two-link sagittal equivalent (V5)".
    assert (NAO.m1, NAO.m2, NAO.l1, NAO.lc1, NAO.lc2, NAO.J1, NAO.J2) == (
        1.3822,
        3.3112,
        0.2029,
        0.1075,
        0.1254,
        4.82e-3,
        3.18e-2,
    )
    assert_allclose(NAO.total_mass + 0.612, 5.305, atol=1e-3)  # plus the feet: the V5 total


def test_paper_presets():
    mid, gold = PRESETS["paper-mid"], PRESETS["paper-golden"]
    for p in (mid, gold):
        assert (p.l1, p.l2, p.m1, p.m2) == (0.27, 0.27, NAO.m1, NAO.m2)
        assert_allclose([p.J1, p.J2], [p.m1 * 0.27**2 / 12, p.m2 * 0.27**2 / 12], rtol=1e-15)
    assert mid.lc1 == mid.lc2 == 0.135
    assert_allclose(gold.lc1, 0.103, atol=5e-4)  # the paper's 0.103 m
    assert_allclose((gold.l1 - gold.lc1) / gold.lc1, 1.618, rtol=1e-12)


def test_unknown_preset_names_the_choices():
    with pytest.raises(ParameterError, match="nao"):
        preset("asimo")


def test_golden_section_ratio():
    p = golden_section(NAO)
    for lc, length in ((p.lc1, p.l1), (p.lc2, p.l2)):
        assert_allclose((length - lc) / lc, GOLDEN_RATIO, rtol=1e-14)
    assert (p.m1, p.J1, p.J2) == (NAO.m1, NAO.J1, NAO.J2)
    with pytest.raises(ParameterError, match="phi"):
        golden_section(NAO, phi=-1.0)


def test_add_boots_conserves_mass_moment_and_ankle_inertia():
    mass, height = 0.4, 0.05
    p = add_boots(NAO, mass, height)
    assert_allclose(p.m1, NAO.m1 + mass, rtol=1e-15)
    # First moment about the ankle is additive.
    assert_allclose(p.m1 * p.lc1, NAO.m1 * NAO.lc1 + mass * height, rtol=1e-14)
    # Inertia about the ankle axis is additive (independent of the parallel-axis bookkeeping).
    about_ankle_before = NAO.J1 + NAO.m1 * NAO.lc1**2 + mass * height**2
    assert_allclose(p.J1 + p.m1 * p.lc1**2, about_ankle_before, rtol=1e-14)
    assert p.lc1 < NAO.lc1  # low boots lower the leg's CoM
    assert add_boots(NAO, 0.0, 0.1) == NAO


def test_add_boots_rejects_bad_input():
    with pytest.raises(ParameterError, match="height"):
        add_boots(NAO, 0.1, NAO.l1 + 0.01)
    with pytest.raises(ParameterError, match="mass"):
        add_boots(NAO, -0.1, 0.05)
    with pytest.raises(ParameterError, match="mass"):
        add_boots(NAO, np.nan, 0.05)


def test_com_height_is_the_gravity_stiffness_over_the_weight() -> None:
    # Independent route: the ankle row of the physical linearisation's gravity term is -g m c.
    from biped_balance.model.linearize import linearize

    for name in ("nao", "paper-mid"):
        p = preset(name)
        stiffness = linearize(p, model="physical").G[0, 0]
        np.testing.assert_allclose(-stiffness / (p.g * p.total_mass), p.com_height, rtol=1e-12)

"""The shipped coupled-bound records: reading a benchmark file, and which run they apply to."""

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.strategies import StrategySettings
from biped_balance.model.frontal_params import NAO_FRONTAL
from biped_balance.model.params import preset
from biped_balance.studies.bound.coupled_records import CoupledRecord, coupled_records, shipped_coupled_bound
from biped_balance.studies.bound.records import Bound, shipped_bound
from biped_balance.studies.polar.study import PlaneLimits, combine_planes


def _solve(impulse, maximised, verified):
    return {"impulse": impulse, "maximised": maximised, "verified": verified}


def test_a_row_takes_its_larger_certified_solve_and_its_larger_maximum():
    data = {
        "rows": [
            {"phi_deg": 90.0, "per_plane": 2.0, "warm": _solve(1.9, 1.95, True), "cold": _solve(1.8, 2.1, True)},
            {"phi_deg": 0.0, "per_plane": 3.0, "warm": _solve(2.5, 2.9, False)},
            {"phi_deg": 45.0, "per_plane": 3.2, "cold": {"impulse": 3.1, "verified": True}},  # an older row
        ]
    }
    forward, diagonal, side = coupled_records(data)
    assert [r.phi for r in (forward, diagonal, side)] == [0.0, math.pi / 4, math.pi / 2]  # sorted
    assert (side.impulse, side.maximised, side.verified) == (1.9, 2.1, True)
    assert math.isnan(forward.impulse) and not forward.verified and forward.maximised == 2.9
    assert math.isnan(forward.difference)
    assert (diagonal.impulse, diagonal.maximised) == (3.1, 3.1)  # no maximum recorded: the impulse
    assert_allclose(side.difference, 1.9 / 2.0 - 1.0, rtol=1e-15)


@pytest.mark.parametrize("row", [{"phi_deg": 10.0, "per_plane": 1.0}, {"phi_deg": 200.0, "per_plane": 1.0}])
def test_a_row_without_a_solve_or_past_backward_is_refused(row):
    row = row | ({"warm": _solve(1.0, 1.0, True)} if row["phi_deg"] > 180 else {})
    with pytest.raises(ValueError, match=r"needs a solve and a direction in \[0, 180\]"):
        coupled_records({"rows": [row]})


def _shipped_nao():
    nao = preset("nao")
    settings = StrategySettings()
    bound = shipped_bound(
        nao,
        torque_limit=settings.torque_limit,
        velocity_limit=settings.velocity_limit,
        criteria=settings.criteria,
        height=nao.l1 + nao.lc2,
    )
    assert bound is not None
    return bound


def _shipped_file():
    from importlib import resources

    path = resources.files("biped_balance.robots").joinpath("bounds", "coupled", "nao.json")
    return json.loads(path.read_text(encoding="utf-8"))


def test_nao_at_its_defaults_has_the_shipped_records_from_forward_to_backward():
    data = _shipped_file()
    records = shipped_coupled_bound(_shipped_nao(), data["lateral_bound"])
    assert len(records) >= 5 and records[0].phi == 0.0 and records[-1].phi == math.pi
    certified = [r for r in records if r.verified]
    assert all(0 < r.impulse <= r.maximised for r in certified)
    assert all(math.isnan(r.impulse) for r in records if not r.verified)  # no number claimed
    assert len(certified) == len(records)  # every direction, 67.5 deg since the 0.01 at-rest test (docs/polar.md)
    # the file's per-plane figure is the combination of the same two bounds (polar's bound curve)
    b = _shipped_nao()
    axes = PlaneLimits(b.forward, b.backward, data["lateral_bound"], data["lateral_bound"], ("bound",) * 4)
    expected = combine_planes(axes, np.array([r.phi for r in records]))[0]
    assert_allclose([r.per_plane for r in records], expected, rtol=1e-12)


def test_another_lateral_bound_or_a_sagittal_bound_from_elsewhere_has_none():
    b = _shipped_nao()
    lateral = _shipped_file()["lateral_bound"]
    assert shipped_coupled_bound(b, lateral * (1 + 1e-6)) == ()
    other = Bound(b.mode, b.height, b.forward, b.backward, b.verified, "bound.json")  # a user's own run
    assert shipped_coupled_bound(other, lateral) == ()


def test_the_per_plane_figure_follows_the_run_s_sagittal_bound():
    # The coupled solves do not depend on the sagittal records (they only started the warm solves):
    # the comparison does, and it is recomputed from the bound it is given.
    b = _shipped_nao()
    lateral = _shipped_file()["lateral_bound"]
    moved = Bound(b.mode, b.height, b.forward, 1.1 * b.backward, b.verified, b.source)
    before, after = shipped_coupled_bound(b, lateral), shipped_coupled_bound(moved, lateral)
    np.testing.assert_array_equal([r.impulse for r in after], [r.impulse for r in before])  # nan == nan here
    back = after[-1]
    assert back.phi == math.pi
    assert_allclose(back.per_plane, 1.1 * b.backward, rtol=1e-12)
    assert_allclose(after[0].per_plane, before[0].per_plane, rtol=1e-12)  # forward: unchanged


def test_the_records_lateral_bound_is_the_one_polar_computes():
    """The match is exact because both come from the same solve: the frontal bound at its defaults."""
    pytest.importorskip("casadi")
    from biped_balance.model.nao import NAO_FOOT
    from biped_balance.studies.bound.lateral import lateral_bound

    assert lateral_bound(NAO_FRONTAL, foot=NAO_FOOT).impulse == pytest.approx(
        _shipped_file()["lateral_bound"], rel=1e-9
    )


def test_a_record_is_frozen():
    r = CoupledRecord(phi=0.0, impulse=1.0, maximised=1.0, verified=True, per_plane=1.0)
    with pytest.raises(AttributeError):
        r.impulse = 2.0  # type: ignore[misc]

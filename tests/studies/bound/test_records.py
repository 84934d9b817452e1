"""Shipped bound records: each replays on today's simulator, and is used only for its own robot and limits."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from biped_balance.control.strategies import StrategySettings
from biped_balance.model.params import TwoLinkParams, preset
from biped_balance.robots import ROBOT_NAMES, robot_preset
from biped_balance.studies.bound.records import (
    bound_of,
    load_bound,
    matches,
    settings_of,
    shipped_bound,
    shipped_records,
)
from biped_balance.studies.bound.recovery_model import OcpSettings, unit_push_velocity
from biped_balance.studies.bound.resimulation import replay
from biped_balance.studies.bound.study import search_upper

RECORDS = shipped_records()


def test_nao_has_a_shipped_record_with_its_provenance() -> None:
    assert "nao" in RECORDS
    data = RECORDS["nao"]
    assert data["params"] == preset("nao").as_dict()
    assert data["provenance"]["toolkit"].startswith("biped-balance ")
    pairs = {(r["mode"], r["direction"]) for r in data["records"]}
    assert pairs >= {("ankle+hip", "forward"), ("ankle+hip", "backward")}


@pytest.mark.parametrize("name", sorted(RECORDS))
def test_every_shipped_record_is_a_known_robot(name: str) -> None:
    # A record's parameters are today's preset's: a preset that changes fails here until it is recomputed.
    params = preset("nao") if name == "nao" else robot_preset(name).params
    assert name == "nao" or name in ROBOT_NAMES
    assert RECORDS[name]["params"] == params.as_dict()
    assert RECORDS[name]["settings"]["upper"] == search_upper(params)  # the CLI's search limit


@pytest.mark.parametrize(
    ("name", "index"), [(name, i) for name in sorted(RECORDS) for i in range(len(RECORDS[name]["records"]))]
)
def test_every_shipped_torque_history_replays_on_the_simulator(name: str, index: int) -> None:
    # The bound's certificate, re-checked without the optimiser: the stored torque history, held over
    # each 10 ms, brings the pushed robot to rest under every limit on today's RK4 simulator.
    data = RECORDS[name]
    rec = data["records"][index]
    params = TwoLinkParams(**data["params"])
    sign = 1.0 if rec["direction"] == "forward" else -1.0
    x0 = rec["impulse"] * sign * unit_push_velocity(params, rec["mode"], rec["height"])
    settings = settings_of(data)
    reference = np.asarray(rec["x"])
    np.testing.assert_allclose(reference[0], x0, rtol=1e-9, atol=1e-12)
    every = round(settings.ocp.dt / settings.resim_dt)
    control = np.asarray(rec["control"])
    _, margins = replay(
        params, rec["mode"], control, x0, settings.ocp, dt=settings.resim_dt, reference=reference, every=every
    )
    assert rec["verified"]
    assert margins.survived, margins
    assert margins.tracks, margins
    # The replay is the record's own re-simulation: same margins to rounding.
    np.testing.assert_allclose(margins.toe, rec["margins"]["toe"], atol=1e-9)
    np.testing.assert_allclose(margins.heel, rec["margins"]["heel"], atol=1e-9)


def test_shipped_bound_matches_only_its_own_robot_and_limits() -> None:
    nao, s = preset("nao"), StrategySettings()
    trunk = nao.l1 + nao.lc2
    own = {"torque_limit": s.torque_limit, "velocity_limit": s.velocity_limit, "criteria": s.criteria}
    bound = shipped_bound(nao, height=trunk, **own)
    assert bound is not None and bound.verified
    assert bound.source == "shipped: robots/bounds/nao.json"
    fwd = next(r for r in RECORDS["nao"]["records"] if (r["mode"], r["direction"]) == ("ankle+hip", "forward"))
    assert bound.forward == fwd["impulse"]
    # Any change of the robot, its limits or the failure criteria: no bound rather than a wrong one.
    assert shipped_bound(replace(nao, m2=nao.m2 * 1.01), height=trunk, **own) is None
    assert shipped_bound(nao, height=trunk, **(own | {"torque_limit": (3.0, 3.0)})) is None
    slippery = replace(s.criteria, friction_coefficient=0.5)
    assert shipped_bound(nao, height=trunk, **(own | {"criteria": slippery})) is None
    assert shipped_bound(nao, height=0.2, **own) is None  # no record at that height
    assert not matches({}, nao, **own)


def test_bound_files_are_read_or_refused_with_the_reason(tmp_path) -> None:
    path = tmp_path / "bound.json"
    path.write_text(json.dumps(RECORDS["nao"]), encoding="utf-8")
    nao = preset("nao")
    assert load_bound(path, nao.l1 + nao.lc2).source == str(path)
    with pytest.raises(ValueError, match=r"no ankle\+hip bound at height 0\.1000 m"):
        load_bound(path, 0.1)
    with pytest.raises(ValueError, match=r"not a bound\.json"):
        bound_of([1, 2], 0.3)


def test_a_bound_file_is_checked_as_a_shipped_record_is(tmp_path) -> None:
    from biped_balance.studies.bound.records import load_matching_bound, mismatch

    nao, s = preset("nao"), StrategySettings()
    own = {"torque_limit": s.torque_limit, "velocity_limit": s.velocity_limit, "criteria": s.criteria}
    path = tmp_path / "bound.json"
    path.write_text(json.dumps(RECORDS["nao"]), encoding="utf-8")
    trunk = nao.l1 + nao.lc2
    assert load_matching_bound(path, nao, height=trunk, **own) == replace(
        shipped_bound(nao, height=trunk, **own), source=str(path)
    )
    assert mismatch(RECORDS["nao"], nao, **own) is None
    with pytest.raises(ValueError, match=r"another setup: params\.m2 is 3\.3112 there, 3\.4 here"):
        load_matching_bound(path, replace(nao, m2=3.4), height=trunk, **own)
    with pytest.raises(ValueError, match=r"torque_limit is \[6\.046, 6\.046\] there, \[3\.0, 3\.0\] here"):
        load_matching_bound(path, nao, height=trunk, **(own | {"torque_limit": (3.0, 3.0)}))
    for bad in (math.nan, -0.5, None, True):
        broken = json.loads(json.dumps(RECORDS["nao"]))
        broken["records"][1]["impulse"] = bad
        path.write_text(json.dumps(broken), encoding="utf-8")
        with pytest.raises(ValueError, match=r"records\[1\]\.impulse must be a finite number >= 0"):
            load_matching_bound(path, nao, height=trunk, **own)
    path.write_text("[" * 10_000 + "]" * 10_000, encoding="utf-8")
    with pytest.raises(ValueError, match="nested too deeply"):
        load_matching_bound(path, nao, height=trunk, **own)


def test_settings_read_back_from_a_record_are_the_ones_written() -> None:
    from biped_balance.studies.bound.records import settings_dict
    from biped_balance.studies.bound.study import BoundSettings

    for settings in (BoundSettings(), BoundSettings(ocp=OcpSettings(velocity_limit=(math.inf, math.inf), substeps=4))):
        data = json.loads(json.dumps({"settings": settings_dict(settings)}))
        assert settings_of(data) == settings

"""The strategies report: run computes, write writes what render and as_dict give."""

import csv
import json
from dataclasses import replace

import pytest

from biped_balance.control.strategies import StrategySettings
from biped_balance.model.params import preset
from biped_balance.reports import strategies


def test_run_render_write(tmp_path):
    nao = preset("nao")
    result = strategies.run(
        nao, settings=StrategySettings(duration=1.0, dt=4e-3), strategies=("ankle",), max_impulse=1.0, progress=False
    )
    assert [(r.direction, r.where) for r in result.rows] == [
        ("forward", "trunk CoM"),
        ("backward", "trunk CoM"),
        ("forward", "chosen"),
        ("backward", "chosen"),
    ]
    for row in result.rows:
        assert row.bracket_low <= row.impulse <= row.bracket_high <= 1.0
    assert result.lip_estimate[0] > 0 and result.lip_estimate[1] > 0
    paths = strategies.write(result, tmp_path)
    assert {p.name for p in paths} == {f"strategies.{ext}" for ext in ("json", "csv", "md", "png", "svg")}
    assert (tmp_path / "strategies.md").read_text() == strategies.render(result)
    data = json.loads((tmp_path / "strategies.json").read_text())
    assert data["rows"][0]["impulse"] == result.rows[0].impulse
    assert data["lip_estimate"] == {"forward": result.lip_estimate[0], "backward": result.lip_estimate[1]}
    with (tmp_path / "strategies.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 4


def _bound_file(path, records):
    path.write_text(json.dumps({"records": records}))
    return path


def test_load_bound_picks_the_mode_and_height(tmp_path):
    records = [
        {"mode": "ankle+hip", "direction": "forward", "height": 0.3283, "impulse": 2.8, "verified": True},
        {"mode": "ankle+hip", "direction": "backward", "height": 0.3283, "impulse": 1.5, "verified": True},
        {"mode": "ankle", "direction": "forward", "height": 0.3283, "impulse": 1.0, "verified": True},
        {"mode": "ankle+hip", "direction": "forward", "height": 0.2, "impulse": 9.0, "verified": False},
    ]
    path = _bound_file(tmp_path / "bound.json", records)
    bound = strategies.load_bound(path, 0.3283)
    assert bound == strategies.Bound("ankle+hip", 0.3283, 2.8, 1.5, True, str(path))
    row = strategies.StrategyRow("mpc", "backward", "trunk CoM", 0.3283, 1.2, 1.2, 1.3, 0.5, "tip-toe")
    assert strategies.percent_of_bound(row, bound) == pytest.approx(80.0, rel=1e-12)
    off = strategies.StrategyRow("mpc", "backward", "chosen", 0.2, 1.2, 1.2, 1.3, 0.5, "tip-toe")
    assert strategies.percent_of_bound(off, bound) is None
    with pytest.raises(ValueError, match="no ankle\\+hip bound"):
        strategies.load_bound(path, 0.25)
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match=r"not a bound\.json"):
        strategies.load_bound(tmp_path / "list.json", 0.3283)


def test_the_percent_column_is_the_row_over_the_bound(tmp_path):
    nao = preset("nao")
    trunk = nao.l1 + nao.lc2
    bound = strategies.Bound("ankle+hip", trunk, 2.0, 1.0, True)
    result = strategies.run(
        nao,
        settings=StrategySettings(duration=1.0, dt=4e-3),
        strategies=("ankle",),
        max_impulse=1.0,
        bound=bound,
        progress=False,
    )
    md = strategies.render(result)
    fwd = next(r for r in result.rows if (r.direction, r.where) == ("forward", "trunk CoM"))
    assert f"| {100 * fwd.impulse / 2.0:.1f} |" in md
    strategies.write(result, tmp_path)
    with (tmp_path / "strategies.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[0]["percent_of_bound"]) == pytest.approx(100 * fwd.impulse / 2.0, rel=1e-9)
    assert rows[2]["percent_of_bound"] == ""  # the chosen height (l1) is not the bound's
    assert "Above 100 %" not in md
    low = strategies.render(replace(result, bound=strategies.Bound("ankle+hip", trunk, 0.1, 0.1, False)))
    assert "NOT verified" in low and "Above 100 %: ankle backward, ankle forward." in low


def test_a_recovery_at_the_search_end_is_shown_as_a_lower_bound():
    # 0.05 N·s at the trunk's CoM is far inside the combined LQR's limit (1.708 N·s): every row ends at the cap
    result = strategies.run(
        preset("nao"),
        settings=StrategySettings(duration=1.0, dt=4e-3),
        strategies=("combined",),
        max_impulse=0.05,
        progress=False,
    )
    rows = [r for r in result.rows if r.bracket_low >= result.max_impulse]
    assert rows, "the combined LQR recovers 0.05 N·s"
    text = strategies.render(result)
    for r in rows:
        assert f"| >= {r.impulse:.3f} |" in text
    assert "recovered at the search's end (0.05 N·s" in text


def test_the_shipped_bound_is_used_on_defaults_and_only_for_its_limits():
    from biped_balance.studies.bound.records import shipped_records

    nao = preset("nao")
    quick = {"strategies": ("ankle",), "max_impulse": 0.5, "progress": False}
    result = strategies.run(nao, settings=StrategySettings(duration=1.0, dt=4e-3), **quick)
    assert result.bound is not None and result.bound.source == "shipped: robots/bounds/nao.json"
    fwd = [r for r in shipped_records()["nao"]["records"] if (r["mode"], r["direction"]) == ("ankle+hip", "forward")]
    assert result.bound.forward == fwd[0]["impulse"]
    assert "shipped: robots/bounds/nao.json" in strategies.render(result)
    # Other torque limits: the shipped record does not apply, and the report says so.
    weak = strategies.run(nao, settings=StrategySettings(duration=1.0, dt=4e-3, torque_limit=(3.0, 3.0)), **quick)
    assert weak.bound is None and "no shipped record matches" in strategies.render(weak)
    assert strategies.run(nao, settings=StrategySettings(duration=1.0, dt=4e-3), bound=None, **quick).bound is None


def test_a_push_that_never_leaves_the_band_says_so():
    nao = preset("nao")
    result = strategies.run(
        nao, settings=StrategySettings(duration=1.0, dt=4e-3), strategies=("ankle",), max_impulse=1.0, progress=False
    )
    row = next(r for r in result.rows if (r.direction, r.where) == ("forward", "chosen"))
    assert row.return_time == 0.0 and row.failure == "slip"  # at the hip's height the foot slips first
    assert "| 0 (never left the band) | slip |" in strategies.render(result)

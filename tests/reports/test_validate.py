"""``biped-balance validate``: predictions against the twin and NAO, paper cases, Coulomb study, CLI."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("mujoco")

from biped_balance.cli import main
from biped_balance.model.params import preset
from biped_balance.reports import validate
from biped_balance.studies.validation.quick import quick_summary


def test_validate_command(tmp_path, capsys, monkeypatch):
    import mujoco

    monkeypatch.setattr(validate, "PAPER_DURATION", 3.0)  # long enough for the settling cases (about 2 s)
    compiled = []
    original = mujoco.MjModel.from_xml_string
    monkeypatch.setattr(
        mujoco.MjModel, "from_xml_string", staticmethod(lambda xml: compiled.append(xml) or original(xml))
    )
    assert main(["validate", "--duration", "1", "--impulses=-1,0.5,3", "--out", str(tmp_path), "--quiet"]) == 0
    # Each model variant compiled once (was one per run, 150+): twin on the floor with and without Coulomb,
    # pinned twin of paper-mid and paper-golden (paper cases) and of NAO with and without Coulomb; NAO with
    # the knee servo and welded, each with and without Coulomb (4).
    assert len(compiled) == len(set(compiled)) == 10
    data = json.loads((tmp_path / "validation.json").read_text())
    assert len(data["rows"]) == 9  # 3 strategies x 3 pushes
    for key in ("linear_vs_twin", "linear_vs_nao", "nonlinear_vs_twin", "nonlinear_vs_nao", "twin_vs_nao"):
        table = data["confusion"][key]
        assert sum(table["counts"].values()) == table["rows"] == 9
        assert 0.0 <= table["agreement"] <= 1.0
    # a 3 N·s push topples every model, a 0.5 N·s push on the combined LQR none
    for r in data["rows"]:
        if r["impulse"] == 3.0:
            assert r["twin"]["falls"] and r["nao"]["falls"] and r["nonlinear"]["falls"]
        if r["impulse"] == 0.5 and r["strategy"] == "combined":
            assert not any(r[k]["falls"] for k in ("linear", "nonlinear", "twin", "nao"))
    o = data["overlay"]
    assert o["max_angle_difference"]["twin"][0] < 0.01  # the twin follows the nonlinear model closely
    assert max(o["max_angle_difference"]["nao_from_standing"]) < 0.05
    assert o["nao_cop_minus_toolkit_cop"] < 0.01
    paper = data["paper_cases"]
    assert len(paper["rows"]) == 12  # 2 presets x (hip, lqr+pd, dlqr) x 2 disturbances
    assert min(paper["sampled_spectral_radius_R_1e-11"].values()) > 1.0  # R = 1e-11 is unstable at 10 ms
    for r in paper["rows"]:
        assert (r["toolkit_event"] != "none") == r["twin_fell"]  # the pinned twin falls where the toolkit does
        if r["controller"] == "lqr+pd" and r["disturbance"] == "upper":  # both settle: same return time
            assert_allclose(r["return_time_twin"], r["return_time_toolkit"], atol=0.05)
    for joint in ("ankle", "hip"):  # welded knees: the rigid-leg response within the soft contact's give
        ir = data["instant_response"][joint]
        assert_allclose(ir["nao_locked_knee"], ir["two_link"], rtol=0.12)
    assert len(data["findings"]) >= 5
    # the policies under the same pushes: the same object on the two-link loop, the twin and NAO
    policies = data["policies"]
    if policies is None:  # no DAQP: said why
        assert "[mpc]" in data["policies_note"]
    else:
        assert len(policies["rows"]) == 6 and policies["period"] == 0.01  # mpc, capture-point x 3 pushes
        for r in policies["rows"]:
            if r["impulse"] == 0.5:
                assert not any(r[k]["falls"] for k in ("nonlinear", "twin", "nao")), r["strategy"]
            if r["impulse"] == 3.0:
                assert r["nonlinear"]["falls"]  # beyond even the ankle+hip bound's order (2.6 N·s forward)
        assert all(0.0 <= v <= 1.0 for a in policies["agreement"].values() for v in a.values())
        assert "## Policies: MPC and capture point" in (tmp_path / "validation.md").read_text()
    for name in ("validation.md", "validation_overlay.png", "validation_paper_cases.png", "validation_outcomes.png"):
        assert (tmp_path / name).exists()
    assert "fails to predict" in (tmp_path / "validation.md").read_text()
    capsys.readouterr()
    for bad in (["--period", "0.0015"], ["--delay", "-1"], ["--impulses", "1,x"]):
        assert main(["validate", *bad, "--out", str(tmp_path)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and bad[0] in err


def test_validate_v6_period_and_delay(tmp_path):
    result = validate.run(
        preset("nao"),
        period=0.012,
        delay=1,
        duration=0.6,
        impulses=(0.5,),
        paper_duration=0.6,
        progress=False,
    )
    assert result.period == 0.012 and result.delay == 1
    assert all(not r.nao.falls for r in result.rows if r.strategy == "combined")
    assert result.coulomb.nao_max_difference > 0  # frictionloss changes the trajectory
    assert np.isfinite(result.coulomb.toolkit_max_difference)
    paths = validate.write(result, tmp_path)
    assert {p.name for p in paths} >= {"validation.json", "validation.md", "validation_outcomes.svg"}
    doc = json.loads((tmp_path / "validation.json").read_text())
    assert doc["period"] == 0.012 and len(doc["rows"]) == 3 and doc["findings"] == validate.document(result)["findings"]


def test_validate_without_mujoco_names_the_extra(monkeypatch, capsys, tmp_path):
    import sys

    monkeypatch.setitem(sys.modules, "mujoco", None)
    assert main(["validate", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "biped-balance[mujoco]" in err and len(err.strip().splitlines()) == 1


def test_quick_summary_for_the_reproduction_report():
    summary = quick_summary(preset("nao"), duration=1.5)
    assert [r.impulse for r in summary.rows] == [1.0, 2.0, 3.0]
    small = summary.rows[0]
    assert (small.toolkit, small.twin, small.nao) == ("none", "none", "none")
    assert small.twin_max_difference < 0.01 and small.nao_max_difference < 0.05
    assert summary.rows[2].twin in ("diverged", "foot-tilt") and summary.rows[2].nao != "none"
    assert summary.paper_R_sampled_spectral_radius > 1.0
    text = "\n".join(validate.render_summary(summary.as_dict()))
    assert "Validation in MuJoCo" in text and text.count("\n| ") == 4  # header + 3 rows


def test_reproduction_report_without_mujoco_says_so(monkeypatch):
    import sys

    from biped_balance.reports import reproduce

    monkeypatch.setitem(sys.modules, "mujoco", None)
    assert reproduce._validation_summary() is None
    assert "biped-balance[mujoco]" in "\n".join(validate.render_summary(None))

"""``biped-balance validate``: predictions against the twin and NAO, paper cases, Coulomb study, CLI."""

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("mujoco")

from biped_balance.cli import main
from biped_balance.io.files import write_json
from biped_balance.model.params import preset
from biped_balance.reports import validate
from biped_balance.studies.validation.coulomb import CoulombRepresentation, CoulombRow, CoulombStudy
from biped_balance.studies.validation.grid import GridRow, TrialResult, confusion
from biped_balance.studies.validation.parts import COULOMB_MODES, MODELS, PREDICTIONS, Overlay, PaperCase, PaperCases
from biped_balance.studies.validation.policies import PolicyGrid, PolicyRow
from biped_balance.studies.validation.quick import quick_summary
from biped_balance.studies.validation.study import Validation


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
        assert main(["validate", *bad, "--out", str(tmp_path / "bad")]) == 2  # a new folder: the option is named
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
    text = "\n".join(validate.render_summary(summary))
    assert "Validation in MuJoCo" in text and text.count("\n| ") == 4  # header + 3 rows


def test_reproduction_report_without_mujoco_says_so(monkeypatch):
    import sys

    from biped_balance.reports import reproduce

    monkeypatch.setitem(sys.modules, "mujoco", None)
    assert reproduce._validation_summary() is None
    assert "biped-balance[mujoco]" in "\n".join(validate.render_summary(None))


@pytest.mark.parametrize(
    ("policies", "golden"), [(True, "validation-golden"), (False, "validation-golden-no-policies")]
)
def test_report_renders_from_the_typed_result_with_the_same_bytes_as_before(tmp_path, policies, golden):
    # The golden files are what the report wrote for this result when it rendered from the JSON dict.
    result = tiny_validation(policies=policies)
    data = Path(__file__).parent / "data"
    path = write_json(tmp_path / "validation.json", validate.document(result))
    assert path.read_bytes() == (data / f"{golden}.json").read_bytes()
    assert validate.render(result) == (data / f"{golden}.md").read_text(encoding="utf-8")
    doc = json.loads(path.read_text())
    assert doc["findings"] == validate.findings(result) and len(doc["findings"]) == 11
    text = validate.render(result)
    assert ("| mpc | +0.50 |" in text) == policies and ("Not run: the policies" in text) != policies
    assert "Disagreements: ankle -1.00 N·s (toolkit tip-toe, NAO none)" in text


# A small, hand-made Validation (no simulation): every part holds numbers that reach each branch of the report
# (wrong and instant falls, a NAO fall, None return times, the policies run and not run).  data/validation-golden*
# are what the report wrote for it before it rendered from the typed result.


def _trial(falls: bool, k: float, *, nao: bool = False) -> TrialResult:
    return TrialResult(
        falls=falls,
        event="tip-toe" if falls else "none",
        event_time=0.001 * k if falls else None,
        return_time=None if falls else 0.5 + 0.1 * k,
        peak_torque=[1.25 * k, -0.5 * k],
        peak_knee=0.01 * k if nao else None,
        peak_foot_pitch=0.002 * k if nao else None,
    )


def tiny_validation(*, policies: bool = True) -> Validation:
    """The hand-made result (``policies`` False: the policy part not run, with its note)."""
    params = preset("nao")
    impulses = (-1.0, 0.5, 2.0)
    rows = []
    for i, strategy in enumerate(("combined", "ankle", "lqr+pd")):
        for j, imp in enumerate(impulses):
            k = 1 + i + j
            rows.append(
                GridRow(
                    strategy=strategy,
                    impulse=imp,
                    linear=_trial(imp > 1.5, k),
                    nonlinear=_trial(imp > 1.5 or (strategy == "ankle" and imp < 0), k),
                    twin=_trial(imp > 1.5, k + 0.5),
                    nao=_trial(imp > 1.5 and strategy != "lqr+pd", k + 0.25, nao=True),
                )
            )
    grid = tuple(rows)
    tables = {f"{p}_vs_{m}": confusion(grid, p, m) for p in PREDICTIONS for m in MODELS}
    tables["twin_vs_nao"] = confusion(grid, "twin", "nao")
    over = Overlay(
        push=1.5,
        max_angle_difference={
            "linear": [0.0125, 0.03],
            "twin": [0.004, 0.006],
            "nao": [0.04, 0.05],
            "nao_from_standing": [0.02, 0.021],
            "nao_locked_knee_from_standing": [0.015, 0.018],
            "nao_servo_minus_locked": [0.003, 0.0045],
        },
        return_time={"linear": 0.9, "nonlinear": 1.1, "twin": None, "nao": 1.4, "nao_locked_knee": 1.3},
        peak_torque={"linear": [3.0, 1.0], "nonlinear": [3.5, 1.2], "twin": [3.6, 1.1], "nao": [4.0, 1.5]},
        peak_q1={"linear": 0.05, "nonlinear": 0.06, "twin": 0.065, "nao": 0.07},
        linear_damping=[0.35, 0.2],
        final_q={"nonlinear": [0.0001, -0.0002], "twin": [0.001, 0.003]},
        peak_knee=0.0123,
        peak_knee_torque=1.75,
        fell={"linear": False, "nonlinear": False, "twin": False, "nao": False},
        nonlinear_event="none",
        cop_from=0.012,
        twin_cop_minus_zmp=0.0031,
        twin_cop_minus_toolkit_cop=0.0012,
        nao_cop_minus_zmp=0.0082,
        nao_cop_minus_toolkit_cop=0.0074,
        nao_cop_minus_toolkit_cop_from_standing=0.0021,
        runs=None,  # the report's text and JSON never read the runs
    )
    cases = tuple(
        PaperCase(
            preset=name,
            controller=ctrl,
            disturbance=dist,
            sampled_spectral_radius=0.98 + 0.001 * n,
            toolkit_event="diverged" if ctrl == "hip" else "none",
            toolkit_continuous_event="none",
            return_time_toolkit=None if ctrl == "hip" else 1.5 + 0.1 * n,
            return_time_toolkit_continuous=1.4 + 0.1 * n,
            return_time_twin=None if ctrl == "dlqr" else 1.52 + 0.1 * n,
            peak_torque_toolkit=[2.0 + n, 1.0],
            peak_torque_twin=[2.1 + n, 1.1],
            max_angle_difference=[1.5e-3 * (n + 1), 2.5e-4],
            twin_fell=ctrl == "hip",
        )
        for n, (name, ctrl, dist) in enumerate(
            (p, c, d)
            for p in ("paper-mid", "paper-golden")
            for c in ("hip", "lqr+pd", "dlqr")
            for d in ("lower", "upper")
        )
    )
    paper = PaperCases(
        rows=cases,
        duration=3.0,
        R=1.0,
        sampled_spectral_radius_R_1e_11={"paper-mid": 1.73, "paper-golden": 2.04},
        toolkit=None,
        twins=(),
    )
    coulomb = CoulombStudy(
        rows=tuple(
            CoulombRow(
                impulse=imp,
                twin_max_difference=0.001 * n,
                nao_max_difference=0.002 * n,
                twin_falls=[imp > 1.5, imp > 1.5],
                nao_falls=[imp > 1.5, False],
            )
            for n, imp in enumerate(impulses)
        ),
        representation=tuple(
            CoulombRepresentation(
                push=push, floor=floor, coulomb=mode, max_difference=[0.001 * n, 0.002 * n], final_q2=-0.001 * n
            )
            for n, (push, floor, mode) in enumerate(
                (p, f, m) for p in ("force", "impulse") for f in (False, True) for m in COULOMB_MODES
            )
        ),
        c=[0.03, 0.02],
        toolkit_max_difference=1.5e-5,
        toolkit_outcome_flips=0,
        twin_outcome_flips=1,
        nao_outcome_flips=2,
        twin_max_difference=0.0042,
        nao_max_difference=0.0068,
    )
    policy_rows = tuple(
        PolicyRow(
            strategy=s,
            impulse=imp,
            nonlinear=_trial(imp > 1.5, 2.0),
            twin=_trial(imp > 1.5, 2.5),
            nao=_trial(imp > 1.0, 3.0, nao=True),
        )
        for s in ("mpc", "capture-point")
        for imp in impulses
    )
    grid_p = PolicyGrid(
        rows=policy_rows,
        agreement={
            "mpc": {"twin": 1.0, "nao": 2 / 3},
            "capture-point": {"twin": 1.0, "nao": 2 / 3},
            "all": {"twin": 1.0, "nao": 2 / 3},
        },
        period=0.01,
    )
    return Validation(
        params=params,
        period=0.01,
        delay=0,
        duration=1.0,
        push_height=params.l1 + params.lc2,
        impulses=impulses,
        standing_offset={"combined": [0.0123, -0.0456], "ankle": [0.011, -0.04], "lqr+pd": [0.01, -0.03]},
        standing_cop={"combined": 0.0051, "ankle": 0.005, "lqr+pd": 0.0049},
        rows=grid,
        confusion=tables,
        overlay=over,
        paper_cases=paper,
        coulomb=coulomb,
        instant_response={
            "ankle": {"two_link": [12.5, -30.25], "nao_locked_knee": [12.0, -29.0], "nao_knee_servo": [8.0, -20.0]},
            "hip": {"two_link": [-30.25, 95.5], "nao_locked_knee": [-29.5, 93.0], "nao_knee_servo": [-21.0, 70.0]},
        },
        models_compiled=10,
        elapsed_s=12.5,
        policies=grid_p if policies else None,
        policies_note="" if policies else "the policies (mpc, capture-point) need the [mpc] extra (DAQP)",
    )

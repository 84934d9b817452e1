"""`biped-balance design`: JSON contents checkable against the library, one-line errors."""

import dataclasses
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.lqr import lqr
from biped_balance.model.linearize import linearize
from biped_balance.model.params import preset


def test_design_json(run_cli):
    code, out, err = run_cli(
        "design", "--preset", "paper-mid", "--model", "paper", "--actuation", "hip", "--r", "0.001", "--json"
    )
    assert code == 0 and err == ""
    data = json.loads(out)
    assert set(data) == {
        "params",
        "model",
        "actuation",
        "A",
        "B",
        "K",
        "closed_loop_poles",
        "spectral_radius",
        "spectral_abscissa",
        "controllable",
    }
    assert data["params"] == dataclasses.asdict(preset("paper-mid"))
    lin = linearize(preset("paper-mid"), model="paper")
    assert_allclose(data["A"], lin.A, rtol=1e-15)
    assert_allclose(data["B"], lin.B, rtol=1e-15)
    K = np.array(data["K"])
    # independent check: poles of A - BK from the printed numbers
    poles = np.linalg.eigvals(np.array(data["A"]) - np.array(data["B"]) @ K)
    listed = np.array([complex(re, im) for re, im in data["closed_loop_poles"]])
    assert_allclose(np.sort_complex(poles), np.sort_complex(listed), rtol=1e-9)
    assert data["spectral_abscissa"] == pytest.approx(poles.real.max(), rel=1e-9)
    assert data["spectral_radius"] == pytest.approx(np.abs(poles).max(), rel=1e-9)
    assert_allclose(K, lqr(lin, R=1e-3).K, rtol=1e-12)


def test_design_param_override_and_q(run_cli):
    code, out, _ = run_cli(
        "design", "--param", "m1=2.0", "--param", "lc2=0.1", "--q", "1,2,3,4", "--json", "--actuation", "ankle+hip"
    )
    data = json.loads(out)
    assert code == 0 and data["params"]["m1"] == 2.0 and data["params"]["lc2"] == 0.1
    assert data["actuation"] == "ankle+hip" and data["controllable"] is True


def test_actuation_both_is_still_accepted_as_the_former_name_of_ankle_hip(run_cli):
    # The CLI published --actuation both before the vocabulary was one ("ankle+hip", as the bound's modes).
    code, old, _ = run_cli("design", "--json", "--actuation", "both")
    assert code == 0
    _, new, _ = run_cli("design", "--json", "--actuation", "ankle+hip")
    assert old == new and json.loads(old)["actuation"] == "ankle+hip"
    code, _, err = run_cli("design", "--actuation", "knee")
    assert code == 2 and "ankle+hip" in err and len(err.strip().splitlines()) == 1


def test_design_text_output(run_cli):
    code, out, _ = run_cli("design")
    assert code == 0 and "spectral abscissa" in out


def test_default_design_is_the_combined_lqr_and_paper_is_one_flag_away(run_cli):
    nao = preset("nao")
    _, out, _ = run_cli("design", "--json")
    data = json.loads(out)
    assert data["actuation"] == "ankle+hip"
    assert_allclose(data["K"], lqr(linearize(nao, actuation="ankle+hip"), R=1.0).K, rtol=1e-12)
    _, out, _ = run_cli("design", "--paper", "--json")
    data = json.loads(out)
    assert data["actuation"] == "hip"
    assert_allclose(data["K"], lqr(linearize(nao, actuation="hip"), R=10e-12).K, rtol=1e-12)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["design", "--preset", "asimo"], "unknown preset"),
        (["design", "--param", "m1=-1"], "m1"),
        (["design", "--param", "lc1=0.5"], "lc1"),
        (["design", "--param", "J2=nan"], "J2"),
        (["design", "--param", "mass=1"], "unknown parameter"),
        (["design", "--param", "m1"], "KEY=VALUE"),
        (["design", "--param", "m1=heavy"], "not a number"),
        (["design", "--q", "1,2"], "--q"),
        (["design", "--q", "-1"], "--q"),
        (["design", "--r", "0"], "--r"),
        (["design", "--model", "exact"], "--model"),
        (["design", "--paper", "--param", "g=0"], "g must be >= 0.1 m/s²"),
        (["design", "--paper", "--r", "1"], "--paper"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(usage_error, argv, needle):
    usage_error(argv, needle)

"""The ``design`` report: its LQR against an independent Riccati solve, its JSON and its text."""

import json
import re

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from biped_balance.control.analysis import DesignError
from biped_balance.model.linearize import linearize
from biped_balance.model.params import preset
from biped_balance.reports import design

Q = (1.0, 2.0, 0.5, 0.25)


def _run(actuation="ankle+hip", model="physical", q=Q, r=0.1):
    return design.run(preset("nao"), model=model, actuation=actuation, Q=q, R=r)


@pytest.mark.parametrize("actuation", ["hip", "ankle", "ankle+hip"])
def test_gain_matches_an_independent_riccati_solve(actuation):
    report = _run(actuation)
    lin = linearize(preset("nao"), model="physical", actuation=actuation)
    assert_allclose(report.linear_model.A, lin.A, rtol=0, atol=0)
    assert_allclose(report.linear_model.B, lin.B, rtol=0, atol=0)
    act = {"ankle": [0], "hip": [1], "ankle+hip": [0, 1]}[actuation]
    B = lin.B[:, act]
    R = 0.1 * np.eye(len(act))
    P = scipy.linalg.solve_continuous_are(lin.A, B, np.diag(Q), R)
    K = report.design.K
    assert K.shape == (2, 4)
    assert_allclose(K[act], np.linalg.solve(R, B.T @ P), rtol=1e-6, atol=1e-8)
    unactuated = [j for j in (0, 1) if j not in act]
    assert_allclose(K[unactuated], 0.0, rtol=0, atol=0)
    # the poles are the eigenvalues of A - B K, and the scalars follow from them
    poles = np.sort_complex(np.linalg.eigvals(lin.A - lin.B @ K))
    assert_allclose(np.sort_complex(report.design.poles), poles, rtol=1e-8, atol=1e-8)
    assert_allclose(report.design.spectral_abscissa, poles.real.max(), rtol=1e-8)
    assert_allclose(report.design.spectral_radius, np.abs(poles).max(), rtol=1e-8)
    assert report.design.spectral_abscissa < 0
    assert report.design.controllable


def test_inputs_are_kept_and_a_common_weight_scale_leaves_the_gain():
    report = _run(q=Q, r=0.1)
    assert (report.model, report.actuation, report.Q, report.R) == ("physical", "ankle+hip", Q, 0.1)
    assert report.params == preset("nao")
    # J = int x'Qx + r u'u: scaling Q and r together scales J and leaves the optimal gain unchanged
    scaled = _run(q=tuple(7.0 * v for v in Q), r=0.7)
    assert_allclose(scaled.design.K, report.design.K, rtol=1e-7, atol=1e-9)
    # a heavier torque weight gives a smaller gain
    assert np.linalg.norm(_run(r=10.0).design.K) < np.linalg.norm(report.design.K)


def test_paper_and_physical_linearisations_differ_in_the_stiffness_only():
    phys, paper = _run(model="physical"), _run(model="paper")
    assert paper.model == "paper"
    assert_allclose(paper.linear_model.B, phys.linear_model.B, rtol=1e-12, atol=0)
    assert_allclose(paper.linear_model.A[:2], phys.linear_model.A[:2], rtol=0, atol=0)
    assert not np.allclose(paper.linear_model.A, phys.linear_model.A, rtol=1e-9, atol=0)


def test_as_dict_carries_the_design_and_serialises():
    report = _run()
    d = design.as_dict(report)
    assert set(d) == {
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
    assert d["params"] == preset("nao").as_dict()
    assert (d["model"], d["actuation"], d["controllable"]) == ("physical", "ankle+hip", True)
    assert_allclose(d["A"], report.linear_model.A, rtol=0, atol=0)
    assert_allclose(d["B"], report.linear_model.B, rtol=0, atol=0)
    assert_allclose(d["K"], report.design.K, rtol=0, atol=0)
    pairs = np.asarray(d["closed_loop_poles"])
    assert pairs.shape == (4, 2)
    assert_allclose(pairs[:, 0] + 1j * pairs[:, 1], report.design.poles, rtol=0, atol=0)
    # the pairs give the scalars back
    assert_allclose(d["spectral_abscissa"], pairs[:, 0].max(), rtol=1e-15)
    assert_allclose(d["spectral_radius"], np.hypot(pairs[:, 0], pairs[:, 1]).max(), rtol=1e-12)
    text = json.dumps({k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in d.items()})
    assert_allclose(json.loads(text)["K"], report.design.K, rtol=1e-15, atol=0)


def test_render_prints_the_settings_and_numbers_that_parse_back():
    report = _run(actuation="hip", q=(1.0, 2.0, 0.5, 0.25), r=0.1)
    text = design.render(report, label="my-robot")
    lines = text.split("\n")
    assert not text.endswith("\n")
    assert lines[0] == "preset my-robot, model physical, actuation hip, Q = diag(1,2,0.5,0.25), R = 0.1 I"
    assert lines[1] == "A ="
    assert lines.index("B =") == 6 and lines.index("K =") == 11  # 4 rows of A, 4 of B, then K's 2 rows
    poles_line = next(line for line in lines if line.startswith("closed-loop poles: "))
    printed = [complex(s.strip()) for s in poles_line.removeprefix("closed-loop poles: ").split(",")]
    assert_allclose(printed, report.design.poles, rtol=1e-5, atol=1e-9)
    m = re.search(r"spectral radius (\S+) rad/s, spectral abscissa (\S+) rad/s", text)
    assert m is not None
    assert_allclose(float(m[1]), report.design.spectral_radius, rtol=1e-5)
    assert_allclose(float(m[2]), report.design.spectral_abscissa, rtol=1e-5)
    m = re.search(r"damping ratios \[(.*)\], controllable (\w+)", text)
    assert m is not None and m[2] == "True"
    zeta = -report.design.poles.real / np.abs(report.design.poles)  # zeta = -Re z / |z|
    assert_allclose([float(v) for v in m[1].split(",")], zeta, rtol=0, atol=5e-5)
    # K's printed hip row is the gain to 6 digits
    k_row = [float(v) for v in lines[13].strip(" []").split()]
    assert_allclose(k_row, report.design.K[1], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "error", "field"),
    [
        ({"model": "exact"}, ValueError, "model"),
        ({"actuation": "knee"}, ValueError, "actuation"),
        ({"r": 0.0}, DesignError, "R"),
        ({"r": -1.0}, DesignError, "R"),
        ({"q": (1.0, -5.0, 1.0, 1.0)}, DesignError, "Q"),
    ],
)
def test_bad_input_is_refused_naming_the_field(kwargs, error, field):
    with pytest.raises(error, match=rf"\b{field}\b"):
        _run(**kwargs)

"""Controller designs and their files: exact JSON round trip, conventions, discrete gains."""

import dataclasses
import json
import math
import shutil
import subprocess

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

import biped_balance
from biped_balance.control.dlqr import dlqr
from biped_balance.control.law import ankle_pd
from biped_balance.control.lqr import PAPER_R, lqr
from biped_balance.control.redesign import discrete_controller_of
from biped_balance.control.strategies import GAIN_STRATEGIES, StrategySettings, strategy_controller
from biped_balance.io.c_header import c_header
from biped_balance.io.designs import (
    ControllerDesign,
    ExportError,
    design_for,
    design_to_dict,
    load_design,
    paper_design,
    save_design,
)
from biped_balance.model.linearize import linearize
from biped_balance.model.nao import NAO_TORQUE_LIMIT, NAO_VELOCITY_LIMIT
from biped_balance.model.params import preset

NAO = preset("nao")


def _same_design(a: ControllerDesign, b: ControllerDesign) -> None:
    assert (a.name, a.strategy, a.notes, a.params) == (b.name, b.strategy, b.notes, b.params)
    assert (a.Q, a.R, a.kp, a.kd) == (b.Q, b.R, b.kp, b.kd)
    ca, cb = a.controller, b.controller
    assert ca.name == cb.name and ca.ankle_bounds == cb.ankle_bounds
    for field in ("K", "u0", "torque_limit", "velocity_limit"):
        # bit for bit, infinities included
        assert np.array_equal(getattr(ca, field), getattr(cb, field)), field
        assert getattr(ca, field).tobytes() == getattr(cb, field).tobytes(), field


@pytest.mark.parametrize("strategy", GAIN_STRATEGIES)
@pytest.mark.parametrize("period", [None, 0.01])
def test_json_round_trip_is_exact(tmp_path, strategy, period):
    design = design_for(strategy, NAO, name=f"test-{strategy}")
    path = save_design(design, tmp_path / "d.json", period=period)
    back = load_design(path)
    _same_design(design, back)
    # saving the loaded design writes the same bytes
    assert save_design(back, tmp_path / "again.json", period=period).read_bytes() == path.read_bytes()


def test_round_trip_of_awkward_values(tmp_path):
    # no limits at all (inf -> null -> inf), a set-point off pi/2, odd floats, a non-preset model
    params = dataclasses.replace(NAO, m1=1.0 / 3.0, lc2=0.1 + 1e-17, c1=0.0)
    ctrl = ankle_pd(7.0 / 3.0, math.pi, setpoint=1.57)
    design = ControllerDesign(name="odd", params=params, strategy="pd", controller=ctrl, kp=7.0 / 3.0, kd=math.pi)
    assert not ctrl.saturates
    back = load_design(save_design(design, tmp_path / "odd.json"))
    _same_design(design, back)
    doc = json.loads((tmp_path / "odd.json").read_text())
    assert doc["controller"]["torque_limit"] == [None, None] and doc["controller"]["ankle_bounds"] is None
    assert doc["pd"]["setpoint_theta1"] == pytest.approx(1.57, abs=1e-15)
    assert back.setpoint == pytest.approx(1.57, abs=1e-15)


def test_armature_is_exported_and_older_files_read_as_none(tmp_path):
    robot = dataclasses.replace(NAO, Ja1=0.02, Ja2=0.01)
    design = design_for("combined", robot, name="rotors")
    path = save_design(design, tmp_path / "rotors.json", period=0.01)
    doc = json.loads(path.read_text())
    assert (doc["params"]["Ja1"], doc["params"]["Ja2"]) == (0.02, 0.01)
    _same_design(design, load_design(path))
    # the gains see the rotors: the design file's poles are those of the model with them
    lin = linearize(robot, model="physical", actuation="ankle+hip")
    poles = np.sort_complex(np.linalg.eigvals(lin.A - lin.B_torque @ design.controller.K))
    assert_allclose([complex(*z) for z in doc["controller"]["closed_loop_poles"]], poles, rtol=1e-12)
    # a file written before the armature existed has no Ja: it is the model without rotors
    old = json.loads(save_design(design_for("hip", NAO, name="old"), tmp_path / "old.json").read_text())
    del old["params"]["Ja1"], old["params"]["Ja2"]
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert load_design(tmp_path / "old.json").params == NAO


def test_design_for_matches_the_strategy_controllers():
    s = StrategySettings(Q=(2.0, 1.0, 0.5, 0.1), R=0.3, kp=15.0, kd=1.5)
    for strategy in GAIN_STRATEGIES:
        d = design_for(strategy, NAO, s, name="x")
        ref = (
            ankle_pd(15.0, 1.5, torque_limit=s.torque_limit, velocity_limit=s.velocity_limit)
            if strategy == "pd"
            else strategy_controller(strategy, NAO, s)
        )
        assert np.array_equal(d.controller.K, ref.K) and np.array_equal(d.controller.u0, ref.u0)
        assert d.controller.ankle_bounds == ref.ankle_bounds
        assert_allclose(d.controller.torque_limit, s.torque_limit, rtol=0)
        assert d.Q == (None if strategy == "pd" else s.Q) and d.R == (None if strategy == "pd" else 0.3)
        assert (d.kp, d.kd) == ((15.0, 1.5) if strategy in ("pd", "lqr+pd") else (None, None))


def test_paper_design_is_section_5():
    d = paper_design(NAO)
    assert d.name == "paper" and d.strategy == "lqr+pd" and d.Q == (1.0, 1.0, 1.0, 1.0) and d.R == 1e-11
    hip = lqr(linearize(NAO, model="physical", actuation="hip"), Q=np.eye(4), R=PAPER_R)
    assert_allclose(d.controller.K[1], hip.K[1], rtol=1e-12)
    assert_allclose(d.controller.K[0], [20.0, 0.0, 2.0, 0.0], rtol=0)  # tau1 = kp (pi/2 - theta1) - kd dtheta1
    assert d.controller.u0.tolist() == [0.0, 0.0] and d.setpoint == math.pi / 2
    assert_allclose(d.controller.torque_limit, biped_balance.NAO_TORQUE_LIMIT, rtol=0)
    assert_allclose(d.controller.velocity_limit, NAO_VELOCITY_LIMIT, rtol=0)


def test_file_documents_conventions_version_and_poles(tmp_path):
    design = design_for("combined", NAO, name="c")
    save_design(design, tmp_path / "c.json", period=0.01)
    doc = json.loads((tmp_path / "c.json").read_text())
    assert doc["format_version"] == 1 and doc["toolkit"]["version"] == biped_balance.__version__
    conv = doc["conventions"]
    assert conv["state"] == ["q1", "q2", "dq1", "dq2"] and conv["state_units"] == ["rad", "rad", "rad/s", "rad/s"]
    assert "positive forward" in conv["state_meaning"]["q1"] and "pi/2 + q1" in conv["pd_setpoint"]
    assert "-K x + u0" in conv["law"] and "velocity_limit" in conv["law"]
    # the listed poles are those of the LQR design (independent: eig of A - B K of python's design)
    lqr_design = lqr(linearize(NAO, actuation="ankle+hip"), Q=np.eye(4), R=1.0)
    listed = np.array([complex(*p) for p in doc["controller"]["closed_loop_poles"]])
    assert_allclose(np.sort_complex(listed), np.sort_complex(lqr_design.poles), rtol=1e-9)
    disc = doc["discrete"]
    z = np.array([complex(*p) for p in disc["closed_loop_poles"]])
    d_ref = dlqr(linearize(NAO, actuation="ankle+hip"), 0.01, Q=np.eye(4), R=1.0)
    assert_allclose(np.sort_complex(z), np.sort_complex(d_ref.poles), rtol=1e-9, atol=1e-12)
    assert disc["period"] == 0.01 and disc["spectral_radius"] < 1
    assert doc["controller"]["spectral_abscissa"] == pytest.approx(lqr_design.spectral_abscissa, rel=1e-9)
    # the continuous gain sampled at the period, from the block-exponential ZOH (independent of zoh())
    lin = linearize(NAO, actuation="ankle+hip")
    big = np.zeros((6, 6))
    big[:4, :4], big[:4, 4:] = lin.A * 0.01, lin.B_torque * 0.01
    E = scipy.linalg.expm(big)
    rho = np.abs(np.linalg.eigvals(E[:4, :4] - E[:4, 4:] @ design.controller.K)).max()
    assert disc["continuous_K_sampled_spectral_radius"] == pytest.approx(rho, rel=1e-9)
    assert_allclose(disc["K"], d_ref.K, rtol=1e-12)
    assert design_to_dict(design)["discrete"] is None


def test_design_validation():
    ctrl = ankle_pd(1.0, 0.1)
    with pytest.raises(ExportError, match="strategy"):
        ControllerDesign(name="x", params=NAO, strategy="nope", controller=ctrl)
    with pytest.raises(ExportError, match="name"):
        ControllerDesign(name="", params=NAO, strategy="pd", controller=ctrl, kp=1.0, kd=0.1)
    with pytest.raises(ExportError, match="give its Q and R"):
        ControllerDesign(name="x", params=NAO, strategy="hip", controller=ctrl)
    with pytest.raises(ExportError, match="R must be > 0"):
        ControllerDesign(name="x", params=NAO, strategy="hip", controller=ctrl, Q=(1, 1, 1, 1), R=0.0)
    with pytest.raises(ExportError, match="Q must be"):
        ControllerDesign(name="x", params=NAO, strategy="hip", controller=ctrl, Q=(1, 1, 1, -1), R=1.0)
    with pytest.raises(ExportError, match="kp and kd"):
        ControllerDesign(name="x", params=NAO, strategy="pd", controller=ctrl)


def test_malformed_files_are_one_clear_error(tmp_path):
    good = json.loads(json.dumps(design_to_dict(design_for("hip", NAO, name="x")), default=str))
    good["controller"]["torque_limit"] = list(NAO_TORQUE_LIMIT)
    cases = {
        "not JSON": ("{", "not JSON"),
        "missing": (None, "cannot read"),
        "format": ({**good, "format": "other"}, "not a design file"),
        "version": ({**good, "format_version": 99}, "format_version"),
        "K shape": ({**good, "controller": {**good["controller"], "K": [[1, 2]]}}, r"controller\.K"),
        "params": ({**good, "params": {**good["params"], "m1": -1.0}}, "m1 \\(leg mass\\) must be within"),
        "extra param": ({**good, "params": {**good["params"], "zz": 1.0}}, "exactly the fields"),
        "no weights": ({k: v for k, v in good.items() if k != "weights"}, "missing field 'weights'"),
        "strategy": ({**good, "strategy": "walk"}, "strategy must be one of"),
    }
    for label, (content, match) in cases.items():
        path = tmp_path / f"{label}.json"
        if isinstance(content, str):
            path.write_text(content)
        elif content is not None:
            path.write_text(json.dumps(content))
        with pytest.raises(ExportError, match=match):
            load_design(path)


# --- C99 header ---

GCC = shutil.which("gcc")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]

DRIVER = r"""
#include <stdio.h>
#include "controller.h"

int main(void)
{
    int n, k;
    if (scanf("%d", &n) != 1) return 1;
    for (k = 0; k < n; ++k) {
        double x[4], u[2] = {0.0, 0.0}, ud[2] = {0.0, 0.0}, pd = 0.0;
        if (scanf("%lf %lf %lf %lf", &x[0], &x[1], &x[2], &x[3]) != 4) return 1;
        bb_torque(x, u);
        bb_torque_discrete(x, ud);
#ifdef BB_HAS_ANKLE_PD
        pd = bb_ankle_pd(1.5707963267948966 + x[0], x[2]);
#endif
        printf("%.17g %.17g %.17g %.17g %.17g\n", u[0], u[1], ud[0], ud[1], pd);
    }
    return 0;
}
"""


def _sample_states(design: ControllerDesign, n: int = 200) -> np.ndarray:
    rng = np.random.default_rng(7)
    vlim = design.controller.velocity_limit
    x = np.empty((n, 4))
    x[:, :2] = rng.uniform(-0.3, 0.3, (n, 2))
    x[:, 2:] = rng.uniform(-10.0, 10.0, (n, 2))  # beyond NAO's 6.4 rad/s
    x[:40] *= 10.0 ** rng.uniform(-9, -2, (40, 1))  # small: unsaturated even with the paper's |K| ~ 1e7
    x[40:60, 2:] = np.where(rng.random((20, 2)) < 0.5, -1.0, 1.0) * vlim  # exactly at the velocity limit
    x[60] = 0.0
    # states where a joint at or past its velocity limit would be sped up (the rule zeroes it)
    wide = np.hstack([rng.uniform(-1.5, 1.5, (20000, 2)), rng.uniform(-10.0, 10.0, (20000, 2))])
    u = design.controller.u0 - wide @ design.controller.K.T
    fires = np.any((np.abs(wide[:, 2:]) >= vlim) & (u * wide[:, 2:] > 0), axis=1)
    x[61:81] = wide[fires][:20]
    return x


@pytest.mark.skipif(GCC is None, reason="no C compiler (gcc) on PATH: the C export cannot be compiled here")
@pytest.mark.parametrize("which", [*GAIN_STRATEGIES, "paper"])
def test_c_header_compiles_and_matches_the_python_controller(tmp_path, which):
    design = paper_design(NAO) if which == "paper" else design_for(which, NAO, name=which)
    period = 0.01
    header = c_header(design, period=period)
    header.encode("ascii")  # plain ASCII
    (tmp_path / "controller.h").write_text(header)
    # the header alone, included and unused, compiles warning-free
    (tmp_path / "empty.c").write_text('#include "controller.h"\nint main(void) { return 0; }\n')
    subprocess.run([GCC, *C_FLAGS, "empty.c", "-o", "empty", "-lm"], cwd=tmp_path, check=True, capture_output=True)
    (tmp_path / "driver.c").write_text(DRIVER)
    build = subprocess.run(
        [GCC, *C_FLAGS, "driver.c", "-o", "driver", "-lm"], cwd=tmp_path, capture_output=True, text=True
    )
    assert build.returncode == 0, build.stderr
    x = _sample_states(design)
    stdin = f"{len(x)}\n" + "\n".join(" ".join(repr(float(v)) for v in row) for row in x) + "\n"
    run = subprocess.run([str(tmp_path / "driver")], input=stdin, capture_output=True, text=True, check=True)
    out = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    assert out.shape == (len(x), 5)

    for cols, ctrl in ((slice(0, 2), design.controller), (slice(2, 4), discrete_controller_of(design, period))):
        ref = ctrl.torque(x)
        # a 4-term dot product rounds to a few ulp of its largest term: 1e-12 N·m for these gains
        # (|K x| <~ 1e3 N·m), scaled for the paper's cheap-control gains (|K x| up to ~1e7 N·m)
        scale = np.abs(x) @ np.abs(ctrl.K).T + np.abs(ctrl.u0)
        assert np.all(np.abs(out[:, cols] - ref) <= 1e-12 + 1e-15 * scale)
        # the saturation, ankle bounds and velocity rule were all exercised
        at_limit = np.abs(ref) == ctrl.torque_limit
        if ctrl.ankle_bounds is not None:
            at_limit[:, 0] |= np.isin(ref[:, 0], ctrl.ankle_bounds)
        assert np.any(at_limit) and np.any(~at_limit & (ref != 0))
        assert np.any((np.abs(x[:, 2:]) >= ctrl.velocity_limit) & (ref == 0) & (ctrl.u0 - x @ ctrl.K.T != 0))
        if ctrl.ankle_bounds is not None:
            assert np.any(np.isin(ref[:, 0], ctrl.ankle_bounds))
    if design.kp is not None:
        theta1 = math.pi / 2 + x[:, 0]
        pd = design.kp * (design.setpoint - theta1) - design.kd * x[:, 2]
        assert_allclose(out[:, 4], pd, rtol=1e-12, atol=1e-12)
        # ... which is the unsaturated ankle row of the controller
        assert_allclose(out[:, 4], design.controller.u0[0] - x @ design.controller.K[0], rtol=1e-12, atol=1e-12)


def test_c_header_without_period_has_no_discrete_law():
    header = c_header(design_for("hip", NAO, name="h"))
    assert "bb_torque(" in header and "bb_torque_discrete" not in header and "bb_ankle_pd" not in header
    assert "static const double BB_ANKLE_MIN = -INFINITY;" in header
    assert header.count("#ifndef BB_CONTROLLER_H") == 1 and header.rstrip().endswith("#endif /* BB_CONTROLLER_H */")


# --- YAML ---


@pytest.mark.parametrize("which", ["paper", "ankle", "pd"])
def test_yaml_is_the_json_document(which):
    import yaml

    from biped_balance.io.designs import design_json, design_yaml

    design = paper_design(NAO) if which == "paper" else design_for(which, NAO, name=which)
    text = design_yaml(design, period=0.01)
    loaded = yaml.safe_load(text)
    # the same values bit for bit (floats, nulls for no limit, nested lists)
    assert loaded == json.loads(design_json(design, period=0.01))
    assert loaded["conventions"]["state"] == ["q1", "q2", "dq1", "dq2"]
    assert load_design_from_yaml(text).controller.K.tobytes() == design.controller.K.tobytes()


def load_design_from_yaml(text):
    import yaml

    from biped_balance.io.designs import design_from_dict

    return design_from_dict(yaml.safe_load(text))


def test_export_text_formats():
    from biped_balance.io.designs import EXPORT_FORMATS, export_text

    design = design_for("combined", NAO, name="c")
    assert json.loads(export_text(design, fmt="json"))["name"] == "c"
    assert export_text(design, fmt="c").startswith("/* Controller c ")
    assert "format_version: 1" in export_text(design, fmt="yaml")
    assert EXPORT_FORMATS == ("json", "c", "yaml")
    with pytest.raises(ExportError, match="format must be one of json, c, yaml"):
        export_text(design, fmt="toml")


def test_file_says_which_designs_are_stable():
    # ankle PD alone leaves the hip passive: unstable; the paper's K ~ 1e7 cannot be sampled at 10 ms
    pd = design_to_dict(design_for("pd", NAO, name="pd"), period=0.01)
    assert pd["controller"]["spectral_abscissa"] > 0 and pd["discrete"]["spectral_radius"] > 1
    paper = design_to_dict(paper_design(NAO), period=0.01)
    assert paper["controller"]["spectral_abscissa"] < 0 and paper["discrete"]["spectral_radius"] < 1
    assert paper["discrete"]["continuous_K_sampled_spectral_radius"] > 1e3

"""The C99 header: constants written so that C reads back the same doubles, comments, the law in C."""

import dataclasses
import math
import re
import shutil
import subprocess

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control.law import Controller
from biped_balance.control.redesign import discrete_gain
from biped_balance.io.c_header import c_header
from biped_balance.io.designs import ControllerDesign, ExportError, design_for
from biped_balance.model.params import preset

NAO = preset("nao")
CC = shutil.which("cc")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

KP, KD, SETPOINT = 10.0, 1.0, 1.6
U0_ANKLE = KP * (SETPOINT - math.pi / 2)  # 0.2920367320510342 N*m


def _hand_design(**changes) -> ControllerDesign:
    """A PD design built by hand: ankle torque limit 4 N*m inside bounds (-5, 3.5), hip speed limit 1.5 rad/s."""
    ctrl = Controller(
        K=np.array([[KP, 0.0, KD, 0.0], [3.0, 20.0, 0.2, 2.0]]),
        u0=np.array([U0_ANKLE, -0.25]),
        torque_limit=np.array([4.0, np.inf]),
        velocity_limit=np.array([np.inf, 1.5]),
        ankle_bounds=(-5.0, 3.5),
        name="pd",
    )
    fields = dict(name="hand", params=NAO, strategy="pd", controller=ctrl, kp=KP, kd=KD)
    fields.update(changes)
    return ControllerDesign(**fields)


def _double(header: str, name: str) -> float:
    m = re.search(rf"static const double {name} = ([^;]+);", header)
    assert m is not None, name
    return float(m.group(1).replace("INFINITY", "inf"))


def _array(header: str, name: str) -> np.ndarray:
    m = re.search(rf"static const double {re.escape(name)}(?:\[\d\])+ = (\{{.*?\}});\n", header)
    assert m is not None, name
    text = m.group(1).replace("INFINITY", "inf").replace("{", "[").replace("}", "]")
    rows = re.findall(r"\[([^\[\]]*)\]", text)
    return np.array([[float(v) for v in row.split(",")] for row in rows]).squeeze()


def test_constants_read_back_bit_for_bit():
    design = design_for("combined", NAO, name="combined")
    period = 0.01
    header = c_header(design, period=period)
    c = design.controller
    # repr is the shortest round-tripping string: float() of the text is the same double
    assert _array(header, "BB_K").tobytes() == c.K.tobytes()
    assert _array(header, "BB_U0").tobytes() == c.u0.tobytes()
    assert _array(header, "BB_TORQUE_LIMIT").tobytes() == c.torque_limit.tobytes()
    assert _array(header, "BB_VELOCITY_LIMIT").tobytes() == c.velocity_limit.tobytes()
    assert _array(header, "BB_K_DISCRETE").tobytes() == discrete_gain(design, period).tobytes()
    assert float(re.search(r"#define BB_PERIOD (\S+)", header).group(1)) == period
    assert c.ankle_bounds is None  # the default settings: no CoP bounds, written as +-INFINITY
    lo, hi = -math.inf, math.inf
    assert (_double(header, "BB_ANKLE_MIN"), _double(header, "BB_ANKLE_MAX")) == (lo, hi)
    # the discrete gain is another number than the continuous one, close to it at a short period
    K_d = _array(header, "BB_K_DISCRETE")
    assert not np.array_equal(K_d, c.K)
    assert_allclose(K_d, c.K, rtol=0.2, atol=1e-9)


def test_awkward_doubles_and_infinities_are_written_exactly():
    awkward = np.array([[KP, 0.0, KD, 0.0], [1.0 / 3.0, 1e-300, 5e-324, -0.0]])
    ctrl = dataclasses.replace(_hand_design().controller, K=awkward, ankle_bounds=None)
    header = c_header(_hand_design(controller=ctrl))
    K = _array(header, "BB_K")
    assert K.tobytes() == awkward.tobytes()  # -0.0 and the subnormal included
    assert "{INFINITY, 1.5}" in header and "{4.0, INFINITY}" in header
    assert "static const double BB_ANKLE_MIN = -INFINITY;" in header
    assert "static const double BB_ANKLE_MAX = INFINITY;" in header
    assert _double(header, "BB_ANKLE_MIN") == -math.inf


def test_comment_terminator_and_non_ascii_in_name_and_notes_are_defused():
    header = c_header(_hand_design(name="evil */ int x;", notes="θ1 in rad */ #error boom"))
    header.encode("ascii")  # no UnicodeEncodeError
    head = header[: header.index("#ifndef BB_CONTROLLER_H")]
    # one comment, closed once, at its end: nothing of the name or notes leaks out as code
    assert head.count("/*") == 1 and head.count("*/") == 1 and head.rstrip().endswith("*/")
    assert "evil * / int x;" in head and "?1 in rad * / #error boom" in head
    assert "·" not in header and "N*m" in header  # the law's middle dots become '*'
    assert header.count("#ifndef BB_CONTROLLER_H") == 1 and header.endswith("#endif /* BB_CONTROLLER_H */\n")


def test_ankle_pd_block_only_with_a_pd():
    header = c_header(_hand_design())
    assert "#define BB_HAS_ANKLE_PD 1" in header
    assert _double(header, "BB_KP") == KP and _double(header, "BB_KD") == KD
    assert_allclose(_double(header, "BB_PD_SETPOINT"), SETPOINT, rtol=0, atol=1e-15)
    assert _double(header, "BB_PD_SETPOINT") == _hand_design().setpoint
    lqr = c_header(design_for("hip", NAO, name="hip"), period=0.02)
    assert "BB_HAS_ANKLE_PD" not in lqr and "bb_ankle_pd" not in lqr and "bb_torque_discrete" in lqr


def test_pd_discrete_gain_is_the_continuous_one():
    header = c_header(_hand_design(), period=0.005)
    assert _array(header, "BB_K_DISCRETE").tobytes() == _array(header, "BB_K").tobytes()


@pytest.mark.parametrize("period", [0.0, -0.01, math.nan, math.inf])
def test_bad_period_is_refused_as_export_error(period):
    with pytest.raises(ExportError, match="period must be finite and > 0 s"):
        c_header(_hand_design(), period=period)


def test_gain_that_is_not_its_own_lqr_has_no_discrete_header():
    design = design_for("hip", NAO, name="hip")
    doubled = dataclasses.replace(design.controller, K=2.0 * design.controller.K)
    bad = dataclasses.replace(design, name="doubled", controller=doubled)
    with pytest.raises(ExportError, match=r"design 'doubled': its K is not the LQR"):
        c_header(bad, period=0.01)
    c_header(bad)  # without a period there is nothing to redesign: fine


# (state, expected [u1, u2]) worked by hand for _hand_design: u = u0 - K x, then the limits
U1_0 = U0_ANKLE
CASES = [
    ([0.0, 0.0, 0.0, 0.0], [U1_0, -0.25]),  # u0 alone
    ([0.1, 0.0, 0.0, 0.0], [U1_0 - 1.0, -0.25 - 0.3]),  # linear
    ([1.0, 0.0, 0.0, 0.0], [-4.0, -3.25]),  # ankle at its torque limit (inside the bound -5)
    ([-1.0, 0.0, 0.0, 0.0], [3.5, 2.75]),  # ankle at its upper bound 3.5 (inside the limit 4)
    ([0.0, -10.0, 0.0, 0.0], [U1_0, 199.75]),  # hip: no torque limit
    ([0.0, 0.0, 100.0, 0.0], [-4.0, -20.25]),  # ankle: no velocity limit
    ([0.0, 0.0, 0.0, 2.0], [U1_0, -4.25]),  # hip past its speed limit, torque slows it: kept
    ([0.0, -1.0, 0.0, 2.0], [U1_0, 0.0]),  # ... torque would speed it up: zeroed
    ([0.0, -0.5, 0.0, 1.5], [U1_0, 0.0]),  # at the limit exactly (>=): zeroed
    ([0.0, 0.5, 0.0, -1.4], [U1_0, -7.45]),  # below the limit (speeding it up): kept
]

DRIVER = r"""
#include <stdio.h>
#include "controller.h"

static const double STATES[][4] = {%s};

int main(void)
{
    unsigned k;
    for (k = 0; k < sizeof STATES / sizeof STATES[0]; ++k) {
        double u[2] = {0.0, 0.0};
        bb_torque(STATES[k], u);
        printf("%%.17g %%.17g %%.17g\n", u[0], u[1], bb_ankle_pd(1.5707963267948966 + STATES[k][0], STATES[k][2]));
    }
    return 0;
}
"""


def test_hand_cases_follow_the_python_law():
    # the closed forms above are the Python law's too (the C check below relies on them)
    ctrl = _hand_design().controller
    x = np.array([c[0] for c in CASES])
    assert_allclose(ctrl.torque(x), [c[1] for c in CASES], rtol=1e-14, atol=1e-13)


@pytest.mark.skipif(CC is None, reason="no C compiler (cc) on PATH: the header cannot be compiled here")
def test_c_law_matches_the_python_law(tmp_path):
    design = _hand_design(notes="hand */ design")
    (tmp_path / "controller.h").write_text(c_header(design))
    states = ", ".join("{" + ", ".join(repr(float(v)) for v in c[0]) + "}" for c in CASES)
    (tmp_path / "driver.c").write_text(DRIVER % states)
    build = subprocess.run(
        [CC, *C_FLAGS, "driver.c", "-o", "driver", "-lm"], cwd=tmp_path, capture_output=True, text=True
    )
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(tmp_path / "driver")], capture_output=True, text=True, check=True, timeout=10)
    out = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    assert out.shape == (len(CASES), 3)
    x = np.array([c[0] for c in CASES])
    # C and Python: the same operations on the same doubles
    assert_allclose(out[:, :2], design.controller.torque(x), rtol=1e-15, atol=1e-15)
    assert_allclose(out[:, :2], [c[1] for c in CASES], rtol=1e-14, atol=1e-13)
    # bb_ankle_pd is the unsaturated ankle row: kp (setpoint - theta1) - kd dtheta1
    assert_allclose(out[:, 2], KP * (SETPOINT - (math.pi / 2 + x[:, 0])) - KD * x[:, 2], rtol=1e-14, atol=1e-13)
    assert_allclose(out[:, 2], U0_ANKLE - x @ design.controller.K[0], rtol=1e-14, atol=1e-13)

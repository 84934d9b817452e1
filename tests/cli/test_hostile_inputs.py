"""Hostile numbers and files on the command line: one line naming the value, exit 2, nothing written.

Each case fails before anything is computed (fast), so the suite runs them all.  ``{in}`` in an
argument is the folder of the hostile input files (:func:`inputs`); the command runs in an empty
folder that must stay empty.
"""

from __future__ import annotations

import json
import math
import re
from importlib import resources
from pathlib import Path

import pytest

from biped_balance.studies.bound.records import shipped_records

PARAMS = [
    (["design", "--param", "l1=1e308"], "l1 (leg length) must be within [0.001, 100] m (got 1e+308)"),
    (["design", "--param", "m1=1e300"], "m1 (leg mass) must be within [0.001, 10000] kg (got 1e+300)"),
    (["design", "--param", "m2=1e-300"], "m2 (trunk mass) must be within [0.001, 10000] kg (got 1e-300)"),
    (["design", "--param", "J1=1e308"], "J1 (leg inertia about its CoM) must be within [0, 1e+07] kg·m²"),
    (["design", "--param", "alpha=0"], "alpha (tanh sharpness) must be within (0, 1e+06] s/rad"),
    (["strategies", "--param", "g=0"], "--param g=0: g must be >= 0.1 m/s²"),
    (["strategies", "--reactive", "--param", "m1=1.4"], "NAO's MuJoCo model as it is: it takes no --param"),
    (["simulate", "--param", "g=1e-300"], "--param g=1e-300: g must be >= 0.1 m/s²"),
    (["basin", "--param", "v1=1e308"], "v1 (ankle viscous friction) must be within [0, 1e+06] N·m·s/rad"),
]
"""(argv, a piece of the one error line: the field or option, what is allowed, the value)."""

STEPS = [
    (["strategies", "--dt", "1e-300"], "duration / dt = 4 s / 1e-300 s = 4e+300 RK4 steps per trial; at most 100000"),
    (["strategies", "--duration", "1e308"], "= inf RK4 steps per trial; at most 100000"),
    (["basin", "--duration", "1e308"], "= inf RK4 steps per trial"),
    (["bound", "--horizon", "2000"], "horizon / dt = 2000 s / 0.01 s = 2e+05 holds of 2 substeps; at most 1000 holds"),
    (["bound", "--dt", "1e-300"], "horizon / dt = 2 s / 1e-300 s"),
    (["bound", "--horizon", "10", "--substeps", "50"], "10000 RK4 steps (holds x substeps)"),
    (["simulate", "--duration", "1e308"], "--duration asks for inf samples"),
    (["simulate", "--dt", "1e-300"], "--duration asks for 3e+300 samples"),
    (["simulate", "--period", "1e308"], "argument --period: must be within 0.0001 … 1 s (got 1e308)"),
    (["animate", "--period", "1e-300"], "argument --period: must be within 0.0001 … 1 s (got 1e-300)"),
    (["tune", "--period", "1e308"], "argument --period: must be within 0.0001 … 1 s"),
    (["robustness", "--period", "1e308"], "argument --period: must be within 0.0001 … 1 s"),
    (["validate", "--period", "inf"], "argument --period: must be finite"),
    (["export", "--period", "1e308", "--out", "-"], "--period must be within 0.0001 … 1 s or 'none' (got '1e308')"),
    (["export", "--kp", "1e308", "--out", "-"], "argument --kp: must be within [-1e+06, 1e+06] (got 1e308)"),
    (["export", "--kd=-1e300", "--out", "-"], "argument --kd: must be within [-1e+06, 1e+06]"),
    (["simulate", "--controller", "pd", "--kp", "1e308"], "argument --kp: must be within [-1e+06, 1e+06]"),
]
"""Durations, steps and periods: the count duration / dt is checked finite and capped before any ``round``."""


FILES = [
    (["strategies", "--bound", "{in}/unitree-h1-bound.json"], "computed for another setup: params.m1 is 11.746 there"),
    (["strategies", "--bound", "{in}/nao-bound.json", "--param", "m1=1.4"], "params.m1 is 1.3822 there, 1.4 here"),
    (["strategies", "--bound", "{in}/nao-bound.json", "--mu", "0.5"], "its failure criteria (foot, stance, friction"),
    (["strategies", "--bound", "{in}/bound-nan.json"], "records[0].impulse must be a finite number >= 0 N·s (got nan)"),
    (["strategies", "--bound", "{in}/bound-negative.json"], "records[0].impulse must be a finite number >= 0"),
    (["strategies", "--bound", "{in}/bound-inf.json"], "impulse must be a finite number >= 0 N·s (got inf)"),
    (["strategies", "--bound", "{in}/bound-text.json"], "impulse must be a finite number >= 0 N·s (got 'big')"),
    (["strategies", "--bound", "{in}/int-records.json"], "records[0] must be an object (got int)"),
    (["strategies", "--bound", "{in}/null-records.json"], "records[0] must be an object (got NoneType)"),
    (["strategies", "--bound", "{in}/deep.json"], "is nested too deeply to be a bound file"),
    (["strategies", "--bound", "{in}/binary.json"], "is not text (not UTF-8): not a JSON file"),
    (["strategies", "--bound", "{in}/empty.json"], "is not JSON"),
    (["export", "--design", "{in}/binary.json", "--out", "-"], "--design: design file"),
    (["export", "--design", "{in}/deep.json", "--out", "-"], "is nested too deeply to be a design file"),
    (["export", "--design", "{in}/nao-bound.json", "--out", "-"], "not a design file"),
    (["robustness", "--design", "{in}/binary.json"], "is not text (not UTF-8)"),
    (["design", "--robot", "{in}/heavy.toml"], "m1 (leg mass) must be within [0.001, 10000] kg (got 1e+300)"),
    (["design", "--robot", "{in}/light.toml"], "m1 (leg mass) must be within [0.001, 10000] kg (got 1e-300)"),
    (["design", "--robot", "{in}/deep.toml"], "is nested too deeply to be a robot file"),
    (["sweep", "{in}/deep.toml"], "nested too deeply to be a spec"),
    (["sweep", "{in}/heavy-spec.toml"], "model.m1 must be within [0.001, 10000] kg (got 1e+308)"),
]
"""Malformed, binary, deeply nested and other robots' files."""

LIMITS = [
    (["strategies", "--max-impulse", "1e308"], "--max-impulse must be <= 15.09 N·s = max(10, 2 m sqrt(g h))"),
    (["strategies", "--mu", "1e308"], "argument --mu: must be within (0, 10] (got 1e308)"),
    (["basin", "--mu", "0"], "argument --mu: must be within (0, 10] (got 0)"),
    (["simulate", "--mu", "nan"], "argument --mu: must be finite (got nan)"),
    (["bound", "--stance", "step", "--step-length", "1e308"], "argument --step-length: must be within (0, 5] m"),
    (["stepping", "--step-length", "1e308"], "--step-length must be <= 2 l1 = 0.4058 m, NAO's legs spread flat"),
    (["stepping", "--step-time", "1e-300"], "--step-time must be within [0.01, 10] s (got 1e-300)"),
    (["stepping", "--step-time", "1e308"], "--step-time must be within [0.01, 10] s (got 1e+308)"),
    (["stepping", "--heights", "100000"], "argument --heights: must satisfy 2 <= value < 41 (got 100000)"),
    (["bound", "--heights", ",".join(["0.1"] * 20_000)], "--heights asks for 2e+04 heights; the cap is 20 heights"),
]
"""Physical limits and size caps of the search and grid options."""

CONTROL = [
    (
        ["simulate", "--torque-limit", "1e308"],
        "--torque-limit must be 'nao', or one or two numbers within [0.001, 100000] N·m",
    ),
    (
        ["export", "--velocity-limit", "1e-300", "--out", "-"],
        "--velocity-limit must be 'nao', or one or two numbers within [0.01, 1000] rad/s",
    ),
    (["bound", "--torque-limit", "1e308"], "--torque-limit must be 'nao', or one or two numbers within"),
    (["design", "--q", "1e308"], "--q entries must be within [0, 1e+10] (got '1e308')"),
    (["strategies", "--r", "1e308"], "--r must be within [1e-14, 1e+10] (got 1e+308)"),
    (["export", "--r", "1e-300", "--out", "-"], "--r must be within [1e-14, 1e+10] (got 1e-300)"),
    (["strategies", "--band", "1e308"], "argument --band: must be within [1e-06, 0.5] rad (got 1e308)"),
    (["simulate", "--band", "1e-300"], "argument --band: must be within [1e-06, 0.5] rad (got 1e-300)"),
    (["simulate", "--x0", "1e308,0,0,0"], "--x0 must be angles within ±pi rad and rates within ±100 rad/s"),
    (["simulate", "--push-impulse", "1e308"], "--push-impulse must be within ±15.09 N·s = max(10, 2 m sqrt(g h))"),
    (["simulate", "--push-force", "1e308", "--push-duration", "0.01"], "--push-force x --push-duration must be within"),
    (["simulate", "--push-force", "1", "--push-duration", "1e308"], "--push-force x --push-duration must be within"),
    (["simulate", "--push-force", "1", "--push-duration", "5"], "--push-duration must be <= --duration = 3 s (got 5)"),
    (["simulate", "--push-start", "1e308"], "--push-start must be within [0, --duration = 3) s (got 1e+308)"),
    (["animate", "--fps", "1e-300"], "argument --fps: must be within [1, 120] frames/s (got 1e-300)"),
    (["basin", "--range", "0:1e308,0:1"], "range of q1 must lie within ±3.142 rad (got 0:1e+308)"),
    (["basin", "--axes", "impulse,height", "--range=-1e308:1,0:0.3"], "range of impulse must lie within ±15.09 N·s"),
    (["tune", "--boot-height", "1e308"], "argument --boot-height: must be within [0, 1] m"),
    (["tune", "--boot-height", "0.5"], "--boot-height must be <= l1 = 0.2029 m, on the leg (got 0.5)"),
    (["tune", "--max-abscissa", "1e308"], "argument --max-abscissa: must be within [-1000, 0] rad/s"),
    (["tune", "--generations", "100000000"], "argument --generations: must satisfy 1 <= value < 1001"),
    (["tune", "--popsize", "100000000"], "argument --popsize: must satisfy 1 <= value < 101"),
    (["tune", "--model-draws", "100000000"], "argument --model-draws: must satisfy 1 <= value < 1001"),
    (["tune", "--max-peak-torque", "1e-300"], "argument --max-peak-torque: must be within [0.001, 100000] N·m"),
    (["robustness", "--samples", "100000000"], "argument --samples: must satisfy 1 <= value < 1001"),
    (["robots", "--max-push", "1e308"], "argument --max-push: must be within (0, 2] m sqrt(g h) (got 1e308)"),
]
"""Controller, push and search options: gains, weights, limits and pushes within physical ranges."""

_IMPORT = ["robot", "import", "{in}/robot.xml", "--ankle-joints", "la,ra", "--hip-joints", "lh,rh"]
IMPORT = [
    ([*_IMPORT, "--toe", "1e308", "--heel", "0.05", "--sole", "0.04"], "argument --toe: must be within (0, 2] m"),
    ([*_IMPORT, "--toe", "0.1", "--heel", "inf", "--sole", "0.04"], "argument --heel: must be finite (got inf)"),
    ([*_IMPORT, "--toe", "0.1", "--heel", "0.05", "--sole", "-0"], "argument --sole: must be within (0, 2] m"),
    ([*_IMPORT, "--l2", "1e308"], "argument --l2: must be within [0.001, 100] m (got 1e308)"),
    ([*_IMPORT, "--period", "1e-300"], "argument --period: must be within 0.0001 … 1 s"),
]
"""robot import: the sole and trunk sizes it would write into the robot file."""


@pytest.fixture
def inputs(tmp_path: Path) -> Path:
    """A folder of hostile input files: binary, empty, deeply nested, wrong types."""
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "binary.json").write_bytes(bytes(range(256)) * 4)
    (folder / "empty.json").write_text("", encoding="utf-8")
    (folder / "deep.json").write_text('{"records": ' + "[" * 10_000 + "]" * 10_000 + "}", encoding="utf-8")
    (folder / "int-records.json").write_text(json.dumps({"records": [1, 2]}), encoding="utf-8")
    (folder / "null-records.json").write_text(json.dumps({"records": [None]}), encoding="utf-8")
    nao = (resources.files("biped_balance.robots") / "nao-v5.toml").read_text(encoding="utf-8")
    for name, mass in (("heavy", "1e300"), ("light", "1e-300")):
        (folder / f"{name}.toml").write_text(re.sub(r"(?m)^m1 = .*$", f"m1 = {mass}", nao, count=1), encoding="utf-8")
    (folder / "deep.toml").write_text("a = " + "[" * 10_000 + "]" * 10_000 + "\n", encoding="utf-8")
    (folder / "heavy-spec.toml").write_text("[model]\nm1 = 1e308\n", encoding="utf-8")
    records = shipped_records()
    for robot in ("nao", "unitree-h1"):
        (folder / f"{robot}-bound.json").write_text(json.dumps(records[robot]), encoding="utf-8")
    for name, value in (("nan", math.nan), ("negative", -1.0), ("inf", math.inf), ("text", "big")):
        bad = json.loads(json.dumps(records["nao"]))
        for rec in bad["records"]:
            rec["impulse"] = value
        (folder / f"bound-{name}.json").write_text(json.dumps(bad), encoding="utf-8")
    return folder


@pytest.fixture
def refused(usage_error, inputs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """``refused(argv, needle)``: exit 2, one line with ``needle``, and nothing written."""
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)

    def check(argv: list[str], needle: str) -> None:
        usage_error([a.replace("{in}", str(inputs)) for a in argv], needle)
        assert list(work.iterdir()) == [], "a refused command wrote files"

    return check


@pytest.mark.parametrize("argv, needle", PARAMS)
def test_a_parameter_out_of_its_physical_range_is_named(refused, argv, needle):
    refused(argv, needle)


@pytest.mark.parametrize("argv, needle", STEPS)
def test_a_step_count_is_finite_and_capped(refused, argv, needle):
    refused(argv, needle)


@pytest.mark.parametrize("argv, needle", FILES)
def test_a_hostile_file_is_named_and_refused(refused, argv, needle):
    refused(argv, needle)


@pytest.mark.parametrize("argv, needle", LIMITS)
def test_a_search_limit_or_size_beyond_its_cap_is_refused(refused, argv, needle):
    refused(argv, needle)


VALIDATE = [
    (["validate", "--duration", "1e308"], "argument --duration: must be within (0, 60] s (got 1e308)"),
    (["validate", "--robot", "nao-v5", "--duration", "1e308"], "argument --duration: must be within (0, 60] s"),
    (["validate", "--impulses", "1e308"], "--impulses must be within ±15.09 N·s = max(10, 2 m sqrt(g h))"),
    (["validate", "--impulses", "1,2,-40"], "--impulses must be within ±15.09 N·s"),
    (["validate", "--impulses", ",".join(["0.1"] * 20_000)], "--impulses asks for 2e+04 pushes; the cap is 200"),
]
"""validate's push grid (it needs the [mujoco] extra before it reads the grid)."""


@pytest.mark.parametrize("argv, needle", VALIDATE)
def test_a_validation_grid_beyond_its_cap_is_refused(refused, argv, needle):
    pytest.importorskip("mujoco")
    refused(argv, needle)


@pytest.mark.parametrize("argv, needle", IMPORT)
def test_an_imported_size_beyond_its_physical_range_is_refused(refused, argv, needle):
    refused(argv, needle)


def test_a_model_file_other_than_the_robot_files_source_is_refused(refused, inputs):
    pytest.importorskip("mujoco")
    from importlib import resources

    robot = inputs / "nao.toml"  # a robot file by path records the hash of the file it was imported from
    robot.write_text(resources.files("biped_balance.robots").joinpath("nao-v5.toml").read_text(), encoding="utf-8")
    (inputs / "other.xml").write_text("<mujoco/>", encoding="utf-8")
    needle = f"has sha256 99b1fb09f39f8f96…, but {inputs}/nao.toml records 4e973fc1bd0083fc… for 'nao_mjcf'"
    refused(["validate", "--robot", "{in}/nao.toml", "--model", "{in}/other.xml"], needle)


def test_a_library_robot_whose_hash_is_of_its_processed_file_only_warns(tmp_path, capsys):
    # The H1's recorded sha256 is of the Menagerie file with its visual geoms removed: the upstream
    # file never matches it, so a refusal would make `validate --robot unitree-h1 --model h1.xml`
    # impossible; a mismatch is one loud line on stderr instead.
    import argparse

    from biped_balance.cli.common import check_model_hash
    from biped_balance.robots import robot_preset

    upstream = tmp_path / "h1.xml"
    upstream.write_text("<mujoco/>", encoding="utf-8")
    check_model_hash(argparse.Namespace(robot="unitree-h1"), robot_preset("unitree-h1"), upstream)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("biped-balance: warning: --model")
    assert "has sha256 99b1fb09f39f8f96…, but unitree-h1 records 5c4e47ef73aef2aa…" in err


@pytest.mark.parametrize("argv, needle", CONTROL)
def test_a_control_or_push_option_beyond_its_physical_range_is_refused(refused, argv, needle):
    refused(argv, needle)

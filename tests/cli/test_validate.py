"""``biped-balance validate``: the options it checks itself and what it hands the validation (no trial is run).

The validation itself (``reports.validate.run``, ``reports.robot_check.run``) is replaced by a
stub that records its arguments and stops the command, so each test costs no simulation.
"""

from __future__ import annotations

import argparse
import hashlib
import math

import pytest
from numpy.testing import assert_allclose

from biped_balance.cli import main
from biped_balance.cli.common import UsageError, check_model_hash
from biped_balance.cli.validate import MAX_DURATION, MAX_IMPULSES
from biped_balance.model.params import preset
from biped_balance.reports import robot_check, validate

pytest.importorskip("mujoco")  # validate needs the [mujoco] extra before it reads its options


class _Stop(Exception):
    """Raised by the stubs: the command got as far as the computation."""


@pytest.fixture
def calls(monkeypatch):
    """The keyword arguments each stubbed computation was called with, in order."""
    seen: list[dict] = []

    def stub(*args, **kwargs):
        seen.append({"args": args, **kwargs})
        raise _Stop

    monkeypatch.setattr(validate, "run", stub)
    monkeypatch.setattr(robot_check, "run", stub)
    return seen


def _upper(name: str) -> float:
    """The bound's search limit max(10, 2 m sqrt(g h)), N·s, from the link constants."""
    p = preset(name)
    m = p.m1 + p.m2
    h = (p.m1 * p.lc1 + p.m2 * (p.l1 + p.lc2)) / m
    return max(10.0, 2.0 * m * math.sqrt(p.g * h))


def test_the_default_grid_period_and_delay_reach_the_validation(calls, tmp_path):
    with pytest.raises(_Stop):
        main(["validate", "--quiet", "--out", str(tmp_path / "v")])
    (call,) = calls
    assert call["impulses"] == validate.IMPULSES and len(validate.IMPULSES) <= MAX_IMPULSES
    assert (call["period"], call["duration"], call["delay"], call["progress"]) == (0.01, 3.0, 0, False)
    assert call["args"][0] == preset("nao")
    assert not (tmp_path / "v").exists()  # nothing written before the run


def test_a_given_grid_and_period_reach_the_validation_as_given(calls, tmp_path):
    with pytest.raises(_Stop):
        main(["validate", "--impulses=-1.5,0,2.25", "--period", "0.012", "--delay", "2", "--out", str(tmp_path)])
    (call,) = calls
    assert_allclose(call["impulses"], (-1.5, 0.0, 2.25), rtol=0, atol=0)
    assert_allclose(call["period"], 0.012, rtol=1e-15)
    assert call["delay"] == 2 and call["progress"] is True


@pytest.mark.parametrize("period", ["0.0105", "0.0125", "0.0011"])
def test_a_period_that_is_not_whole_milliseconds_is_refused(calls, usage_error, period, tmp_path):
    usage_error(["validate", "--period", period, "--out", str(tmp_path)], "--period must be a whole number")
    assert calls == []


def test_the_push_limit_is_the_bounds_search_limit_of_the_robot(calls, usage_error, tmp_path):
    out = str(tmp_path / "v")
    nao, mid = _upper("nao"), _upper("paper-mid")
    assert_allclose(nao, 15.0854, rtol=1e-4)  # the figure the refusal quotes (±15.09 N·s)
    with pytest.raises(_Stop):  # the limit itself is allowed, either sign
        main(["validate", f"--impulses={-nao!r},{nao!r}", "--out", out])
    usage_error(["validate", "--impulses", f"{nao * (1 + 1e-9)!r}", "--out", out], f"±{nao:.4g} N·s")
    # the limit follows the robot: 16 N·s is beyond NAO's but within paper-mid's (heavier, taller)
    assert nao < 16.0 < mid
    usage_error(["validate", "--impulses", "16", "--out", out], "--impulses must be within")
    with pytest.raises(_Stop):
        main(["validate", "--preset", "paper-mid", "--impulses", "16", "--out", out])
    assert len(calls) == 2


def test_the_grid_size_cap_counts_the_pushes(calls, usage_error, tmp_path):
    with pytest.raises(_Stop):
        main(["validate", "--impulses", ",".join(["0.1"] * MAX_IMPULSES), "--out", str(tmp_path)])
    usage_error(
        ["validate", "--impulses", ",".join(["0.1"] * (MAX_IMPULSES + 1)), "--out", str(tmp_path)], "--impulses"
    )


def test_the_duration_range_is_open_at_zero_and_closed_at_its_cap(calls, usage_error, tmp_path):
    with pytest.raises(_Stop):
        main(["validate", "--duration", f"{MAX_DURATION:g}", "--out", str(tmp_path)])
    assert calls[0]["duration"] == MAX_DURATION
    usage_error(["validate", "--duration", "0", "--out", str(tmp_path)], "argument --duration")


def test_robot_with_the_nao_grid_options_is_refused(calls, usage_error, tmp_path):
    for extra in (["--impulses", "1"], ["--delay", "1"]):
        usage_error(["validate", "--robot", "nao-v5", *extra, "--out", str(tmp_path)], "--impulses and --delay")
    assert calls == []


def test_a_library_nao_is_checked_on_its_generated_mjcf(monkeypatch, tmp_path):
    from biped_balance.mujoco.nao import nao_mjcf

    seen = {}

    def stub(robot, model, **kwargs):
        seen["text"] = model.read_text(encoding="utf-8")  # the scratch file is gone after the run
        seen["robot"], seen["kwargs"] = robot.name, kwargs
        raise _Stop

    monkeypatch.setattr(robot_check, "run", stub)
    with pytest.raises(_Stop):
        main(["validate", "--robot", "nao-v5", "--duration", "1.5", "--quiet", "--out", str(tmp_path / "v")])
    assert seen["text"] == nao_mjcf() and seen["robot"] == "nao-v5"
    assert seen["kwargs"] == {"duration": 1.5, "progress": False}


def test_a_robot_file_finds_its_model_beside_it_and_checks_its_hash(calls, usage_error, tmp_path):
    from importlib import resources

    from biped_balance.mujoco.nao import nao_mjcf

    robot = tmp_path / "nao.toml"
    robot.write_text(resources.files("biped_balance.robots").joinpath("nao-v5.toml").read_text(), encoding="utf-8")
    beside = tmp_path / "nao_mjcf"  # the robot file's source.file, beside it
    beside.write_text(nao_mjcf(), encoding="utf-8")
    with pytest.raises(_Stop):
        main(["validate", "--robot", str(robot), "--quiet", "--out", str(tmp_path / "v")])
    assert calls[0]["args"][1] == beside
    beside.write_text(nao_mjcf() + "\n", encoding="utf-8")  # one byte more: another file, another robot
    actual = hashlib.sha256(beside.read_bytes()).hexdigest()
    usage_error(["validate", "--robot", str(robot), "--out", str(tmp_path / "v")], f"has sha256 {actual[:16]}…")
    assert len(calls) == 1


def test_the_hash_check_passes_a_matching_file_and_skips_an_unrecorded_hash(tmp_path, capsys):
    from dataclasses import replace

    from biped_balance.robots import robot_preset

    robot = robot_preset("unitree-h1")
    model = tmp_path / "h1.xml"
    model.write_bytes(b"<mujoco/>")
    same = replace(robot, source=replace(robot.source, sha256=hashlib.sha256(b"<mujoco/>").hexdigest()))
    check_model_hash(argparse.Namespace(robot="unitree-h1"), same, model)
    unrecorded = replace(robot, source=replace(robot.source, sha256=""))
    check_model_hash(argparse.Namespace(robot="h1.toml"), unrecorded, tmp_path / "absent.xml")  # never read
    assert capsys.readouterr().err == ""
    # the same mismatch from a robot file (not a library robot with a processed hash) is refused
    other = replace(robot, source=replace(robot.source, sha256="0" * 64))
    with pytest.raises(UsageError, match=r"--model .*h1\.xml.* records 0000000000000000… .*another robot"):
        check_model_hash(argparse.Namespace(robot="h1.toml"), other, model)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["validate", "--directions", "0"], "--directions"),
        (["validate", "--directions", "361"], "--directions"),
        (["validate", "--directions", "8", "--robot", "unitree-h1"], "has no [frontal] table"),
        (["validate", "--directions", "8", "--robot", "nao-v5", "--param", "m1=1"], "--param changes a preset"),
        (["validate", "--directions", "8", "--model", "nao.xml"], "give --robot FILE too"),
        (["validate", "--directions", "8", "--impulses", "1,2"], "drop --impulses"),
    ],
)
def test_directions_bad_input(usage_error, argv, needle, tmp_path):
    pytest.importorskip("mujoco")
    usage_error([*argv, "--out", str(tmp_path / "never")], needle)
    assert not (tmp_path / "never").exists()


def test_directions_on_a_robot_without_the_frontal_table_names_the_import_options(usage_error, tmp_path):
    from importlib import resources

    text = resources.files("biped_balance.robots").joinpath("berkeley-humanoid.toml").read_text()
    robot = tmp_path / "bh.toml"
    robot.write_text(text, encoding="utf-8")
    usage_error(
        ["validate", "--directions", "4", "--robot", str(robot), "--out", str(tmp_path / "never")],
        "re-import it with 'biped-balance robot import FILE ... --hip-roll-joints LEFT,RIGHT --ankle-roll-joints",
    )
    assert not (tmp_path / "never").exists()


@pytest.fixture
def direction_calls(monkeypatch):
    """The arguments ``robot_direction_check`` was called with (stubbed: it stops the command)."""
    from biped_balance.studies.validation import direction_check

    seen: list[dict] = []

    def stub(robot, source, spec, **kwargs):
        seen.append({"robot": robot, "text": source.read_text(encoding="utf-8"), "spec": spec, **kwargs})
        raise _Stop

    monkeypatch.setattr(direction_check, "robot_direction_check", stub)
    return seen


def test_directions_on_a_robot_file_check_its_models_hash_and_run_its_spec(direction_calls, usage_error, tmp_path):
    from importlib import resources

    from biped_balance.mujoco.nao import nao_mjcf
    from biped_balance.studies.bound.study import search_upper

    robot = tmp_path / "nao.toml"
    robot.write_text(resources.files("biped_balance.robots").joinpath("nao-v5.toml").read_text(), encoding="utf-8")
    model = tmp_path / "nao.xml"
    model.write_text(nao_mjcf(), encoding="utf-8")  # the file whose sha256 nao-v5 records
    argv = ["validate", "--directions", "4", "--robot", str(robot), "--model", str(model), "--duration", "2"]
    with pytest.raises(_Stop):
        main([*argv, "--delay", "1", "--quiet", "--out", str(tmp_path / "v")])
    (seen,) = direction_calls
    spec = seen["spec"]
    p = seen["robot"].params
    assert seen["robot"].name == "nao-v5" and seen["progress"] is False
    assert (spec.directions, spec.duration, spec.delay, spec.period) == (4, 2.0, 1, seen["robot"].dcm_period)
    assert spec.height == p.l1 + p.lc2 and spec.upper == search_upper(p)
    model.write_text(nao_mjcf(roll=True), encoding="utf-8")  # another file, another robot
    actual = hashlib.sha256(model.read_bytes()).hexdigest()
    usage_error([*argv, "--out", str(tmp_path / "v")], f"has sha256 {actual[:16]}…")
    assert len(direction_calls) == 1 and not (tmp_path / "v").exists()


def test_directions_on_a_library_nao_run_on_its_generated_roll_mjcf(direction_calls, tmp_path):
    from biped_balance.mujoco.nao import nao_mjcf

    with pytest.raises(_Stop):
        main(["validate", "--directions", "2", "--robot", "nao-v6", "--quiet", "--out", str(tmp_path / "v")])
    assert direction_calls[0]["text"] == nao_mjcf(roll=True)  # the file its [frontal] table was lumped from

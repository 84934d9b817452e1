"""`biped-balance walk`: a short MuJoCo walk end to end, one-line errors naming the option."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("mujoco")


def test_walk_command_writes_the_run(run_cli, tmp_path):
    code, out, _ = run_cli("walk", "--steps", "2", "--quiet", "--out", str(tmp_path / "w"))
    assert code == 0 and "did not fall" in out
    names = sorted(p.name for p in (tmp_path / "w").iterdir())
    assert names == ["walk.csv", "walk.gif", "walk.json", "walk.md", "walk.png", "walk.svg"]
    assert "walk.gif (" in out
    data = json.loads((tmp_path / "w" / "walk.json").read_text())
    assert data["spec"]["steps"] == 2 and data["summary"]["fell"] is False
    assert data["summary"]["steps_taken"] == data["summary"]["steps_planned"] == 3  # 2 steps and the closing one
    assert data["summary"]["distance"] == pytest.approx(2 * 0.04, abs=0.03)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["walk", "--steps", "0"], "--steps"),
        (["walk", "--steps", "201"], "--steps"),
        (["walk", "--step-length", "0.2"], "--step-length"),
        (["walk", "--step-time", "0.1"], "--step-time"),
        (["walk", "--step-time", "nan"], "--step-time"),
        (["walk", "--double-support", "0.4"], "--double-support"),
        (["walk", "--com-height", "0.5"], "--com-height"),
        (["walk", "--lift", "-0.01"], "--lift"),
        (["walk", "--step-length", "-0.09"], "--step-length"),
        (["walk", "--lateral", "0.07"], "--lateral"),
        (["walk", "--turn", "0.2"], "--turn"),  # past the leg-collision margin at the default width
        (["walk", "--turn", "0.6", "--width", "0.16"], "--turn"),
        (["walk", "--width", "0.2"], "--width"),
    ],
)
def test_bad_input(usage_error, argv, needle, tmp_path):
    usage_error([*argv, "--out", str(tmp_path / "never")], needle)
    assert not (tmp_path / "never").exists()


def test_walk_pushes_writes_the_table_beside_the_walk(run_cli, tmp_path, monkeypatch):
    import biped_balance.cli.walk as cli_walk
    from biped_balance.studies.walk.push import WalkPushSpec

    # the defaults' table takes minutes: one direction, one phase, a coarse bisection, on the walk of the options
    def small(spec, **kw):
        return WalkPushSpec(walk=spec, step=1, directions=("forward",), phases=(0.45,), tolerance=0.8, **kw)

    monkeypatch.setattr(cli_walk, "push_study", small)
    code, out, _ = run_cli(
        "walk", "--steps", "2", "--pushes", "--no-animation", "--quiet", "--out", str(tmp_path / "w")
    )
    assert code == 0 and "walk_pushes.json" in out and "| forward |" in out
    names = sorted(p.name for p in (tmp_path / "w").iterdir())
    assert names == ["walk.csv", "walk.json", "walk.md", "walk.png", "walk.svg", "walk_pushes.json", "walk_pushes.md"]
    data = json.loads((tmp_path / "w" / "walk_pushes.json").read_text())
    (limit,) = data["limits"]
    assert limit["direction"] == "forward" and limit["bracketed"] is True
    assert 0.0 <= limit["recovered"] < limit["fell"] <= 1.6
    assert data["comparison"][0]["atlas_dv"] == [0.8, 0.8]
    assert "Atlas" in (tmp_path / "w" / "walk_pushes.md").read_text()


def test_walk_pushes_refuses_a_walk_shorter_than_the_step_pushed(usage_error, tmp_path):
    usage_error(["walk", "--pushes", "--steps", "3", "--out", str(tmp_path / "never")], "--steps must be at least 4")
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize(
    ("option", "value", "needle"),
    [
        ("--protocol", "medium", "--protocol must be one of quick, long, both (got 'medium')"),
        ("--adaptation", "timing", "--adaptation must be all or distinct ones of none, location, location+timing"),
        ("--adaptation", "none,none", "--adaptation must be all or distinct ones of"),
        ("--adaptation", "", "--adaptation must be all or distinct ones of"),
    ],
)
def test_walk_pushes_refuses_a_bad_protocol_or_adaptation(usage_error, tmp_path, option, value, needle):
    usage_error(["walk", "--pushes", option, value, "--out", str(tmp_path / "never")], needle)
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize("option", [["--protocol", "long"], ["--adaptation", "location"]])
def test_protocol_and_adaptation_without_pushes_are_refused(usage_error, tmp_path, option):
    usage_error(["walk", *option, "--out", str(tmp_path / "never")], "add --pushes")
    assert not (tmp_path / "never").exists()


def test_walk_pushes_runs_each_protocol_and_adaptation_asked(run_cli, tmp_path, monkeypatch):
    import biped_balance.cli.walk as cli_walk
    from biped_balance.studies.walk.push import protocol_spec

    def small(spec, *, protocol, adaptation):
        return protocol_spec(protocol, spec, adaptation=adaptation, step=1, directions=("outward",), tolerance=0.8)

    monkeypatch.setattr(cli_walk, "push_study", small)
    argv = ["walk", "--steps", "2", "--pushes", "--protocol", "long", "--adaptation", "none,location", "--no-animation"]
    code, out, _ = run_cli(*argv, "--quiet", "--out", str(tmp_path / "w"))
    assert code == 0 and "| long | location | outward |" in out
    data = json.loads((tmp_path / "w" / "walk_pushes.json").read_text())
    runs = data["runs"]
    assert [(r["spec"]["protocol"], r["spec"]["adaptation"]) for r in runs] == [("long", "none"), ("long", "location")]
    assert runs[0]["spec"]["phases"] == [0.1] and runs[0]["spec"]["duration"] == pytest.approx(0.32)
    assert runs[1]["comparison"][0]["atlas_dv"] == [0.35, 0.35]  # Atlas's long-push outward figure


def test_walk_turns_with_the_options_and_the_defaults_are_the_old_walk(run_cli, tmp_path):
    from dataclasses import asdict

    from biped_balance.mujoco.walk import WalkSpec

    code, out, _ = run_cli(
        "walk",
        "--steps",
        "4",
        "--turn",
        "0.1",
        "--width",
        "0.13",
        "--no-animation",
        "--quiet",
        "--out",
        str(tmp_path / "t"),
    )
    assert code == 0 and "did not fall" in out
    data = json.loads((tmp_path / "t" / "walk.json").read_text())
    assert data["spec"]["turn"] == 0.1 and data["spec"]["width"] == 0.13
    assert data["summary"]["heading_change"] == pytest.approx(0.4, abs=0.1)
    code, _, _ = run_cli("walk", "--steps", "2", "--no-animation", "--quiet", "--out", str(tmp_path / "d"))
    assert not (tmp_path / "d" / "walk.gif").exists()
    assert json.loads((tmp_path / "d" / "walk.json").read_text())["spec"] == asdict(WalkSpec(steps=2))


@pytest.fixture(scope="module")
def imported_nao(tmp_path_factory):
    """NAO's MJCF with its roll joints and its robot file (a [frontal] table), as any imported robot's."""
    from biped_balance.io.robot_file import write_robot
    from biped_balance.mujoco.importer import import_robot
    from biped_balance.mujoco.nao import nao_mjcf

    folder = tmp_path_factory.mktemp("robotwalk")
    model = folder / "nao.xml"
    model.write_text(nao_mjcf(roll=True))
    joints = {
        "ankle_joints": ("l_ankle_pitch", "r_ankle_pitch"),
        "hip_joints": ("l_hip_pitch", "r_hip_pitch"),
        "knee_joints": ("l_knee_pitch", "r_knee_pitch"),
    }
    rolls = {"hip_roll_joints": ("l_hip_roll", "r_hip_roll"), "ankle_roll_joints": ("l_ankle_roll", "r_ankle_roll")}
    robot = write_robot(import_robot(model, **joints, **rolls, l2=0.33).robot, folder / "nao.toml")
    sagittal = write_robot(import_robot(model, **joints, l2=0.33).robot, folder / "flat.toml")
    return model, robot, sagittal


@pytest.fixture(scope="module")
def yaw_robot(tmp_path_factory):
    """NAO's MJCF with a vertical hip yaw hinge per leg (uncoupled), imported naming them (--hip-yaw-joints)."""
    import re

    from biped_balance.cli import main

    folder = tmp_path_factory.mktemp("yawwalk")
    model = folder / "yaw.xml"
    text = re.sub(r'(name="[lr]_hip_yaw_pitch" type="hinge" axis=)"0 1 -?1(?:\.0)?"', r'\1"0 0 1"', nao_mjcf_yaw())
    model.write_text(re.sub(r"<equality>.*?</equality>", "", text))
    names = "--ankle-joints l_ankle_pitch,r_ankle_pitch --hip-joints l_hip_pitch,r_hip_pitch --knee-joints "
    names += "l_knee_pitch,r_knee_pitch --hip-roll-joints l_hip_roll,r_hip_roll --ankle-roll-joints "
    names += "l_ankle_roll,r_ankle_roll --l2 0.33"
    robot = folder / "yaw.toml"
    argv = ["robot", "import", str(model), *names.split(), "--out", str(robot)]
    assert main([*argv, "--hip-yaw-joints", "l_hip_yaw_pitch,r_hip_yaw_pitch"]) == 0
    return model, robot, argv


def nao_mjcf_yaw() -> str:
    """NAO's MJCF with its roll joints and HipYawPitch."""
    from biped_balance.mujoco.nao import nao_mjcf

    return nao_mjcf(roll=True, hip_yaw=True)


def test_walk_steers_an_imported_robot_with_hip_yaw_joints(run_cli, yaw_robot, tmp_path):
    model, robot, _ = yaw_robot
    out_dir = tmp_path / "w"
    argv = ["--robot", str(robot), "--model", str(model), "--steps", "2", "--no-animation", "--out", str(out_dir)]
    code, out, _ = run_cli("walk", *argv, "--step-length", "-0.03", "--turn", "0.2", "--width", "0.13")
    assert code == 0 and "did not fall" in out
    data = json.loads((out_dir / "walk.json").read_text())
    assert data["spec"]["robot"]["hip_yaw"] == ["l_hip_yaw_pitch", "r_hip_yaw_pitch"]
    assert data["summary"]["steps_taken"] == 3 and data["summary"]["fell"] is False


def test_a_hip_yaw_joint_the_model_lacks_is_refused_in_one_line(run_cli, yaw_robot, tmp_path):
    model, robot, argv = yaw_robot
    for names, needle in (("nope,r_hip_yaw_pitch", "no joint named 'nope'"), ("root,r_hip_yaw_pitch", "not a hinge")):
        code, _, err = run_cli(*argv[:-1], str(tmp_path / "bad.toml"), "--hip-yaw-joints", names)
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and "--hip-yaw-joints" in lines[0] and needle in lines[0], err
    # a robot file naming one (edited by hand): the walk refuses it in one line, before writing
    edited = tmp_path / "edited.toml"
    edited.write_text(robot.read_text().replace('"l_hip_yaw_pitch"', '"l_hip_yaw"'))
    code, _, err = run_cli("walk", "--robot", str(edited), "--model", str(model), "--out", str(tmp_path / "w"))
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "--hip-yaw-joints: no joint named 'l_hip_yaw'" in lines[0], err
    assert not (tmp_path / "w").exists()


def test_walk_runs_an_imported_robot_on_its_own_model(run_cli, imported_nao, tmp_path):
    model, robot, _ = imported_nao
    out_dir = tmp_path / "w"
    code, out, _ = run_cli(
        "walk", "--robot", str(robot), "--model", str(model), "--steps", "2", "--no-animation", "--out", str(out_dir)
    )
    assert code == 0 and "did not fall" in out and "walks in MuJoCo" in out
    data = json.loads((out_dir / "walk.json").read_text())
    assert data["spec"]["robot"]["legs"][0] == "l_hip_roll" and data["spec"]["robot"]["floor"] == "_floor"
    assert data["summary"]["steps_taken"] == 3 and data["summary"]["fell"] is False


def test_walk_refuses_a_robot_in_one_line_before_writing(run_cli, imported_nao, tmp_path):
    model, robot, sagittal = imported_nao
    other = tmp_path / "tiny.xml"  # a model without the robot file's leg joints
    other.write_text(
        '<mujoco><worldbody><body name="b"><freejoint/><geom type="box" size="0.1 0.1 0.1"/>'
        '<body name="c"><joint name="j" axis="0 1 0"/><geom type="box" size="0.1 0.1 0.1"/></body></body>'
        "</worldbody></mujoco>"
    )
    edited = tmp_path / "edited.xml"  # the same model with one comment more: another file, another robot
    edited.write_text(model.read_text() + "<!-- edited -->\n")
    cases = [
        (["--robot", str(robot), "--model", str(edited)], "another file is another robot"),
        (["--robot", str(robot)], "needs --model FILE"),
        (["--model", str(model)], "give --robot FILE too"),
        (["--robot", str(sagittal), "--model", str(model)], "no [frontal] table"),
        (["--robot", str(robot), "--model", str(other)], "--model"),
        (["--robot", str(robot), "--model", str(tmp_path / "none.xml")], "is not a file"),
        (["--robot", str(robot), "--model", str(model), "--pushes", "--adaptation", "location"], "--adaptation"),
        (["--robot", str(robot), "--model", str(model), "--turn", "0.1"], "--turn"),
    ]
    for argv, needle in cases:
        out_dir = tmp_path / "w"
        code, out, err = run_cli("walk", *argv, "--steps", "2", "--out", str(out_dir))
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and needle in lines[0], (argv, err)
        assert not out_dir.exists() and out == ""


def test_walk_pushes_an_imported_robot_on_its_own_steered_model(run_cli, yaw_robot, tmp_path, monkeypatch):
    import biped_balance.cli.walk as cli_walk
    from biped_balance.io.robot_file import read_robot
    from biped_balance.mujoco.walk_robot import robot_walk
    from biped_balance.mujoco.walk_spec import robot_spec
    from biped_balance.studies.walk.push import WalkPushSpec

    model, robot, _ = yaw_robot
    # the CLI's own study: NAO's top of the search, 1.6 m/s, at the robot's CoM height's same dv/sqrt(gh)
    walk = robot_spec(robot_walk(model, read_robot(robot))[1])
    assert cli_walk.push_study(walk).dv_max == pytest.approx(1.6 * (walk.com_height / 0.26) ** 0.5, abs=1e-3)

    def small(spec, **kw):  # one cell, a coarse bisection
        return WalkPushSpec(walk=spec, step=1, directions=("forward",), phases=(0.45,), tolerance=0.8, **kw)

    monkeypatch.setattr(cli_walk, "push_study", small)
    argv = ["walk", "--robot", str(robot), "--model", str(model), "--steps", "2", "--pushes", "--no-animation"]
    code, out, err = run_cli(*argv, "--quiet", "--out", str(tmp_path / "w"))
    assert code == 0 and "| forward |" in out, err
    data = json.loads((tmp_path / "w" / "walk_pushes.json").read_text())
    (limit,) = data["limits"]
    assert limit["bracketed"] is True and data["spec"]["walk"]["robot"]["hip_yaw"] == [
        "l_hip_yaw_pitch",
        "r_hip_yaw_pitch",
    ]
    assert data["mass"] == pytest.approx(data["spec"]["walk"]["robot"]["mass"], rel=1e-6)

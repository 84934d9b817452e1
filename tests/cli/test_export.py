"""`biped-balance export`: files checkable against the library, stdout, --design, one-line errors."""

import json
import shutil
import subprocess

import numpy as np
import pytest
import yaml

from biped_balance.cli import main
from biped_balance.control.redesign import discrete_gain
from biped_balance.control.strategies import StrategySettings
from biped_balance.io.designs import design_for, load_design, paper_design, save_design
from biped_balance.model.params import preset


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _assert_usage_error(capsys, argv, needle):
    code, out, err = _run(capsys, *argv)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("biped-balance: error:")


def test_defaults_write_a_useful_json(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(capsys, "export")
    assert code == 0 and err == "" and "controller.json" in out
    design = load_design(tmp_path / "controller.json")
    # The combined LQR (Q = I, R = 1, both torques, NAO's limits): the README's design.
    ref = design_for("combined", preset("nao"), name="combined")
    assert design.controller.K.tobytes() == ref.controller.K.tobytes()
    assert design.params == preset("nao") and design.strategy == "combined" and design.R == 1.0
    doc = json.loads((tmp_path / "controller.json").read_text())
    assert doc["discrete"]["period"] == 0.01
    assert np.array_equal(doc["discrete"]["K"], discrete_gain(ref, 0.01))


def test_options_reach_the_design(tmp_path, capsys):
    out_file = tmp_path / "d.json"
    argv = ["export", "--preset", "paper-mid", "--param", "m2=3.0", "--strategy", "combined"]
    argv += ["--q", "1,2,3,4", "--r", "0.5", "--torque-limit", "4,5", "--velocity-limit", "7"]
    argv += ["--name", "mine", "--period", "none", "--out", str(out_file)]
    code, _, err = _run(capsys, *argv)
    assert code == 0 and err == ""
    got = load_design(out_file)
    settings = StrategySettings(Q=(1.0, 2.0, 3.0, 4.0), R=0.5, torque_limit=(4.0, 5.0), velocity_limit=(7.0, 7.0))
    params = preset("paper-mid").__class__(**{**preset("paper-mid").as_dict(), "m2": 3.0})
    ref = design_for("combined", params, settings, name="mine")
    assert got.name == "mine" and got.params == params and got.Q == (1.0, 2.0, 3.0, 4.0)
    assert got.controller.K.tobytes() == ref.controller.K.tobytes()
    assert got.controller.torque_limit.tolist() == [4.0, 5.0] and got.controller.velocity_limit.tolist() == [7.0, 7.0]
    assert json.loads(out_file.read_text())["discrete"] is None


def test_a_robot_exports_with_its_own_limits(tmp_path, capsys):
    from biped_balance.robots import robot_preset

    h1 = robot_preset("unitree-h1")
    for argv, torque in (([], h1.torque_limit), (["--torque-limit", "nao"], StrategySettings().torque_limit)):
        out_file = tmp_path / "h1.json"
        code, _, err = _run(capsys, "export", "--robot", "unitree-h1", *argv, "--out", str(out_file))
        assert code == 0 and err == ""
        got = load_design(out_file)
        assert got.params == h1.params and got.controller.torque_limit.tolist() == list(torque)
        out_file.unlink()


def test_paper_strategy_and_yaml_to_stdout(capsys):
    code, out, err = _run(capsys, "export", "--strategy", "paper", "--format", "yaml", "--out", "-")
    assert code == 0 and err == ""
    doc = yaml.safe_load(out)
    ref = paper_design(preset("nao"))
    assert doc["name"] == "paper" and doc["weights"] == {"Q": [1.0, 1.0, 1.0, 1.0], "R": 1e-11}
    assert np.array(doc["controller"]["K"]).tobytes() == ref.controller.K.tobytes()


def test_design_file_is_exported_as_it_is(tmp_path, capsys):
    tuned = design_for("ankle", preset("nao"), StrategySettings(Q=(3.0, 1.0, 0.2, 0.1), R=0.2), name="tuned")
    src = save_design(tuned, tmp_path / "best-design.json")
    code, _, _ = _run(
        capsys, "export", "--design", str(src), "--out", str(tmp_path / "again.json"), "--period", "0.005"
    )
    assert code == 0
    again = load_design(tmp_path / "again.json")
    assert again.name == "tuned" and again.controller.K.tobytes() == tuned.controller.K.tobytes()
    assert again.controller.ankle_bounds == tuned.controller.ankle_bounds
    disc = json.loads((tmp_path / "again.json").read_text())["discrete"]
    assert disc["period"] == 0.005 and np.array_equal(disc["K"], discrete_gain(tuned, 0.005))


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler (gcc) on PATH: cannot compile the C export")
def test_c_to_stdout_compiles(tmp_path, capsys):
    code, out, _ = _run(capsys, "export", "--format", "c", "--out", "-", "--strategy", "ankle")
    assert code == 0 and out.startswith("/* Controller ankle")
    (tmp_path / "controller.h").write_text(out)
    (tmp_path / "main.c").write_text(
        '#include "controller.h"\nint main(void) { double x[4] = {0}, u[2]; bb_torque_discrete(x, u); '
        "return u[0] != 0.0; }\n"
    )
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    subprocess.run(["gcc", *flags, "main.c", "-o", "main", "-lm"], cwd=tmp_path, check=True, capture_output=True)
    assert subprocess.run([str(tmp_path / "main")]).returncode == 0


def test_errors_are_one_line(tmp_path, capsys):
    good = save_design(design_for("hip", preset("nao"), name="h"), tmp_path / "h.json")
    (tmp_path / "bad.json").write_text('{"format": "something else"}')
    (tmp_path / "folder").mkdir()
    cases = [
        (["export", "--period", "-1"], "--period must be within 0.0001 … 1 s or 'none'"),
        (["export", "--period", "abc"], "--period"),
        (["export", "--format", "toml"], "--format"),
        (["export", "--strategy", "walk"], "--strategy"),
        (["export", "--q", "1,2,3"], "--q must be one number or 4"),
        (["export", "--r", "0"], "--r"),
        (["export", "--kp", "nan"], "--kp"),
        (["export", "--torque-limit", "-3"], "--torque-limit"),
        (["export", "--param", "m1=-1"], "m1 (leg mass) must be within"),
        (["export", "--preset", "robot"], "unknown preset"),
        (["export", "--strategy", "paper", "--r", "2"], "drop --q/--r"),
        (["export", "--design", str(tmp_path / "missing.json")], "cannot read design file"),
        (["export", "--design", str(tmp_path / "bad.json")], "not a design file"),
        (["export", "--design", str(good), "--strategy", "hip"], "drop --strategy"),
        (["export", "--design", str(good), "--preset", "nao"], "drop --preset/--param"),
        (["export", "--out", str(tmp_path / "folder")], "is a directory"),
    ]
    for argv, needle in cases:
        _assert_usage_error(capsys, argv, needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json", "folder", "h.json"]  # nothing written


def test_a_hand_edited_design_needs_period_none(tmp_path, capsys):
    import dataclasses

    design = design_for("combined", preset("nao"), name="edited")
    edited = dataclasses.replace(design, controller=dataclasses.replace(design.controller, K=design.controller.K * 2))
    path = save_design(edited, tmp_path / "edited.json")
    _assert_usage_error(capsys, ["export", "--design", str(path)], "--period none exports the continuous gain only")
    code, _, _ = _run(capsys, "export", "--design", str(path), "--period", "none", "--out", str(tmp_path / "o.json"))
    assert code == 0 and load_design(tmp_path / "o.json").controller.K.tobytes() == edited.controller.K.tobytes()

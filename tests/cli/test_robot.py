"""``robot import``, ``robot show``, ``--robot`` on strategies and validate, ``robots``."""

import pytest

from biped_balance.io.robot_file import read_robot

mujoco = pytest.importorskip("mujoco")

from biped_balance.mujoco.nao import nao_mjcf  # noqa: E402

NAO = ["--ankle-joints", "l_ankle_pitch,r_ankle_pitch", "--hip-joints", "l_hip_pitch,r_hip_pitch"]


@pytest.fixture
def nao_xml(tmp_path):
    path = tmp_path / "nao.xml"
    path.write_text(nao_mjcf())
    return path


def test_import_writes_a_robot_file_show_prints_it(run_cli, nao_xml, tmp_path):
    out = tmp_path / "nao.toml"
    code, text, err = run_cli(
        "robot",
        "import",
        str(nao_xml),
        *NAO,
        "--knee-joints",
        "l_knee_pitch,r_knee_pitch",
        "--l2",
        "0.33",
        "--out",
        str(out),
    )
    assert code == 0, err
    robot = read_robot(out)
    assert robot.params.m1 == pytest.approx(1.3822, abs=1e-9) and robot.torque_limit == (6.046, 6.046)
    assert f"wrote {out}" in text
    code, shown, _ = run_cli("robot", "show", str(out))
    assert code == 0 and "m1 = 1.3822 kg" in shown and "sha256" in shown
    code, shown, _ = run_cli("robot", "show", "unitree-h1")
    assert code == 0 and "mujoco_menagerie" in shown


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--ankle-joints", "l_ankle_pitch,nope", "--hip-joints", "l_hip_pitch,r_hip_pitch"], "no joint named 'nope'"),
        (["--ankle-joints", "l_ankle_pitch", "--hip-joints", "l_hip_pitch,r_hip_pitch"], "must be LEFT,RIGHT"),
        ([*NAO, "--toe", "0.1"], "give --toe, --heel and --sole together"),
        ([*NAO, "--knee-angle", "straight"], "--knee-angle must be"),
        ([*NAO, "--pose", "crouch"], "no keyframes"),
    ],
)
def test_import_errors_are_one_line(usage_error, nao_xml, tmp_path, argv, needle):
    usage_error(["robot", "import", str(nao_xml), *argv, "--out", str(tmp_path / "x.toml")], needle)


def test_broken_files_are_one_line(usage_error, tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    usage_error(["robot", "import", str(bad), *NAO], "cannot parse bad.urdf")
    usage_error(["robot", "show", str(tmp_path / "none.toml")], "neither a robot file nor one of")


def test_strategies_run_on_a_library_robot_with_its_limits(run_cli, tmp_path):
    argv = ["strategies", "--robot", "unitree-h1", "--max-impulse", "30", "--duration", "1.5", "--dt", "0.004"]
    code, text, err = run_cli(*argv, "--quiet", "--out", str(tmp_path))
    assert code == 0, err
    assert "wrote" in text and (tmp_path / "strategies.json").is_file()
    # The H1's own limits, foot and ranges: the bound shipped for it applies, and the % column is filled.
    assert "shipped: robots/bounds/unitree-h1.json" in text


def test_validate_robot_needs_its_model_file(usage_error, tmp_path):
    usage_error(["validate", "--robot", "unitree-h1", "--out", str(tmp_path / "v")], "give --model FILE")


def test_robots_compares_the_robots_given(run_cli, tmp_path):
    code, text, err = run_cli(
        "robots", "--robot", "nao-v5", "--robot", "robotis-op3", "--quiet", "--out", str(tmp_path)
    )
    assert code == 0, err
    assert "| nao-v5 |" in text and "| robotis-op3 |" in text and "capture point" in text
    assert (tmp_path / "robots.png").is_file() and (tmp_path / "robots.csv").is_file()

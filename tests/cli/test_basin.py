"""`biped-balance basin`: a small grid end to end, one-line errors."""

import pytest


def test_basin_command(run_cli, tmp_path):
    code, out, _ = run_cli(
        "basin", "--grid", "5x4", "--duration", "1", "--dt", "0.004", "--out", str(tmp_path / "b"), "--quiet"
    )
    assert code == 0 and "recovered" in out
    assert (tmp_path / "b" / "basin.npz").exists()


def test_basin_reads_the_robot_once(run_cli, robot_reads, tmp_path):
    argv = ["basin", "--robot", "unitree-h1", "--grid", "3x3", "--duration", "0.5", "--dt", "0.004", "--quiet"]
    code, _, _ = run_cli(*argv, "--out", str(tmp_path / "b"))
    assert code == 0
    assert len(robot_reads) == 1, robot_reads  # params and the trial settings share it


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["basin", "--axes", "q1"], "--axes"),
        (["basin", "--grid", "10"], "--grid"),
        (["basin", "--grid", "axb"], "--grid"),
        (["basin", "--range", "0:1"], "--range"),
        (["basin", "--range", "a:1,0:1"], "--range"),
        (["basin", "--strategy", "run"], "--strategy"),
        (["basin", "--mu", "0"], "--mu"),
    ],
)
def test_bad_input(usage_error, argv, needle):
    usage_error(argv, needle)

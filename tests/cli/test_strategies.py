"""`biped-balance strategies`: a short search end to end, one-line errors."""

import pytest


def test_strategies_command(run_cli, tmp_path):
    code, out, _ = run_cli(
        "strategies",
        "--duration",
        "1",
        "--dt",
        "0.004",
        "--max-impulse",
        "1",
        "--out",
        str(tmp_path / "s"),
        "--quiet",
    )
    assert code == 0 and "capture" in out.lower()
    assert "shipped: robots/bounds/nao.json" in out  # the defaults' % column divides by the shipped bound
    rows = (tmp_path / "s" / "strategies.csv").read_text().splitlines()
    assert len(rows) == 1 + 8 * 4  # five LQR strategies, mpc, capture-point and the frictionless hip row
    assert {r.split(",")[0] for r in rows[1:]} >= {"mpc", "capture-point"}


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["strategies", "--height", "5"], "--height"),
        (["strategies", "--mu", "0"], "--mu"),
        (["strategies", "--bound", "no-such-bound.json"], "--bound"),
    ],
)
def test_bad_input(usage_error, argv, needle):
    usage_error(argv, needle)

"""Fixtures of the CLI tests: run ``main`` in-process and check one-line usage errors."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import pytest

from biped_balance.cli import main

Run = Callable[..., tuple[int, str, str]]


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str]) -> Run:
    """``run_cli(*argv) -> (exit code, stdout, stderr)``."""

    def run(*argv: str) -> tuple[int, str, str]:
        code = main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return run


@pytest.fixture
def usage_error(run_cli: Run) -> Callable[[Sequence[str], str], None]:
    """``usage_error(argv, needle)``: exit 2, nothing on stdout, one error line containing ``needle``."""

    def check(argv: Sequence[str], needle: str) -> None:
        code, out, err = run_cli(*argv)
        assert code == 2
        assert out == ""
        lines = err.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("biped-balance: error:"), err

    return check


@pytest.fixture
def robot_reads(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Every robot file read from now on (a library robot or a path), as the paths read."""
    import biped_balance.io.robot_file as robot_io
    import biped_balance.robots as robots

    real = robot_io.read_robot
    reads: list[str] = []

    def counting(path: Any) -> Any:
        reads.append(str(path))
        return real(path)

    monkeypatch.setattr(robot_io, "read_robot", counting)  # a robot file by path (cli.common.robot_file)
    monkeypatch.setattr(robots, "read_robot", counting)  # a library robot (robots.robot_preset)
    return reads

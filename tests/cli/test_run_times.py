"""``--help`` states the measured run time from the packaged table; the rounding rule of every stated time."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from biped_balance.cli import main, run_times

HELP_COMMANDS = ("reproduce", "strategies", "bound", "stepping", "validate", "robustness", "sweep", "tune")


@pytest.mark.parametrize(
    ("seconds", "text"),
    [
        (0.456, "0.46 s"),
        (3.0, "3.0 s"),
        (9.94, "9.9 s"),
        (9.96, "10 s"),
        (30.4, "30 s"),
        (89.4, "89 s"),
        (90.0, "1.5 min"),
        (152.0, "2.5 min"),
        (725.0, "12 min"),
    ],
)
def test_two_significant_figures_seconds_under_90_then_minutes(seconds: float, text: str) -> None:
    assert run_times.format_seconds(seconds) == text


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_a_run_time_must_be_finite_and_positive(bad: float) -> None:
    with pytest.raises(ValueError, match="finite and > 0"):
        run_times.format_seconds(bad)


def _table(tmp_path: Path, commands: object) -> Path:
    path = tmp_path / "run_times.json"
    path.write_text(json.dumps({"commands": commands}))
    return path


def test_note_names_the_command_line_time_machine_load_and_caches(tmp_path: Path) -> None:
    entry = {"command": "biped-balance bound --out bound-output", "wall_s": 152.0, "machine": "CPU X, 4 cores"}
    path = _table(tmp_path, {"bound": {**entry, "date": "2026-01-02", "load": 3.14, "caches": "warm"}})
    assert run_times.note("bound", path) == (
        "Run time: `biped-balance bound --out bound-output` took 2.5 min "
        "(CPU X, 4 cores, 2026-01-02, load 3.1, warm caches; benchmarks/commands.py)."
    )
    assert run_times.note("design", path) is None


@pytest.mark.parametrize("content", ["", "{not json", "[1, 2]", '{"commands": 3}', '{"commands": {"bound": {}}}'])
def test_a_missing_or_broken_table_gives_no_note(tmp_path: Path, content: str) -> None:
    path = tmp_path / "run_times.json"
    path.write_text(content)
    assert run_times.note("bound", path) is None
    assert run_times.note("bound", tmp_path / "absent.json") is None


def test_the_packaged_table_covers_the_long_commands() -> None:
    assert set(HELP_COMMANDS) <= set(run_times.table())


@pytest.mark.parametrize("command", HELP_COMMANDS)
def test_long_commands_help_ends_with_the_measured_time(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    entry = run_times.table()[command]
    help_text = " ".join(capsys.readouterr().out.split())  # argparse wraps the note
    assert help_text.endswith(run_times.note(command) or "(no note)")
    assert f"took {run_times.format_seconds(entry['wall_s'])} (" in help_text


@pytest.mark.parametrize("argv", [["design", "--help"], ["--help"], ["robot", "import", "--help"]])
def test_other_help_states_no_time(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(argv)
    assert "Run time:" not in capsys.readouterr().out


def test_building_the_parser_does_not_read_the_table() -> None:
    script = (
        "from biped_balance.cli import parser, run_times\n"
        "parser()\n"
        "assert run_times.table.cache_info().currsize == 0\n"
        "print('lazy')\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "lazy"

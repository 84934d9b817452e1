"""The run times stated in the README and the docs are the recorded ones (benchmarks/stated_times.py)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _module(name: str) -> ModuleType:
    """A script of ``benchmarks/`` imported as a module (registered, so its dataclasses resolve)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name.split('_', 1)[1]}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


stated = _module("bench_stated_times")
bench = _module("bench_commands")
RECORDING = stated.load()


def _entry(name: str, wall: float, line: str, *, load: float = 1.0) -> dict:
    context = {"machine": "CPU X", "cores": 4, "date": "2026-01-02 03:04 UTC", "load_max": load, "caches": "warm"}
    return {"command": line, "also": [], "wall_s": wall, "context": context}


FAKE = {
    "strategies": _entry("strategies", 9.94, "biped-balance strategies --out strategies-output"),
    "bound": _entry("bound", 152.0, "biped-balance bound --out bound-output", load=3.14),
}


@pytest.mark.parametrize("page", stated.pages(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_page_states_the_recorded_times(page: Path) -> None:
    rel = page.relative_to(ROOT).as_posix()
    text = page.read_text(encoding="utf-8")
    new, problems = stated.rewrite(text, rel, RECORDING)
    assert [str(p) for p in problems] == []
    assert new == text, f"{rel}: run python benchmarks/stated_times.py"


def test_the_pages_state_the_long_commands_times() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    cli = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    for name in ("strategies", "bound", "stepping", "validate", "robustness", "sweep", "tune", "reproduce"):
        line = RECORDING[name]["command"]
        for text in (readme, cli):
            row = next(r for r in text.splitlines() if r.startswith(line + " ") and "#" in r)
            assert f"~{stated.format_seconds(RECORDING[name]['wall_s'])})" in row, row


def test_the_recording_is_of_todays_command_lines() -> None:
    for name, entry in RECORDING.items():
        command = bench.BY_NAME[name]
        assert entry["command"] == command.line
        assert entry["also"] == list(command.also)
        assert entry["exit_code"] == 0 and entry["wall_s"] > 0
        assert {"machine", "cores", "date", "load_before", "load_after", "caches", "versions"} <= set(entry["context"])


def test_the_packaged_help_table_is_the_recordings() -> None:
    shipped = json.loads((ROOT / "src" / "biped_balance" / "data" / "run_times.json").read_text(encoding="utf-8"))
    assert shipped == bench.packaged({"commands": RECORDING})


def test_rewrite_fills_markers_command_lines_and_the_provenance() -> None:
    page = "\n".join(
        [
            "`strategies` (about <!-- time:strategies -->35 s<!-- /time -->) and",
            "Run times: <!-- times -->by hand<!-- /times -->.",
            "```bash",
            "biped-balance bound --out bound-output      # the bound (~6 min)",
            "```",
        ]
    )
    new, problems = stated.rewrite(page, "README.md", FAKE)
    assert problems == []
    rows = new.split("\n")
    assert rows[0] == "`strategies` (about <!-- time:strategies -->9.9 s<!-- /time -->) and"
    assert rows[1] == (
        "Run times: <!-- times -->measured by `benchmarks/commands.py` on CPU X, 4 cores, 2026-01-02, "
        "load average 1-3.1, warm caches<!-- /times -->."
    )
    assert rows[3] == "biped-balance bound --out bound-output      # the bound (~2.5 min)"
    assert stated.rewrite(new, "README.md", FAKE) == (new, [])  # a fixed point


@pytest.mark.parametrize(
    ("row", "found"),
    [
        ("biped-balance strategies --out strategies-output   # search (35 s)", "35 s"),  # measured, but no ~
        ("biped-balance strategies --quick   # search (~35 s)", "35 s"),  # not a measured line
        ("python benchmarks/run.py   # 2-4 min", "2-4 min"),
    ],
)
def test_an_unmarked_time_on_a_command_line_is_a_problem(row: str, found: str) -> None:
    page = f"```bash\n{row}\n```\n"
    _, problems = stated.rewrite(page, "docs/other.md", FAKE)
    assert len(problems) == 1 and repr(found) in problems[0].message


@pytest.mark.parametrize(
    "prose", ["`strategies` (about 35 s) searches", "it takes 6 min on", "the sweep (2-4 min)", "a run ~1.5 minutes"]
)
def test_an_unmarked_time_in_checked_prose_is_a_problem(prose: str) -> None:
    _, problems = stated.rewrite(prose, "docs/cli.md", FAKE)
    assert len(problems) == 1 and "unmarked time" in problems[0].message


@pytest.mark.parametrize(
    "text",
    [
        "biped-balance simulate     # 1 N·s push, combined LQR on NAO's limits: recovers",
        "`--duration` (default 3 s), `--dt`, held 10 ms, R = 1e-11 I, ~1e7 N·m/rad",
        "```bash\nbiped-balance simulate --duration 10     # 1 N·s push at 0.33 m\n```",
        "829 s for two modes, against 544 s (a study's record, not a stated run time)",
        "a marker quoted in code, `<!-- time:NAME -->35 s<!-- /time -->`, is text",
    ],
)
def test_what_is_no_stated_run_time_is_left_alone(text: str) -> None:
    assert stated.rewrite(text, "docs/cli.md", FAKE) == (text, [])


def test_unknown_markers_and_missing_or_extra_provenance_are_problems() -> None:
    _, problems = stated.rewrite("x <!-- time:nope -->1 s<!-- /time -->", "a.md", FAKE)
    assert [p.message for p in problems] == ["time:nope: no such command in the recording"]
    _, problems = stated.rewrite("x <!-- time:bound -->1 s<!-- /time -->", "a.md", FAKE)
    assert "no provenance line" in problems[0].message
    two = "x <!-- time:bound -->1 s<!-- /time -->\n<!-- times -->a<!-- /times --> <!-- times -->b<!-- /times -->"
    assert "2 provenance line" in stated.rewrite(two, "a.md", FAKE)[1][0].message
    _, problems = stated.rewrite("Run times: <!-- times -->a<!-- /times -->", "a.md", FAKE)
    assert "states no measured time" in problems[0].message


def test_check_mode_exits_1_on_a_stale_page_and_writes_nothing(tmp_path: Path, monkeypatch, capsys) -> None:
    docs = tmp_path / "docs"
    docs.mkdir()
    page = "x (about <!-- time:bound -->6 min<!-- /time -->)\n\nRun times: <!-- times -->a<!-- /times -->.\n"
    (tmp_path / "README.md").write_text(page)
    recording = tmp_path / "commands.json"
    recording.write_text(json.dumps({"commands": FAKE}))
    monkeypatch.setattr(stated, "ROOT", tmp_path)
    monkeypatch.setattr(stated, "pages", lambda root=tmp_path: [tmp_path / "README.md"])
    assert stated.main(["--check", "--recording", str(recording)]) == 1
    assert (tmp_path / "README.md").read_text() == page
    assert "README.md: its stated times differ" in capsys.readouterr().out
    assert stated.main(["--recording", str(recording)]) == 0
    assert "<!-- time:bound -->2.5 min<!-- /time -->" in (tmp_path / "README.md").read_text()
    assert stated.main(["--check", "--recording", str(recording)]) == 0

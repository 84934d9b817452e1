"""benchmarks/commands.py: one run's timing and context, failures kept out, entries merged."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _module() -> ModuleType:
    name = "bench_commands"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / "commands.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


bench = _module()
OK = bench.Command("ok", "python -c print(1)", help=True)
FAILS = bench.Command("fails", "python -c raise(SystemExit(3))")
SLOW = bench.Command("slow", "python -c __import__('time').sleep(30)")


def test_a_run_is_timed_in_its_own_folder_with_the_load() -> None:
    run = bench.run_once(OK, cold=False, timeout=60)
    assert run["exit_code"] == 0 and run["tail"] == ["1"]
    assert run["wall_s"] > 0 and run["cpu_s"] >= 0
    assert run["load_before"] >= 0 and run["load_after"] >= 0


def test_a_failing_or_overlong_run_says_so() -> None:
    assert bench.run_once(FAILS, cold=False, timeout=60)["exit_code"] == 3
    slow = bench.run_once(SLOW, cold=False, timeout=0.5)
    assert slow["exit_code"] == -9 and slow["wall_s"] < 20


def test_cold_runs_get_a_fresh_numba_cache() -> None:
    probe = bench.Command("probe", "python -c print(__import__('os').environ.get('NUMBA_CACHE_DIR'))")
    assert bench.run_once(probe, cold=True, timeout=60)["tail"][0].endswith("numba-cache")


def test_an_entry_is_the_best_run_with_its_context(tmp_path: Path) -> None:
    with bench.tqdm(total=3, disable=True) as bar:
        entry = bench.measure(OK, repeat=2, cold=False, warmup=True, timeout=60, bar=bar)
    assert entry["exit_code"] == 0 and len(entry["runs"]) == 2 and entry["wall_s"] == min(entry["runs"])
    assert entry["command"] == OK.line and entry["help"] is True
    ctx = entry["context"]
    assert ctx["caches"] == "warm" and ctx["cores"] >= 1 and ctx["machine"]
    assert ctx["versions"]["python"] == ".".join(map(str, sys.version_info[:3]))
    assert ctx["load_max"] >= max(ctx["load_before"], ctx["load_after"]) - 1e-9
    with bench.tqdm(total=1, disable=True) as bar:
        assert (
            bench.measure(OK, repeat=1, cold=False, warmup=False, timeout=60, bar=bar)["context"]["caches"]
            == "as found"
        )


def test_main_records_the_run_keeps_the_others_and_leaves_out_a_failure(tmp_path: Path, monkeypatch) -> None:
    out, table = tmp_path / "commands.json", tmp_path / "run_times.json"
    earlier = {"command": FAILS.line, "wall_s": 5.0, "context": {}}
    out.write_text(json.dumps({"commands": {"fails": earlier}}))
    monkeypatch.setattr(bench, "COMMANDS", (OK, FAILS))
    monkeypatch.setattr(bench, "BY_NAME", {"ok": OK, "fails": FAILS})
    code = bench.main(["--only", "ok,fails", "--no-warmup", "--out", str(out), "--packaged", str(table)])
    assert code == 1  # a command failed
    recorded = json.loads(out.read_text())["commands"]
    assert list(recorded) == ["ok", "fails"] and recorded["fails"] == earlier  # the failure replaced nothing
    assert recorded["ok"]["exit_code"] == 0
    shipped = json.loads(table.read_text())["commands"]
    assert list(shipped) == ["ok"] and shipped["ok"]["command"] == OK.line


@pytest.mark.parametrize("argv", [["--only", "nope"], ["--only", ","], ["--repeat", "0"], ["--timeout", "0"]])
def test_bad_options_are_one_line_and_exit_2(argv: list[str], tmp_path: Path, capsys) -> None:
    out = tmp_path / "commands.json"
    assert bench.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("commands.py: error:")
    assert not out.exists()


def test_the_default_selection_leaves_out_the_test_suite_and_the_site() -> None:
    names = [c.name for c in bench.selection(None)]
    assert "tests" not in names and "docs" not in names and "bound" in names

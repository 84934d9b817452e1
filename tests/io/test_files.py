"""Atomic writes keep the old file on failure and leave no temporary files; the output rules and folders."""

import json
from pathlib import Path

import pytest

from biped_balance.io.files import atomic_write_bytes, write_csv, write_json


def test_failed_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "results.json"
    write_json(target, {"a": 1})
    with pytest.raises(TypeError):
        atomic_write_bytes(target, "not bytes")  # type: ignore[arg-type]
    assert json.loads(target.read_text()) == {"a": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]


def test_json_and_csv(tmp_path):
    write_json(tmp_path / "x.json", {"nan": float("nan"), "t": (1, 2)})
    assert json.loads((tmp_path / "x.json").read_text()) == {"nan": None, "t": [1, 2]}
    write_csv(tmp_path / "x.csv", ["a", "b"], [[0.1, None], [2, "s"]])
    assert (tmp_path / "x.csv").read_text() == "a,b\n0.1,\n2,s\n"


def test_output_folder_moves_a_complete_run_into_place(tmp_path):
    from biped_balance.io.files import output_folder

    with output_folder(tmp_path / "run") as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".run.") and tmp.name.endswith(".partial")
        (tmp / "a.json").write_text("{}\n")
        assert not (tmp_path / "run").exists()  # nothing at the target before the run is complete
    assert [p.name for p in tmp_path.iterdir()] == ["run"] and (tmp_path / "run" / "a.json").read_text() == "{}\n"


@pytest.mark.parametrize("error", [KeyboardInterrupt, RuntimeError])
def test_an_interrupted_or_failed_run_leaves_the_earlier_folder_and_no_partial_one(tmp_path, error):
    from biped_balance.io.files import output_folder

    earlier = tmp_path / "run"
    earlier.mkdir()
    (earlier / "old.json").write_text("old\n")
    mtime = (earlier / "old.json").stat().st_mtime_ns
    with pytest.raises(error), output_folder(earlier, force=True) as tmp:
        (tmp / "new.json").write_text("new\n")
        raise error
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    assert [p.name for p in earlier.iterdir()] == ["old.json"] and (earlier / "old.json").stat().st_mtime_ns == mtime


def test_force_replaces_the_whole_earlier_folder(tmp_path):
    from biped_balance.io.files import output_folder

    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "stale.png").write_text("x")
    with output_folder(tmp_path / "run", force=True) as tmp:
        (tmp / "new.json").write_text("new\n")
    assert [p.name for p in tmp_path.iterdir()] == ["run"] and [p.name for p in (tmp_path / "run").iterdir()] == [
        "new.json"
    ]


def test_a_folder_filled_meanwhile_is_not_replaced_without_force(tmp_path):
    from biped_balance.io.files import OutputConflict, output_folder

    with pytest.raises(OutputConflict, match="--force replaces it"), output_folder(tmp_path / "run") as tmp:
        (tmp / "new.json").write_text("new\n")
        (tmp_path / "run").mkdir()
        (tmp_path / "run" / "other.json").write_text("another run's\n")
    assert [p.name for p in tmp_path.iterdir()] == ["run"] and [p.name for p in (tmp_path / "run").iterdir()] == [
        "other.json"
    ]


@pytest.mark.parametrize(
    ("text", "folder", "needle"),
    [
        ("", True, "is empty"),
        ("-", False, "is not stdout"),
        ("file/x", True, "'file' is a file, not a directory"),
        ("file", True, "is a file, not a directory"),
        ("dir", False, "is a directory"),
        ("file", False, "exists; --force replaces it"),
        ("dir", True, "holds files of an earlier run; --force replaces it"),
    ],
)
def test_check_output_refusals(tmp_path, monkeypatch, text, folder, needle):
    from biped_balance.io.files import OutputConflict, check_output

    monkeypatch.chdir(tmp_path)
    (tmp_path / "file").write_text("x")
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir" / "a").write_text("x")
    with pytest.raises(OutputConflict, match=r"^--out ") as info:
        check_output(text, folder=folder)
    assert needle in str(info.value)


def test_check_output_allows_new_empty_and_forced_outputs_never_an_input(tmp_path, monkeypatch):
    from biped_balance.io.files import OutputConflict, check_output

    monkeypatch.chdir(tmp_path)
    (tmp_path / "empty").mkdir()
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "in.toml").write_text("x")
    assert check_output("new/run", folder=True) == Path("new/run")
    assert check_output("empty", folder=True) == Path("empty")
    assert check_output("run", folder=True, force=True) == Path("run")
    with pytest.raises(OutputConflict, match="holds the input"):
        check_output("run", folder=True, force=True, inputs=["run/in.toml"])
    with pytest.raises(OutputConflict, match="is the input"):
        check_output("./run/in.toml", folder=False, force=True, inputs=["run/in.toml"])
    with pytest.raises(OutputConflict, match="current or home folder"):
        check_output(str(tmp_path.parent), folder=True, force=True)

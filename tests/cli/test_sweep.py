"""``biped-balance sweep``: end to end, resume on rerun, and one-line errors with exit code 2."""

from __future__ import annotations

import pytest

from biped_balance.cli import main

SPEC = """
name = "cli"
metrics = ["return_time", "push_forward"]
chunk_size = 2
[trial]
duration = 1.0
dt = 0.005
push_grid = 3
push_refine = 2
[axes.lc_ratio]
linspace = [0.3, 0.6, 3]
marks = [0.381966]
"""


def test_sweep_runs_writes_and_resumes(tmp_path, capsys):
    spec = tmp_path / "cli.toml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "3 of 3 points" in text and "2 computed, 0 already done" in text
    for name in ("spec.json", "results.csv", "summary.md", "return_time.png", "push_forward.png"):
        assert (out / name).is_file(), name
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 2  # a rerun must say --resume
    err = capsys.readouterr().err
    assert "already holds this sweep (2 of 2 chunks finished); pass --resume" in err and err.count("\n") == 1
    assert main(["sweep", str(spec), "--out", str(out), "--quiet", "--resume"]) == 0
    assert "0 computed, 2 already done" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("spec_text", "extra", "message"),
    [
        ("preset = 'x'\n", [], "preset must be one of"),
        (SPEC, ["--executor", "slurm"], "invalid choice"),
        (SPEC, ["--scheduler", "tcp://h:1"], "needs --executor dask"),
        (SPEC, ["--executor", "dask", "--workers", "0"], "--workers: must be >= 1"),
    ],
)
def test_sweep_usage_errors(tmp_path, capsys, spec_text, extra, message):
    spec = tmp_path / "s.toml"
    spec.write_text(spec_text)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--quiet", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_missing_spec_file(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "none.toml")]) == 2
    assert "cannot read spec" in capsys.readouterr().err


def test_unreachable_scheduler_and_bad_out(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    assert (
        main(["sweep", str(spec), "--executor", "dask", "--scheduler", "notanaddress", "--out", str(tmp_path / "o")])
        == 2
    )
    err = capsys.readouterr().err
    assert "cannot connect to the Dask scheduler" in err and err.count("\n") == 1
    assert main(["sweep", str(spec), "--out", "/proc/forbidden/x"]) == 2
    assert "cannot use output folder" in capsys.readouterr().err
    assert main(["tune", "--seed", str(2**32), "--out", str(tmp_path / "t")]) == 2
    assert "0 <= value < 4294967296" in capsys.readouterr().err


def test_a_spec_without_axes_is_one_point(tmp_path, capsys):
    spec = tmp_path / "one.toml"
    spec.write_text('metrics = ["return_time"]\n[trial]\nduration = 1.0\ndt = 0.005\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert "1 of 1 points" in capsys.readouterr().out


def test_an_output_path_that_cannot_be_created_is_one_line(tmp_path, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    assert main(["simulate", "--out", str(blocker / "run.csv"), "--duration", "0.1"]) == 2
    err = capsys.readouterr().err
    assert f"{str(blocker)!r} is a file, not a directory" in err and err.count("\n") == 1  # before simulating


@pytest.mark.parametrize("missing", ["pyarrow", "pandas"])
def test_without_the_sweep_extra_the_error_names_it(tmp_path, capsys, monkeypatch, missing):
    import sys

    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    monkeypatch.setitem(sys.modules, missing, None)  # import fails as if not installed
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "biped-balance[sweep]" in err and missing in err and err.count("\n") == 1

"""``biped-balance bound``: one-line errors with exit code 2, and a coarse run writing its outputs."""

from __future__ import annotations

import json

import pytest

from biped_balance.cli import main


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--modes", "knee"], "--modes"),
        (["--heights", "0.3,x"], "--heights"),
        (["--heights", "2.0"], "--heights"),
        (["--dt", "-0.01"], "--dt"),
        (["--substeps", "0"], "--substeps"),
        (["--jobs", "3"], "--jobs"),
        (["--jobs", "0"], "--jobs"),
        (["--horizon", "0.015"], "horizon"),
        (["--torque-limit", "0"], "--torque-limit"),
        (["--mu", "nan"], "--mu"),
        (["--param", "m1=-1"], "m1"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, argv, needle) -> None:
    code = main(["bound", "--out", str(tmp_path / "b"), "--quiet", *argv])
    _out, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err
    assert not (tmp_path / "b").exists()


def test_out_that_is_a_file_is_refused(capsys, tmp_path) -> None:
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["bound", "--out", str(target), "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err


def test_coarse_run_writes_json_and_markdown(capsys, tmp_path) -> None:
    pytest.importorskip("casadi")
    out = tmp_path / "b"
    argv = ["bound", "--out", str(out), "--modes", "ankle", "--horizon", "1", "--dt", "0.02", "--substeps", "2"]
    code = main([*argv, "--no-animation", "--no-jit", "--quiet"])
    assert code == 0, capsys.readouterr().err
    data = json.loads((out / "bound.json").read_text())
    records = data["records"]
    assert [(r["mode"], r["direction"]) for r in records] == [("ankle", "forward"), ("ankle", "backward")]
    assert data["settings"]["resim_dt"] == pytest.approx(0.01, rel=1e-12)
    for r in records:
        assert {"mode", "direction", "height", "impulse", "bracket", "active", "verified"} <= set(r)
        assert r["bracket"][0] == r["impulse"] < r["bracket"][1]
        # the bound is the largest impulse whose own re-simulation survives and follows the optimiser
        assert r["verified"] and r["margins"]["event"] == "none" and r["margins"]["deviation"] < 1e-2
    # the toe is twice the heel: forward about twice backward
    assert 1.5 < records[0]["impulse"] / records[1]["impulse"] < 2.5
    assert "capture point" in (out / "bound.md").read_text()
    assert (out / "bound-ankle-forward.png").exists()

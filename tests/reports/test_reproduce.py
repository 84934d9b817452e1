"""The reproduction end to end on a short configuration."""

import csv
import json

from biped_balance.cli import main
from biped_balance.reports.reproduce import CSV_COLUMNS, ReproduceConfig, render, run, write


def test_reproduce_writes_everything(tmp_path):
    cfg = ReproduceConfig(duration=15.0, dt=0.01, r_values=(1e-11, 1e-3, 10.0), coulomb_values=(0.0, 0.05))
    result = run(config=cfg, progress=False)
    assert not any(tmp_path.iterdir())  # run computes, write writes
    paths = write(result, tmp_path)
    assert {p.name for p in paths} == {p.name for p in tmp_path.iterdir()}
    names = {p.name for p in tmp_path.iterdir()}
    for fig in (
        "fig2_paper-mid_lower",
        "fig3_paper-golden_lower",
        "fig4_paper-mid_upper",
        "fig5_paper-golden_upper",
        "r_sweep_paper",
        "r_sweep_physical",
    ):
        assert f"{fig}.png" in names and f"{fig}.svg" in names
    assert {"results.json", "results.csv", "report.md"} <= names
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["rows"]) == 28 and len(data["r_sweep"]) == 6
    with (tmp_path / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS and len(rows) == 28
    report = (tmp_path / "report.md").read_text()
    assert report == render(result)
    assert all(c.verdict in ("reproduced", "not reproduced") for c in result.claims)
    assert report.count("reproduced**") == len(result.claims)
    assert [c["verdict"] for c in data["claims"]] == [c.verdict for c in result.claims]
    assert data["figures"] == list(result.figures) and len(result.figures) == 12
    # the MuJoCo summary: typed in the result, its as_dict in the JSON, its section in the report
    assert data["validation"] == (
        None if result.validation is None else json.loads(json.dumps(result.validation.as_dict()))
    )
    assert "## Validation in MuJoCo" in report
    # the linear printed-model run is exact, so its return time equals the linear theory's
    row = next(r for r in data["rows"] if (r["figure"], r["variant"], r["plant"]) == (2, "paper", "linear"))
    assert row["return_time"] is not None and row["spectral_abscissa"] < 0


def test_reproduce_cli_rejects_a_file_as_directory(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["reproduce", "--out", str(blocker), "--quiet"]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert blocker.read_text() == "x"

"""``tune`` report on synthetic candidates (no search): the verdicts, cells and tune.json follow the numbers."""

import json

from biped_balance.io.designs import load_design
from biped_balance.reports import tune as report
from biped_balance.studies.sweep.tune import Candidate, Generation, TuneResult, TuneSettings, design_of, paper_knobs


def synthetic() -> report.TuneReport:
    settings = TuneSettings(generations=2, popsize=1)
    knobs = {"q1": 2.0, "q2": 1.0, "q3": 1.0, "q4": 1.0, "r": 0.5, "kp": 20.0, "kd": 2.0}
    metrics = {"push_forward": 1.25, "push_backward": 0.75, "event": "recovered", "error": "", "point": 0}
    best = Candidate(knobs, metrics, -0.75, True, "")
    golden = Candidate({**paper_knobs(), **report.PAPER_PD}, {**metrics, "push_backward": 0.5}, -0.5, True, "")
    robot = Candidate(dict(report.PAPER_PD), {**metrics, "push_backward": 0.9}, 1000.2, False, "spectral abscissa")
    history = (Generation(1, -0.6, 16), Generation(2, -0.75, 32))
    result = TuneResult(best, None, history, 32, 1.5, settings)
    return report.TuneReport(
        result=result,
        paper_golden=golden,
        paper_on_robot=robot,
        best_design=design_of(settings, knobs, name="tuned"),
        paper_design=design_of(settings, golden.knobs, name="paper"),
    )


def test_render_and_write(tmp_path):
    rep = synthetic()
    text = report.render(rep)
    assert "32 designs evaluated in 1.5 s." in text
    assert "| objective | 0.75 | 0.5 | infeasible (spectral abscissa) |" in text
    assert "| push_backward | 0.75 | 0.5 | 0.9 |" in text
    assert "| basin_area | — | — | — |" in text  # not measured
    assert "The tuned design beats the paper's on the golden-section robot (0.75 vs 0.5)." in text
    assert "on the same robot" not in text  # the paper's design is infeasible there: no verdict
    paths = report.write(rep, tmp_path / "out")
    names = {p.name for p in paths}
    assert {"tune.json", "tune.md", "best-design.json", "paper-design.json", "convergence.png"} <= names
    summary = json.loads((tmp_path / "out" / "tune.json").read_text())
    assert summary["history"] == [
        {"generation": 1, "best_objective": -0.6, "evaluations": 16},
        {"generation": 2, "best_objective": -0.75, "evaluations": 32},
    ]
    assert summary["best"]["objective"] == 0.75 and summary["paper_on_robot"]["objective"] is None
    assert load_design(tmp_path / "out" / "best-design.json").name == "tuned"
    assert (tmp_path / "out" / "tune.md").read_text() == text

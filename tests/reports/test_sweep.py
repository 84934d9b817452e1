"""``sweep`` report on a synthetic table (no kernel): best points, summary numbers, the three figure kinds."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from numpy.testing import assert_allclose

from biped_balance.reports import sweep as report
from biped_balance.studies.sweep.parse import parse_spec
from biped_balance.studies.sweep.runner import SweepRun
from biped_balance.studies.sweep.sampling import points

AXES = {
    "maps": {
        "kp": {"linspace": [10.0, 30.0, 3]},
        "r": {"logspace": [0.01, 1.0, 3]},
        "strategy": {"values": ["combined", "lqr+pd"]},
    },
    "lines": {
        "lc_ratio": {"linspace": [0.2, 0.8, 4], "marks": [0.381966]},
        "strategy": {"values": ["combined", "ankle"]},
    },
    "scatter": {"q1": {"sample": [0.1, 10.0], "log": True}},
}


def synthetic(kind: str, tmp_path: Path) -> report.SweepReport:
    extra = {"sampling": {"n": 8}} if kind == "scatter" else {}
    spec = parse_spec({"metrics": ["return_time", "push_forward", "event"], "axes": AXES[kind], **extra})
    frame = pd.DataFrame(points(spec))
    frame.insert(0, "point", range(len(frame)))
    x = frame[next(iter(AXES[kind]))].to_numpy(dtype=float)
    frame["return_time"] = 1.0 + (x - x.mean()) ** 2  # best (lowest) at the middle
    frame["push_forward"] = x  # best (highest) at the top
    frame.loc[0, "push_forward"] = np.nan
    frame["event"] = ["recovered"] * (len(frame) - 1) + ["fall"]
    frame["error"] = ""
    run = SweepRun(folder=tmp_path, frame=frame, skipped=1, computed=2, failed={}, elapsed=0.5)
    return report.SweepReport(spec, run, report.best_points(spec, frame))


@pytest.mark.parametrize("kind", list(AXES))
def test_best_points_render_and_figures(kind, tmp_path):
    rep = synthetic(kind, tmp_path)
    frame = rep.run.frame
    best = {b.metric: b for b in rep.best}
    i = int(np.nanargmax(frame["push_forward"]))
    assert best["push_forward"].value == frame["push_forward"][i]
    assert dict(best["push_forward"].at) == {a.name: frame[a.name][i] for a in rep.spec.axes}
    assert best["return_time"].value == frame["return_time"].min()
    text = report.render(rep)
    assert f"{len(frame)} of {rep.spec.n_points} points; 0 with errors; chunks: 2 computed, 1 already done" in text
    pf = frame["push_forward"]
    assert f"| push_forward | {pf.min():.4g} | {pf.median():.4g} | {pf.max():.4g} |" in text
    assert "Nominal-trial outcomes: recovered " in text and "fall 1" in text
    for metric in ("return_time", "push_forward"):
        fig = report.plot_metric(rep.spec, frame, metric)
        assert isinstance(fig, Figure)
        panels = [a for a in fig.axes if a.get_label() != "<colorbar>"]
        assert len(panels) == (2 if kind == "maps" else 1)
    paths = report.write(rep, tmp_path)
    assert {p.name for p in paths} == {"results.csv", "summary.md", "return_time.png", "push_forward.png"}
    assert (tmp_path / "summary.md").read_text() == text
    back = pd.read_csv(tmp_path / "results.csv")
    assert list(back.columns) == list(frame.columns) and len(back) == len(frame)
    for col in ("return_time", "push_forward"):
        assert_allclose(back[col], frame[col], rtol=1e-15, atol=0)  # NaN where NaN


def test_a_metric_without_finite_values_shows_dashes_and_no_figure(tmp_path):
    rep = synthetic("lines", tmp_path)
    rep.run.frame["push_forward"] = np.nan
    rep = report.SweepReport(rep.spec, rep.run, report.best_points(rep.spec, rep.run.frame))
    assert "| push_forward | — | — | — | — |" in report.render(rep)
    assert "push_forward.png" not in {p.name for p in report.write(rep, tmp_path)}

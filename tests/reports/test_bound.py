"""reports/bound: run -> frozen result, render -> markdown, write -> files (coarse grid)."""

from __future__ import annotations

import dataclasses
import json

import pytest

pytest.importorskip("casadi")

from biped_balance.model.params import ParameterError, preset
from biped_balance.reports import bound
from biped_balance.studies.bound.recovery_model import OcpSettings
from biped_balance.studies.bound.study import BoundSettings, rigid_body_capture_limit

NAO = preset("nao")


@pytest.fixture(scope="module")
def result() -> bound.BoundResult:
    settings = BoundSettings(ocp=OcpSettings(horizon=1.0, dt=0.02, substeps=2, jit=False), resim_dt=0.01, tol=0.02)
    return bound.run(NAO, modes=("ankle",), settings=settings, progress=False)


def test_result_is_frozen_and_decomposed(result) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.seconds = 0.0  # type: ignore[misc]
    fwd, back = result.decomposition
    assert fwd.nonlinear == result.record("ankle", "forward").impulse
    assert back.nonlinear == result.record("ankle", "backward").impulse
    trunk = NAO.l1 + NAO.lc2
    foot = result.settings.ocp.criteria.foot
    assert (fwd.rigid_body, back.rigid_body) == rigid_body_capture_limit(NAO, foot, height=trunk)
    # The toe is twice the heel: the linear estimates are in that ratio, the bound close to it.
    assert fwd.point_mass == pytest.approx(2 * back.point_mass, rel=1e-12)
    assert 1.5 < fwd.nonlinear / back.nonlinear < 2.5


def test_render_and_write(result, tmp_path) -> None:
    text = bound.render(result)
    assert "| ankle | forward |" in text and "capture point" in text
    paths = bound.write(result, tmp_path, animation=False)
    data = json.loads((tmp_path / "bound.json").read_text())
    assert len(data["records"]) == 2 and data["records"][0]["active"][0]["name"] == "tip-toe"
    assert (tmp_path / "bound.md").read_text() == text
    assert {p.name for p in paths} >= {"bound.json", "bound.md", "bound-ankle-forward.png", "bound-ankle-backward.svg"}


def test_bad_mode() -> None:
    with pytest.raises(ParameterError, match="mode"):
        bound.run(NAO, modes=("knee",), progress=False)


def test_two_processes_give_the_same_records_in_the_same_order(result) -> None:
    # The directions share no warm start: searched in two processes, every record is bit-identical.
    two = bound.run(NAO, modes=("ankle",), settings=result.settings, progress=False, jobs=2)
    assert [(r.mode, r.direction) for r in two.records] == [(r.mode, r.direction) for r in result.records]
    for a, b in zip(result.records, two.records, strict=True):
        assert repr((a.impulse, a.bracket, a.optimum, a.solves)) == repr((b.impulse, b.bracket, b.optimum, b.solves))
        assert a.solution.control.tolist() == b.solution.control.tolist()
    assert two.decomposition == result.decomposition


def test_jobs_is_one_or_two() -> None:
    with pytest.raises(ParameterError, match="jobs must be 1 or 2"):
        bound.run(NAO, modes=("ankle",), progress=False, jobs=3)

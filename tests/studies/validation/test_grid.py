"""The validation's push grid: a trial's outcome, a row's sources, the confusion tables."""

import numpy as np
import pytest

pytest.importorskip("mujoco")

from biped_balance.model.events import Event
from biped_balance.sim.kernel import BatchMetrics
from biped_balance.studies.validation.grid import GridRow, TrialResult, confusion


def _trial(falls):
    return TrialResult(
        falls=falls, event="slip" if falls else "none", event_time=None, return_time=None, peak_torque=[1.0, 2.0]
    )


def _row(linear, nonlinear, twin, nao):
    return GridRow("combined", 1.0, _trial(linear), _trial(nonlinear), _trial(twin), _trial(nao))


def test_a_batch_member_becomes_a_trial_result_with_none_for_what_did_not_happen():
    batch = BatchMetrics(
        event=np.array([0, int(Event.SLIP)]),
        event_time=np.array([np.nan, 0.25]),
        return_time=np.array([0.75, np.nan]),
        peak_torque=np.array([[1.0, -2.0], [3.0, 4.0]]),
    )
    ok, slipped = TrialResult.of_batch(batch, 0), TrialResult.of_batch(batch, 1)
    assert (ok.falls, ok.event, ok.event_time, ok.return_time) == (False, "none", None, 0.75)
    assert (slipped.falls, slipped.event, slipped.event_time, slipped.return_time) == (True, "slip", 0.25, None)
    assert slipped.peak_torque == [3.0, 4.0]


def test_the_nao_fields_are_in_the_json_only_on_nao():
    assert set(_trial(False).as_dict()) == {"falls", "event", "event_time", "return_time", "peak_torque"}
    nao = TrialResult(False, "none", None, 1.0, [0.0, 0.0], peak_knee=0.1, peak_foot_pitch=0.0)
    assert nao.as_dict()["peak_knee"] == 0.1 and nao.as_dict()["peak_foot_pitch"] == 0.0


def test_a_row_names_its_sources():
    row = _row(True, False, True, False)
    assert [row.source(k).falls for k in ("linear", "nonlinear", "twin", "nao")] == [True, False, True, False]
    assert list(row.as_dict()) == ["strategy", "impulse", "linear", "nonlinear", "twin", "nao"]
    with pytest.raises(KeyError):
        row.source("bullet")


def test_confusion_counts_every_pair_of_outcomes_once():
    rows = (
        _row(True, True, True, True),
        _row(True, True, False, True),
        _row(False, False, True, False),
        _row(False, False, False, False),
        _row(False, True, False, True),
    )
    c = confusion(rows, "nonlinear", "twin")
    assert dict(c.counts) == {
        "nonlinear_falls_twin_falls": 1,
        "nonlinear_falls_twin_stands": 2,
        "nonlinear_stands_twin_falls": 1,
        "nonlinear_stands_twin_stands": 1,
    }
    assert c.rows == 5 and c.agreement == pytest.approx(2 / 5)
    assert confusion(rows, "nonlinear", "nao").agreement == 1.0
    assert c.as_dict() == {"counts": dict(c.counts), "agreement": c.agreement, "rows": 5}

"""The page's logic without a browser: widgets -> configuration -> data sources."""

import numpy as np
import pytest
from bokeh.document import Document

from biped_balance.explore.compute import Explorer
from biped_balance.explore.page import Page


@pytest.fixture(scope="module")
def explorer():
    return Explorer()


def _page(explorer, query=None):
    return Page(Document(), query or {}, explorer)


def test_initial_state_from_the_query(explorer):
    page = _page(explorer, {"impulse": [b"0.5"], "strategy": [b"ankle"], "duration": [b"2"]})
    assert page.config.impulse == 0.5 and page.config.strategy == "ankle"
    assert page.widgets["impulse"].value == 0.5 and page.widgets["strategy"].value == "ankle"
    assert "ankle" in page.status.text and page.message.text == ""
    assert page.url.text == "strategy=ankle&impulse=0.5&duration=2"


def test_a_bad_link_is_reported_and_defaults_used(explorer):
    page = _page(explorer, {"impulse": [b"999"], "duration": [b"2"]})
    assert "impulse must lie in [0, 300]" in page.message.text
    assert page.config.impulse == 1.0


def test_moving_the_push_changes_the_plots_and_outcome(explorer):
    page = _page(explorer, {"duration": [b"2"]})
    q1_before = np.array(page.sources.traj.data["q1"])
    page.widgets["impulse"].value = 3.5  # what a slider drag sends
    q1_after = np.array(page.sources.traj.data["q1"])
    assert page.config.impulse == 3.5
    assert q1_before.shape != q1_after.shape or not np.allclose(q1_before, q1_after)
    assert page.last is not None and page.last.run.outcome != "recovered"
    assert all(span.visible for span in page.event_spans)
    assert "impulse=3.5" in page.url.text


def test_bad_typed_values_get_a_message_not_a_traceback(explorer):
    page = _page(explorer, {"duration": [b"2"]})
    before = page.config
    page.widgets["r"].value = "lots"
    assert "r must be a number" in page.message.text and page.config == before
    page.widgets["q_angle"].value = "-1"
    assert "q_angle must lie in" in page.message.text and page.config == before
    page.widgets["r"].value = "0.5"
    assert page.message.text == "" and page.config.r == 0.5


def test_robot_change_resets_mass_centres(explorer):
    page = _page(explorer, {"duration": [b"2"], "lc1_ratio": [b"0.4"]})
    page.widgets["robot"].value = "paper-golden"
    assert page.config.robot == "paper-golden" and page.config.lc1_ratio == 0.0


def test_csv_download_hands_over_the_library_csv(explorer):
    page = _page(explorer, {"duration": [b"1"]})
    page._send_csv()
    assert page.csv.text == page.last.run.csv()

"""The walking view's logic without a browser: address -> widgets -> walk -> data sources, and the push button."""

import pytest
from bokeh.document import Document

from biped_balance.explore.walk import WalkConfig, WalkExplorer
from biped_balance.explore.walk_page import WalkPage


@pytest.fixture(scope="module")
def walks():
    pytest.importorskip("mujoco")
    explorer = WalkExplorer()  # shared: the tests' 4-step walk runs once
    yield explorer
    explorer.close()


def _page(walks, query):
    return WalkPage(Document(), query, walks)


def test_the_link_gives_the_walk_and_the_push_button_re_runs_it(walks):
    page = _page(walks, {"steps": [b"4"], "push_step": [b"2"], "dv": [b"1.5"]})
    assert page.config == WalkConfig(steps=4, push_step=2, dv=1.5)
    assert page.widgets["steps"].value == 4 and page.widgets["dv"].value == 1.5
    assert "unpushed walk" in page.status.text and "did not fall" in page.status.text
    assert page.message.text == "" and page.busy.text == ""
    assert page.url.text == "steps=4&dv=1.5&push_step=2"
    assert len(page.src["soles"].data["xs"]) == 7 and len(page.src["landings"].data["x"]) == 5
    assert page.src["unpushed"].data["x"] == [] and page.src["fall"].data["x"] == []
    unpushed = page.last
    page.push_button._trigger_event(_click(page.push_button))  # what the browser's click sends
    assert page.config.pushed and page.url.text == "steps=4&pushed=1&dv=1.5&push_step=2"
    assert "pushed</b> forward, Δv 1.5 m/s at 45% of step 2" in page.status.text and "fell at" in page.status.text
    assert len(page.src["unpushed"].data["x"]) == unpushed.t.size  # the unpushed CoM path beside it
    assert len(page.src["fall"].data["x"]) == 1 and len(page.src["arrow"].data["x0"]) == 1
    assert page.spans[0].visible and page.spans[1].visible and page.spans[0].location < page.spans[1].location
    assert "fell at" in page.figures["top"].title.text
    page.clear_button._trigger_event(_click(page.clear_button))
    assert page.last is unpushed and "unpushed walk" in page.status.text  # from the cache
    assert not page.spans[1].visible and page.src["fall"].data["x"] == []


def test_bad_values_are_named_on_the_page(walks):
    page = _page(walks, {"steps": [b"4"], "push_step": [b"2"], "turn": [b"0.3"], "what": [b"1"]})
    assert "ignored 'what': unknown setting" in page.message.text and "turn must be within" in page.message.text
    assert page.message.render_as_text  # a value quoted from the link is never HTML
    assert page.config == WalkConfig(steps=4, push_step=2)
    page.change("dv", 9.0)
    assert page.message.text == "dv must lie in [0, 3] (got 9)" and page.config.dv == 0.3
    page.change("lateral", 0.06)
    page.change("width", 0.12)  # the feet would be 0.18 m apart
    assert "lateral must be within [-0.04, 0.04]" in page.message.text and page.config.width == 0.1


def _click(button):
    from bokeh.events import ButtonClick

    return ButtonClick(button)


def test_without_mujoco_the_page_says_so(monkeypatch):
    from biped_balance.explore import walk
    from biped_balance.mujoco.engine import EXTRA_HINT

    def no_mujoco(config, *, pushed=None):
        raise ImportError(EXTRA_HINT)

    monkeypatch.setattr(walk, "simulate_walk", no_mujoco)
    explorer = WalkExplorer()
    try:
        page = _page(explorer, {"steps": [b"2"], "push_step": [b"1"]})
    finally:
        explorer.close()
    assert page.message.text == EXTRA_HINT.splitlines()[0] and "not computed" in page.status.text
    assert page.busy.text == "" and page.src["soles"].data["xs"] == []


def test_the_adaptation_buttons_re_run_the_walk_adapted(walks):
    page = _page(walks, {"steps": [b"4"], "push_step": [b"2"]})
    assert page.widgets["adaptation"].labels == ["none", "location", "location+timing"]
    assert page.widgets["adaptation"].active == 0
    page.widgets["adaptation"].active = 1  # what the browser's click sets
    assert page.config.adaptation == "location" and "adaptation=location" in page.url.text
    assert page.last.result.spec == WalkConfig(steps=4).spec() and "did not fall" in page.status.text
    page.change("adaptation", "sideways")
    assert "adaptation must be one of none, location, location+timing" in page.message.text

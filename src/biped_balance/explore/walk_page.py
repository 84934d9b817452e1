"""The explorer's walking view at ``/walk``: NAO's MuJoCo walk from above and over time, and a push mid-walk.

:func:`build_walk` fills one Bokeh document (one browser tab) with a :class:`WalkPage`:
sliders for the walk (steps, step length, sideways step, turn, stance width), its online
adaptation (none, the footstep, or the footstep and the step time) and the
push (its direction, Δv, onset phase and step), a push button that re-runs the walk
with that push (and a button that clears it), the status line (fell or not), and three
figures: the footprints from above (planned soles, measured touch-downs, the CoM path
measured and planned, the CoP, the DCM, the push's arrow, the fall), and x and y over
time (CoM, CoP and DCM against the plan's support).  A walk takes seconds: it runs on
:class:`~biped_balance.explore.walk.WalkExplorer`'s worker thread, off the server's
event loop, the busy line counting the seconds meanwhile, and is drawn from a
next-tick callback; the unpushed walk is cached, so pushing and clearing re-run only
the pushed one (drawn beside the unpushed CoM path, in grey).  The state is in the
address (``/walk?pushed=1&dv=0.4``), read back by
:meth:`~biped_balance.explore.walk.WalkConfig.from_link`: a bad setting keeps its
default and is named in the message line.
"""

from __future__ import annotations

import html
import math
import time
from concurrent.futures import Future
from functools import partial
from typing import Any
from urllib.parse import quote

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, row
from bokeh.models import Button, ColumnDataSource, Div, RadioButtonGroup, Slider, Span
from bokeh.plotting import figure

from biped_balance.explore.client import url_div
from biped_balance.explore.config import ConfigError
from biped_balance.explore.walk import WALK_FIELDS, WalkConfig, WalkExplorer, WalkView
from biped_balance.mujoco.walk import PUSH_DIRECTIONS
from biped_balance.mujoco.walk_adapt import ADAPTATIONS

__all__ = ["LABELS", "WalkPage", "build_walk"]

LABELS = {
    "steps": "steps",
    "step_length": "step length (m, < 0 backward)",
    "lateral": "sideways step (m, + left)",
    "turn": "turn per step (rad, + left)",
    "width": "stance width (m)",
    "dv": "push Δv (m/s)",
    "phase": "push onset (fraction of single support)",
    "push_step": "pushed step",
}
"""Slider titles, by :class:`~biped_balance.explore.walk.WalkConfig` field (with units)."""
SIDE_COLOR = {"left": "#1f77b4", "right": "#ff7f0e"}
"""Footprint colours: left and right foot."""


def build_walk(doc: Document, *, explorer: WalkExplorer | None = None) -> WalkPage:
    """Fill ``doc`` with the walking view (its initial state from the request's query string).

    Parameters
    ----------
    doc : bokeh.document.Document
        The session's document (or a bare one: every change then computes before it returns).
    explorer : WalkExplorer or None, keyword-only
        Shared by the tabs (and its cache); None makes one for this page.

    Returns
    -------
    WalkPage
    """
    query: dict[str, Any] = {}
    context = getattr(doc, "session_context", None)
    if context is not None and context.request is not None:
        query = dict(context.request.arguments)
    return WalkPage(doc, query, explorer or WalkExplorer(), background=context is not None)


class WalkPage:
    """One browser tab of the walking view: widgets, data sources and the update logic.

    Parameters
    ----------
    doc : bokeh.document.Document
    query : mapping
        The request's query string; a bad setting keeps its default and is named in the message line.
    explorer : WalkExplorer
        Shared between tabs (its cache too).
    background : bool, keyword-only
        Compute on the explorer's thread and draw from a next-tick callback (a server
        session); False: every change computes before :meth:`change` returns.
    """

    def __init__(self, doc: Document, query: dict[str, Any], explorer: WalkExplorer, *, background: bool = False):
        self.doc, self.explorer, self.background = doc, explorer, background
        self.config, notices = WalkConfig.from_link(query)
        self.message = Div(
            text="", styles={"color": "#b00020", "font-weight": "bold"}, name="message", render_as_text=True
        )
        self.status = Div(text="", name="status", width=700)
        self.busy = Div(text="", name="busy", styles={"color": "#666666"})
        self.url = url_div()
        self.widgets = self._widgets()
        self.push_button = Button(label="push!", button_type="danger", name="push-button", width=120)
        self.clear_button = Button(label="clear push", name="clear-button", width=120)
        self.push_button.on_click(lambda: self.change("pushed", True))
        self.clear_button.on_click(lambda: self.change("pushed", False))
        columns: dict[str, tuple[str, ...]] = {
            "soles": ("xs", "ys", "color"),
            "landings": ("x", "y"),
            "paths": ("t", "com_x", "com_y", "plan_x", "plan_y", "cop_x", "cop_y"),
            "dcm": ("t", "x", "y", "plan_x", "plan_y"),
            "support": ("t", "x_lo", "x_hi", "y_lo", "y_hi"),
            "unpushed": ("x", "y"),
            "arrow": ("x0", "y0", "x1", "y1", "angle"),
            "fall": ("x", "y"),
        }
        self.src = {
            name: ColumnDataSource(data={c: [] for c in cols}, name=f"walk-{name}") for name, cols in columns.items()
        }
        self.figures = self._figures()
        self.last: WalkView | None = None
        self.unpushed: WalkView | None = None
        self._seq = 0
        self._running: Future[Any] | None = None
        self._futures: list[Future[WalkView]] = []
        self._closed = False
        self._timer: Any = None
        self._pending = False
        doc.on_session_destroyed(self._session_destroyed)
        self._notice = "ignored in the link (the defaults are used instead): " + "; ".join(notices) if notices else ""
        self.message.text = self._notice
        self.refresh()
        doc.title = "biped-balance explorer: walking"
        doc.add_root(self._layout())

    # --- widgets and figures --------------------------------------------------------------
    def _widgets(self) -> dict[str, Any]:
        c, w = self.config, {}
        for name, label in LABELS.items():
            rng = WALK_FIELDS[name]
            w[name] = Slider(title=label, start=rng.lo, end=rng.hi, step=rng.step, value=getattr(c, name), name=name)
            w[name].on_change("value_throttled", partial(self._slid, name))
        w["direction"] = RadioButtonGroup(
            labels=list(PUSH_DIRECTIONS), active=PUSH_DIRECTIONS.index(c.direction), name="direction"
        )
        w["direction"].on_change("active", lambda a, o, n: self.change("direction", PUSH_DIRECTIONS[n]))
        w["adaptation"] = RadioButtonGroup(
            labels=list(ADAPTATIONS), active=ADAPTATIONS.index(c.adaptation), name="adaptation"
        )
        w["adaptation"].on_change("active", lambda a, o, n: self.change("adaptation", ADAPTATIONS[n]))
        return w

    def _slid(self, name: str, attr: str, old: Any, new: Any) -> None:
        self.change(name, new)

    def _figures(self) -> dict[str, Any]:
        s = self.src
        top = figure(
            title="footprints from above (x forward, y left)",
            width=900,
            height=380,
            match_aspect=True,
            x_axis_label="x, m",
            y_axis_label="y, m",
            name="walk-top",
        )
        top.patches("xs", "ys", source=s["soles"], fill_color="color", fill_alpha=0.15, line_color="color")
        top.line("x", "y", source=s["unpushed"], color="#aaaaaa", line_width=3, legend_label="CoM, unpushed walk")
        top.line("plan_x", "plan_y", source=s["paths"], color="black", line_dash="dashed", legend_label="CoM plan")
        top.line("com_x", "com_y", source=s["paths"], color="black", line_width=2, legend_label="CoM (MuJoCo)")
        top.scatter("cop_x", "cop_y", source=s["paths"], color="red", size=2, alpha=0.5, legend_label="CoP")
        top.line("x", "y", source=s["dcm"], color="blue", legend_label="DCM")
        top.scatter("x", "y", source=s["landings"], marker="cross", size=12, color="black", legend_label="touch-down")
        top.segment("x0", "y0", "x1", "y1", source=s["arrow"], color="#d62728", line_width=3)
        top.scatter(
            "x1",
            "y1",
            source=s["arrow"],
            marker="triangle",
            angle="angle",
            size=10,
            color="#d62728",
            legend_label="push",
        )
        top.scatter("x", "y", source=s["fall"], marker="x", size=18, color="#d62728", line_width=3, legend_label="fall")
        top.legend.label_text_font_size, top.legend.click_policy = "8pt", "hide"
        top.add_layout(top.legend[0], "right")  # beside the footprints, not over them
        series = {}
        for axis, name in (("x", "forward"), ("y", "left")):
            fig = figure(
                title=f"{axis} ({name}) over time: CoM, CoP and DCM against the plan's support",
                width=900,
                height=230,
                x_axis_label="t, s",
                y_axis_label=f"{axis}, m",
                name=f"walk-{axis}",
            )
            fig.varea("t", f"{axis}_lo", f"{axis}_hi", source=s["support"], fill_color="#2ca02c", fill_alpha=0.2)
            fig.line("t", f"com_{axis}", source=s["paths"], color="black", legend_label="CoM")
            fig.scatter("t", f"cop_{axis}", source=s["paths"], color="red", size=2, alpha=0.6, legend_label="CoP")
            fig.line("t", axis, source=s["dcm"], color="blue", legend_label="DCM")
            fig.line("t", f"plan_{axis}", source=s["dcm"], color="blue", line_dash="dashed", legend_label="DCM plan")
            fig.legend.label_text_font_size = "8pt"
            fig.add_layout(fig.legend[0], "right")
            series[axis] = fig
        self.spans = [
            Span(location=0.0, dimension="height", line_color=color, line_dash=dash, visible=False)
            for color, dash in (("#d62728", "dotted"), ("#d62728", "solid"))
        ]
        for fig in series.values():
            for span in self.spans:
                fig.add_layout(span)
        return {"top": top, **series}

    def _layout(self) -> Any:
        w = self.widgets
        controls = column(
            Div(text="<h3>walking (NAO in MuJoCo)</h3><a href='./'>back to the balance explorer</a>"),
            w["steps"],
            w["step_length"],
            w["lateral"],
            w["turn"],
            w["width"],
            Div(text="<b>online adaptation</b> (the step QP, every 10 ms)"),
            w["adaptation"],
            Div(text="<b>push mid-walk</b> (0.05 s on the torso; inward: towards the stance foot)"),
            w["direction"],
            w["dv"],
            w["phase"],
            w["push_step"],
            row(self.push_button, self.clear_button),
            width=330,
        )
        right = column(
            row(self.status, self.busy),
            self.message,
            self.figures["top"],
            self.figures["x"],
            self.figures["y"],
            self.url,
        )
        return row(controls, right)

    def _session_destroyed(self, context: Any) -> None:
        self._closed = True

    # --- updates --------------------------------------------------------------------------
    def change(self, name: str, value: Any) -> None:
        """Apply one control's new value; a bad one is reported on the page, never raised.

        Parameters
        ----------
        name : str
            A :class:`~biped_balance.explore.walk.WalkConfig` field.
        value : object
            Its new value (SI units).
        """
        try:
            config = self.config
            if (
                name == "steps" and isinstance(value, (int, float)) and config.push_step > value
            ):  # the pushed step follows the walk's end
                config = config.with_value("push_step", value)
                self.widgets["push_step"].value = config.push_step
            config = config.with_value(name, value)
        except ConfigError as exc:
            self.message.text = str(exc)
            return
        self.config, self._notice = config, ""
        self.message.text = ""
        self.refresh()

    def refresh(self) -> None:
        """Compute the configuration's walks (the unpushed one, and the pushed one if there is a push).

        One computation per tab at a time: changes made meanwhile wait, and only the latest runs next.
        """
        self._seq += 1
        self._started = time.perf_counter()
        self._pending = True
        self._show_busy()
        if self.background and self._running is not None:
            return  # _done starts the latest request
        self._start()

    def _start(self) -> None:
        seq, config = self._seq, self.config
        futures = [self.explorer.walk(config, pushed=False)]
        if config.push() is not None:
            futures.append(self.explorer.walk(config))
        self._futures = futures
        self._running = futures[-1]
        if not self.background:
            for f in futures:
                f.exception()  # wait
            self._done(seq, futures)
            return
        if self._timer is None:
            self._timer = self.doc.add_periodic_callback(self._show_busy, 250)
        for f in futures:
            f.add_done_callback(partial(self._post, seq, futures))

    def _post(self, seq: int, futures: list[Future[WalkView]], future: Future[WalkView]) -> None:
        # on the worker thread (or at once, for a cached walk): hand over to the event loop
        if self._closed or not all(f.done() for f in futures):
            return
        try:
            self.doc.add_next_tick_callback(partial(self._done, seq, futures))
        except Exception:  # the session went away meanwhile
            self._closed = True

    def _done(self, seq: int, futures: list[Future[WalkView]]) -> None:
        if self._running is not futures[-1]:
            return  # drawn already (both futures were done when their callbacks ran)
        self._running = None
        if self._closed:
            return
        if seq != self._seq:  # changes came in meanwhile: run the latest now
            self._start()
            return
        self._pending = False
        if self._timer is not None:
            self.doc.remove_periodic_callback(self._timer)
            self._timer = None
        errors = [f.exception() for f in futures if f.exception() is not None]
        if errors:
            first = (str(errors[0]).splitlines() or [""])[0]
            known = isinstance(errors[0], (ValueError, ImportError)) and first
            self.message.text = first if known else f"the walk failed: {type(errors[0]).__name__}: {first}"
            self.status.text = "<b>walk</b>: not computed"
            self.busy.text = ""
            return
        views = [f.result() for f in futures]
        self.unpushed, self.last = views[0], views[-1]
        self.message.text = self._notice
        self._draw(self.config, views[-1], views[0] if len(views) > 1 else None)
        self.busy.text = ""

    def _show_busy(self) -> None:
        if not self._pending:
            return
        n = int(self.config.steps)
        pushed = " and the pushed one" if self.config.push() is not None else ""
        seconds = time.perf_counter() - self._started
        self.busy.text = f"computing the walk ({n} steps in MuJoCo){pushed}… {seconds:.1f} s"
        self.status.text = "<b>walk</b>: computing…"

    def _draw(self, c: WalkConfig, v: WalkView, unpushed: WalkView | None) -> None:
        s = self.src
        s["soles"].data = {
            "xs": [sole[:, 0] for sole in v.soles],
            "ys": [sole[:, 1] for sole in v.soles],
            "color": [SIDE_COLOR[side] for side in v.sides],
        }
        landed = ~np.isnan(v.landings[:, 0])
        s["landings"].data = {"x": v.landings[landed, 0], "y": v.landings[landed, 1]}
        s["paths"].data = {
            "t": v.t,
            "com_x": v.com[:, 0],
            "com_y": v.com[:, 1],
            "plan_x": v.com_plan[:, 0],
            "plan_y": v.com_plan[:, 1],
            "cop_x": v.cop[:, 0],
            "cop_y": v.cop[:, 1],
        }
        s["dcm"].data = {
            "t": v.t,
            "x": v.dcm[:, 0],
            "y": v.dcm[:, 1],
            "plan_x": v.dcm_plan[:, 0],
            "plan_y": v.dcm_plan[:, 1],
        }
        s["support"].data = {
            "t": v.t,
            "x_lo": v.support_lo[:, 0],
            "x_hi": v.support_hi[:, 0],
            "y_lo": v.support_lo[:, 1],
            "y_hi": v.support_hi[:, 1],
        }
        s["unpushed"].data = (
            {"x": unpushed.com[:, 0], "y": unpushed.com[:, 1]} if unpushed is not None else {"x": [], "y": []}
        )
        if v.push_at is not None and v.push_dir is not None:
            tail = v.push_at - 0.08 * v.push_dir
            angle = math.atan2(v.push_dir[1], v.push_dir[0]) - math.pi / 2  # the triangle points up at 0
            s["arrow"].data = {
                "x0": [tail[0]],
                "y0": [tail[1]],
                "x1": [v.push_at[0]],
                "y1": [v.push_at[1]],
                "angle": [angle],
            }
        else:
            s["arrow"].data = {"x0": [], "y0": [], "x1": [], "y1": [], "angle": []}
        r = v.result
        fell = r.fell and v.t.size > 0
        s["fall"].data = {"x": [v.com[-1, 0]], "y": [v.com[-1, 1]]} if fell else {"x": [], "y": []}
        self.spans[0].visible, self.spans[0].location = v.push_time is not None, v.push_time or 0.0
        self.spans[1].visible = fell
        self.spans[1].location = float(r.fall_time) if fell else 0.0
        push = c.push()
        if push is None:
            what = "<b>unpushed walk</b>"
        else:
            what = (
                f"<b>pushed</b> {push.direction}, Δv {push.dv:g} m/s at {push.phase:.0%} of step "
                f"{push.step}'s single support"
            )
        verdict = html.escape(v.verdict)
        if r.fell:
            verdict = f"<span style='color:#d62728'>{verdict}</span>"
        ms = 1e3 * (time.perf_counter() - self._started)
        self.status.text = f"{what}: {verdict} &nbsp; (in {ms:.0f} ms)"
        self.figures["top"].title.text = "footprints from above (x forward, y left)" + (
            f": fell at {r.fall_time:.2f} s" if r.fell and not math.isnan(r.fall_time) else ""
        )
        self.url.text = "&".join(f"{k}={quote(val, safe='')}" for k, val in c.to_query().items())

"""The explorer page: Bokeh widgets and plots bound to :class:`~biped_balance.explore.compute.Explorer`.

:func:`build` fills one Bokeh document (one browser tab).  A change of any
control makes a new :class:`~biped_balance.explore.config.ExplorerConfig`;
a bad value is shown in the message line and nothing else changes.  The
animation runs in the browser (a frame slider and a play toggle driving
JavaScript callbacks, :mod:`biped_balance.explore.client`), so playing and
scrubbing cost no server round trip.  The widgets are built by
:mod:`biped_balance.explore.controls`, the figures and their data sources by
:mod:`biped_balance.explore.plots`.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, row
from bokeh.models import Div, RadioButtonGroup, Slider

from biped_balance.explore.client import FRAME_STRIDE, animation_controls, download_controls, url_div
from biped_balance.explore.compute import Explorer, ExplorerResult
from biped_balance.explore.config import CHOICES, FIELDS, ConfigError, ExplorerConfig
from biped_balance.explore.controls import LIVE, TEXT, controls_column, impulse_span, make_widgets
from biped_balance.explore.plots import Sources, design_figures, outcome_key, robot_figure, series_figures
from biped_balance.explore.robots import robot

__all__ = ["Page", "build"]


def build(doc: Document, *, explorer: Explorer | None = None) -> Page:
    """Fill ``doc`` with the explorer page (its initial state from the request's query string)."""
    query: dict[str, Any] = {}
    context = getattr(doc, "session_context", None)
    if context is not None and context.request is not None:
        query = dict(context.request.arguments)
    return Page(doc, query, explorer or Explorer())


class Page:
    """One browser tab: widgets, data sources and the update logic.

    Parameters
    ----------
    doc : bokeh.document.Document
    query : mapping
        The request's query string (``?impulse=2&strategy=ankle``).
    explorer : Explorer
        Shared between tabs (its cache too).
    """

    def __init__(self, doc: Document, query: dict[str, Any], explorer: Explorer) -> None:
        self.explorer = explorer
        self.message = Div(text="", styles={"color": "#b00020", "font-weight": "bold"}, name="message")
        link_error = ""
        try:
            self.config = ExplorerConfig.from_query(query)
        except ConfigError as exc:
            self.config = ExplorerConfig()
            link_error = f"ignored the link's settings: {exc}"
        self.status = Div(text="", name="status")
        self.clock = Div(text="t = 0 s", name="clock")
        self.url = url_div()
        self.sources = Sources()
        self.widgets = make_widgets(self.config)
        for name, widget in self.widgets.items():
            self._bind(name, widget)
        plots = self.figures = self._plots()
        self.frame, self.play, self.animate_js = animation_controls(self.sources, self.cursors, self.clock)
        self.downloads, self.csv = download_controls(self.sources)
        # The CSV is made by the library (Run.csv) when asked for, then handed to the browser.
        self.downloads[0].on_click(self._send_csv)
        self.last: ExplorerResult | None = None
        self.refresh()
        self.message.text = link_error or self.message.text
        doc.title = "biped-balance explorer"
        doc.add_root(self._layout(plots))

    def _bind(self, name: str, widget: Any) -> None:
        def handler(attr: str, old: Any, new: Any) -> None:
            self.change(name, new)

        if isinstance(widget, RadioButtonGroup):
            widget.on_change("active", lambda a, o, n: self.change(name, CHOICES[name][n]))
        elif isinstance(widget, Slider):
            widget.on_change("value" if name in LIVE else "value_throttled", handler)
        else:
            widget.on_change("value", handler)

    def _plots(self) -> dict[str, Any]:
        robot_fig = robot_figure(robot(self.config.robot).params, self.sources)
        series = series_figures(self.sources)
        self.cursors, self.event_spans = series.cursors, series.event_spans
        return {"robot": robot_fig, **series.figures, **design_figures(self.sources)}

    def _layout(self, plots: dict[str, Any]) -> Any:
        controls = controls_column(self.widgets)
        key = outcome_key()
        anim = column(plots["robot"], row(self.play, self.clock), self.frame, plots["basin"], Div(text=key, width=420))
        right = column(
            self.status,
            self.message,
            plots["q"],
            plots["u"],
            plots["m"],
            plots["bars"],
            row(*self.downloads),
            self.url,
            self.csv,
        )
        return row(controls, anim, right)

    def _send_csv(self) -> None:
        if self.last is not None:
            self.csv.text = self.last.run.csv()

    def _retarget(self, name: str, end: float, step: float) -> None:
        # A new robot: its push scale, mass centres and size on the figure.
        w, p = self.widgets, robot(name).params
        w["impulse"].update(end=end, step=step)
        w["lc1_ratio"].value, w["lc2_ratio"].value = p.lc1 / p.l1, p.lc2 / p.l2
        top = p.l1 + p.l2
        fig = self.figures["robot"]
        fig.x_range.update(start=-0.75 * top, end=0.75 * top)
        fig.y_range.update(start=-0.2 * top, end=1.2 * top)

    # --- updates --------------------------------------------------------------------------
    def change(self, name: str, value: Any) -> None:
        """Apply one control's new value; a bad one is reported on the page, never raised."""
        if name in TEXT:
            try:
                value = float(value)
            except (TypeError, ValueError):
                rng = FIELDS[name]
                self.message.text = f"{name} must be a number in [{rng.lo:g}, {rng.hi:g}] (got {value!r})"
                return
        try:
            config = self.config.with_value(name, value)
            if name == "robot":
                config = config.with_value("lc1_ratio", 0.0).with_value("lc2_ratio", 0.0)
                end, step = impulse_span(value)
                config = config.with_value("impulse", min(config.impulse, end))
                self._retarget(value, end, step)
        except ConfigError as exc:
            self.message.text = str(exc)
            return
        self.config = config
        self.refresh()

    def refresh(self) -> None:
        """Recompute the configuration and push every view to the browser."""
        start = time.perf_counter()
        try:
            result = self.explorer.compute(self.config)
        except (ConfigError, ValueError) as exc:  # the library's own validation errors, one line
            self.message.text = str(exc).splitlines()[0]
            return
        self.message.text = ""
        self.last = result
        self._show(result)
        r = result.run
        verdict = (
            f"recovered in {r.return_time:.2f} s"
            if r.outcome == "recovered"
            else (
                f"<span style='color:#d62728'>{r.outcome} at t = {r.event_time:.3f} s</span>"
                if r.event_time is not None
                else r.outcome
            )
        )
        ms = 1e3 * (time.perf_counter() - start)
        self.status.text = f"<b>{result.config.strategy}</b>: {verdict} &nbsp; (computed in {ms:.0f} ms)"
        self.url.text = "&".join(f"{k}={v}" for k, v in result.config.to_query().items())

    def _show(self, result: ExplorerResult) -> None:
        self._show_run(result)
        self._show_design(result)
        self._show_frame(result)

    def _show_run(self, result: ExplorerResult) -> None:
        r, c = result.run, result.config
        body = robot(c.robot)
        top, sole = body.params.l1 + body.params.l2, body.foot.sole_height
        back, front = result.support
        self.sources.traj.data = {
            "t": r.t,
            "q1": r.x[:, 0],
            "q2": r.x[:, 1],
            "dq1": r.x[:, 2],
            "dq2": r.x[:, 3],
            "tau1": r.u[:, 0],
            "tau2": r.u[:, 1],
            "hip_x": r.hip[:, 0],
            "hip_z": r.hip[:, 1],
            "head_x": r.head[:, 0],
            "head_z": r.head[:, 1],
            "com_x": r.com[:, 0],
            "com_z": r.com[:, 1],
            "zmp": r.zmp,
            "cp": r.capture_point,
            "toe_margin": r.toe_margin,
            "heel_margin": r.heel_margin,
        }
        (lo1, hi1), (lo2, hi2) = result.joint_range
        tl = result.torque_limit[0]
        ends = np.array([r.t[0], r.t[-1]])
        self.sources.limits.data = {
            "t": ends,
            "tau_hi": [tl, tl],
            "tau_lo": [-tl, -tl],
            "q1_lo": [lo1] * 2,
            "q1_hi": [hi1] * 2,
            "q2_lo": [lo2] * 2,
            "q2_hi": [hi2] * 2,
        }
        self.sources.ground.data = {"x": [back, front], "z": [-sole, -sole]}
        push = c.push_event()
        if push is None:
            self.sources.arrow.data = {"x0": [], "z0": [], "x1": [], "z1": []}
        else:
            px, pz = r.push_at
            sign = math.copysign(1.0, push.magnitude)
            self.sources.arrow.data = {"x0": [px - sign * 0.25 * top], "z0": [pz], "x1": [px], "z1": [pz]}
        if r.event_time is not None:
            self.sources.event.data = {"x": [r.head[-1, 0]], "z": [r.head[-1, 1]]}
        else:
            self.sources.event.data = {"x": [], "z": []}
        for span in self.event_spans:
            span.visible = r.event_time is not None
            span.location = r.event_time or 0.0

    def _show_design(self, result: ExplorerResult) -> None:
        c, b = result.config, result.basin
        dx = b.x_values[1] - b.x_values[0]
        dy = b.y_values[1] - b.y_values[0]
        self.sources.basin_img.data = {
            "image": [b.outcome.astype(float)],
            "x": [b.x_values[0] - dx / 2],
            "y": [b.y_values[0] - dy / 2],
            "dw": [b.x_values[-1] - b.x_values[0] + dx],
            "dh": [b.y_values[-1] - b.y_values[0] + dy],
        }
        self.sources.basin_mark.data = {"x": [c.signed_impulse], "y": [c.push_height]}
        self.sources.bars.data = {
            "strategy": list(result.bars.strategies),
            "forward": result.bars.forward,
            "backward": result.bars.backward,
        }
        self.sources.files.data = {"json": [result.design_json], "c": [result.design_c]}

    def _show_frame(self, result: ExplorerResult) -> None:
        r, n = result.run, result.run.t.size
        sole = -self.sources.ground.data["z"][0]
        last = max((n - 1) // FRAME_STRIDE, 1)
        self.frame.end = last
        self.frame.value = last  # show the end state; play replays from the start
        i = min(last * FRAME_STRIDE, n - 1)
        self.sources.stick.data = {"x": [0.0, r.hip[i, 0], r.head[i, 0]], "z": [0.0, r.hip[i, 1], r.head[i, 1]]}
        self.sources.marks.data = {
            "x": [r.com[i, 0], r.zmp[i], r.capture_point[i]],
            "z": [r.com[i, 1], -sole, -sole],
            "name": ["CoM", "ZMP", "capture point"],
            "color": ["black", "red", "blue"],
        }
        for cur in self.cursors:
            cur.location = float(r.t[i])
        self.clock.text = f"t = {r.t[i]:.3f} s"

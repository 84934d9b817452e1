"""Stick-figure animation of a simulation: GIF, MP4 and a strip of key frames.

Each frame shows the foot and the support interval on the ground, the leg and
the trunk, the whole-body CoM and its ground projection, the ZMP, the capture
point, the push arrow while a push acts, and a time stamp.  Frames are drawn
with matplotlib's Agg canvas (no display needed); GIF and MP4 are written with
imageio, MP4 through the ffmpeg binary that the ``imageio-ffmpeg`` wheel ships.
"""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from biped_balance.io.files import atomic_write_bytes, file_mode
from biped_balance.model.contact import Stance, balance_quantities
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.foot import Foot
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import TwoLinkParams
from biped_balance.model.pushes import Push, push_point
from biped_balance.sim.result import Trajectory

__all__ = ["draw_frame", "frame_times", "render_frames", "strip", "write_animation"]

PUSH_ARROW_SHOW = 0.15
"""How long an impulse's arrow stays visible, s."""


def frame_times(traj: Trajectory, fps: float) -> FloatArray:
    """Sample indices of ``traj`` for frames at ``fps`` frames per second.

    Parameters
    ----------
    traj : Trajectory
        The sampled run (:class:`~biped_balance.sim.result.Trajectory`).
    fps : float
        Frame rate, frames per second (> 0).

    Returns
    -------
    ndarray of int, shape (frames,)
        Increasing, unique indices into ``traj.t``: for each frame time (``1 / fps`` s apart
        from ``traj.t[0]`` to ``traj.t[-1]``) the first sample at or after it.
    """
    times = np.arange(traj.t[0], traj.t[-1] + 1e-12, 1.0 / fps)
    return np.unique(np.clip(np.searchsorted(traj.t, times), 0, traj.t.size - 1))


def key_frames(traj: Trajectory, count: int) -> NDArray[np.intp]:
    """Sample indices of ``count`` key frames, evenly spaced in arc length of the joint angles.

    Frame ``j`` is the first sample where the path length ``s(t) = ∫ |dq/dt| dt`` of
    ``q = (q1, q2)`` (rad) reaches ``j / (count - 1)`` of its total, so a recovery that
    ends early in the record is spread over the strip instead of falling between its
    first two frames (even spacing in time); the first frame is t = 0 and the last the
    end of the motion. Without motion the frames are evenly spaced in time.

    Parameters
    ----------
    traj : Trajectory
        The sampled run (:class:`~biped_balance.sim.result.Trajectory`).
    count : int
        Number of key frames (>= 1; one frame is the first sample).

    Returns
    -------
    ndarray of int, shape (count,)
        Non-decreasing indices into ``traj.t``.
    """
    n = traj.t.size
    step = np.linalg.norm(np.diff(traj.x[:, :2], axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    if count == 1:
        return np.zeros(1, dtype=np.intp)
    if not arc[-1] > 0:
        return np.linspace(0, n - 1, count).round().astype(np.intp)
    targets = np.linspace(0.0, arc[-1], count)
    # the last target is met where the motion ends (the path length stops growing)
    return np.minimum(np.searchsorted(arc, targets * (1 - 1e-12), side="left"), n - 1).astype(np.intp)


def _push_visible(push: Push | None, t: float) -> bool:
    if push is None:
        return False
    if push.kind == "impulse":
        return push.start <= t < push.start + PUSH_ARROW_SHOW
    return push.force_at(t) != 0.0


def draw_frame(
    ax: Axes,
    traj: Trajectory,
    k: int,
    params: TwoLinkParams,
    *,
    foot: Foot = NAO_FOOT,
    stance: Stance | None = None,
    push: Push | None = None,
    quantities: dict[str, FloatArray] | None = None,
) -> None:
    """Draw sample ``k`` of ``traj`` into ``ax`` (x forward, z up, m; ground at the sole).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw into; cleared first.
    traj : Trajectory
        The sampled run (:class:`~biped_balance.sim.result.Trajectory`).
    k : int
        Sample index into ``traj.t``.
    params : TwoLinkParams
        Body parameters (link lengths ``l1``, ``l2``, m) that place the hip and the trunk top.
    foot : Foot
        Foot geometry (heel, toe and sole height, m) drawn on the ground.
    stance : Stance or None
        Support (one foot or a step); None: the default single-foot ``Stance()``.
    push : Push or None
        Push whose arrow is drawn while it acts (an impulse for 0.15 s after it); None: no push.
    quantities : dict of str to ndarray or None
        Balance quantities per sample (keys ``com_x``, ``com_z``, ``zmp``, ``capture_point``, m),
        as ``balance_quantities(...).columns()`` returns them; None: CoM, ZMP and capture point
        are not drawn.
    """
    stance = stance or Stance()
    q = quantities or {}
    x = traj.x[k]
    h = foot.sole_height
    hip = params.l1 * np.array([np.sin(x[0]), np.cos(x[0])])
    top = hip + params.l2 * np.array([np.sin(x[0] + x[1]), np.cos(x[0] + x[1])])
    back, front = stance.support_interval(foot)
    ax.cla()
    ax.axhline(-h, color="0.3", lw=1)
    ax.plot([back, front], [-h, -h], color="#2ca02c", lw=5, solid_capstyle="butt", label="support")
    ax.fill([-foot.heel, foot.toe, foot.toe * 0.3, -foot.heel], [-h, -h, -h * 0.2, -h * 0.2], color="0.6")
    if stance.kind == "step":
        s = stance.step_length
        ax.fill(
            [s - foot.heel, s + foot.toe, s + foot.toe * 0.3, s - foot.heel], [-h, -h, -h * 0.2, -h * 0.2], color="0.75"
        )
    ax.plot([0, hip[0]], [0, hip[1]], color="#1f77b4", lw=4, solid_capstyle="round")
    ax.plot([hip[0], top[0]], [hip[1], top[1]], color="#ff7f0e", lw=6, solid_capstyle="round")
    ax.plot([0, hip[0]], [0, hip[1]], "o", color="k", ms=4)
    if q:
        com = (q["com_x"][k], q["com_z"][k])
        ax.plot(*com, "o", color="k", ms=8, mfc="w", label="CoM")
        ax.plot([com[0], com[0]], [com[1], -h], ":", color="k", lw=0.8)
        ax.plot(q["zmp"][k], -h, "^", color="#d62728", ms=9, label="ZMP")
        ax.plot(q["capture_point"][k], -h, "s", color="#9467bd", ms=7, label="capture point")
    t = float(traj.t[k])
    if _push_visible(push, t):
        assert push is not None
        pt = push_point(x[:2], push.height, params)
        direction = np.sign(push.magnitude) or 1.0
        ax.annotate(
            "",
            xy=tuple(pt),
            xytext=(pt[0] - 0.12 * direction, pt[1]),
            arrowprops={"arrowstyle": "->", "color": "#e377c2", "lw": 2.5},
        )
    ax.text(0.02, 0.96, f"t = {t:6.3f} s", transform=ax.transAxes, va="top", family="monospace")
    if traj.metrics.failed and k == traj.t.size - 1:
        ax.text(0.98, 0.96, traj.metrics.event.label, transform=ax.transAxes, va="top", ha="right", color="#d62728")
    reach = params.l1 + params.l2
    ax.set_xlim(-0.6 * reach, 0.6 * reach + max(0.0, front - foot.toe))
    ax.set_ylim(-h - 0.03, reach + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)


def _quantities(traj: Trajectory, params: TwoLinkParams, foot: Foot, stance: Stance | None, push: Push | None):
    force = np.array([0.0 if push is None else push.force_at(float(t)) for t in traj.t])
    bq = balance_quantities(
        traj.x,
        traj.u,
        params,
        foot=foot,
        stance=stance,
        push_force=force,
        push_height=0.0 if push is None else push.height,
    )
    return bq.columns()


def render_frames(
    traj: Trajectory,
    params: TwoLinkParams,
    *,
    fps: float = 30.0,
    foot: Foot = NAO_FOOT,
    stance: Stance | None = None,
    push: Push | None = None,
    size: tuple[float, float] = (5.0, 5.0),
    dpi: int = 80,
) -> list[np.ndarray]:
    """RGB frames (h, w, 3) uint8 of ``traj`` at ``fps``.

    Parameters
    ----------
    traj : Trajectory
        The sampled run (:class:`~biped_balance.sim.result.Trajectory`).
    params : TwoLinkParams
        Body parameters of the run.
    fps : float
        Frame rate, frames per second.
    foot : Foot
        Foot geometry (m).
    stance : Stance or None
        Support of the run; None: a single foot.
    push : Push or None
        Push of the run (its force enters the ZMP; its arrow is drawn); None: no push.
    size : tuple of float
        Figure size (width, height), inches.
    dpi : int
        Resolution, dots per inch (a frame is ``size * dpi`` pixels).

    Returns
    -------
    list of ndarray
        One ``uint8`` array of shape (h, w, 3) per frame, in time order.
    """
    fig = Figure(figsize=size, dpi=dpi, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    ax = fig.subplots()
    quantities = _quantities(traj, params, foot, stance, push)
    frames = []
    for k in frame_times(traj, fps):
        draw_frame(ax, traj, int(k), params, foot=foot, stance=stance, push=push, quantities=quantities)
        canvas.draw()
        frames.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
    return frames


def write_animation(
    frames: Sequence[np.ndarray], stem: str | Path, *, fps: float = 30.0, formats: Sequence[str] = ("gif", "mp4")
) -> list[Path]:
    """Write ``stem.gif`` / ``stem.mp4`` atomically; return the paths.

    Parameters
    ----------
    frames : sequence of ndarray
        RGB frames, ``uint8`` arrays of shape (h, w, 3) (as :func:`render_frames` returns them);
        MP4 crops them to even h and w.
    stem : str or Path
        Output path without the extension; its folder is created if needed.
    fps : float
        Frame rate, frames per second.
    formats : sequence of str
        Which files to write: ``"gif"`` and/or ``"mp4"``.

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.

    Raises
    ------
    ValueError
        A format other than ``gif`` or ``mp4``.
    """
    import imageio.v2 as imageio

    paths = []
    for fmt in formats:
        target = Path(f"{stem}.{fmt}")
        if fmt == "gif":
            buf = io.BytesIO()
            imageio.mimsave(buf, list(frames), format="GIF", duration=1000.0 / fps, loop=0)
            paths.append(atomic_write_bytes(target, buf.getvalue()))
        elif fmt == "mp4":
            # ffmpeg writes to a path: a temporary file beside the target, renamed when complete.
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".mp4", dir=target.parent)
            os.close(fd)
            os.chmod(tmp, file_mode())
            try:
                h, w = (frames[0].shape[0] // 2) * 2, (frames[0].shape[1] // 2) * 2  # yuv420p needs even sizes
                with imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264", macro_block_size=1) as out:
                    for frame in frames:
                        out.append_data(frame[:h, :w])  # type: ignore[attr-defined]
                os.replace(tmp, target)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
            paths.append(target)
        else:
            raise ValueError(f"format must be gif or mp4 (got {fmt!r})")
    return paths


def strip(
    traj: Trajectory,
    params: TwoLinkParams,
    *,
    frames: int = 6,
    foot: Foot = NAO_FOOT,
    stance: Stance | None = None,
    push: Push | None = None,
) -> Figure:
    """Key frames side by side in one figure, spaced over the motion (see :func:`key_frames`).

    Parameters
    ----------
    traj : Trajectory
        The sampled run (:class:`~biped_balance.sim.result.Trajectory`).
    params : TwoLinkParams
        Body parameters of the run.
    frames : int
        Number of key frames (panels).
    foot : Foot
        Foot geometry (m).
    stance : Stance or None
        Support of the run; None: a single foot.
    push : Push or None
        Push of the run; None: no push.

    Returns
    -------
    matplotlib.figure.Figure
        One row of ``frames`` panels, 2.6 in wide each; only the first has the legend and the
        z label.
    """
    fig = Figure(figsize=(2.6 * frames, 3.2), layout="constrained")
    axes = fig.subplots(1, frames, sharey=True)
    quantities = _quantities(traj, params, foot, stance, push)
    for ax, k in zip(np.atleast_1d(axes), key_frames(traj, frames), strict=True):
        draw_frame(ax, traj, int(k), params, foot=foot, stance=stance, push=push, quantities=quantities)
        if ax is not np.atleast_1d(axes)[0]:
            ax.set_ylabel("")
            legend = ax.get_legend()
            if legend is not None:
                legend.remove()
    return fig

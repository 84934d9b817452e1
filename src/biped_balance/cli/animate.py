"""``biped-balance animate``: stick-figure GIF/MP4 and key-frame strip."""

from __future__ import annotations

import argparse
from typing import Any

from biped_balance.cli.common import (
    UsageError,
    add_force,
    design_options,
    float_in,
    output_dir,
    size_within,
    writing,
)
from biped_balance.cli.loop import run_options, run_simulation

HELP = "stick-figure GIF/MP4 and key-frame strip"
MAX_FRAMES = 3000
"""Largest number of frames (duration x fps) of one animation (about 0.6 GB of 5 x 5 inch RGB frames at 80 dpi)."""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``animate`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser (what
        ``ArgumentParser.add_subparsers`` returns).

    Returns
    -------
    argparse.ArgumentParser
        The ``animate`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "animate",
        parents=[design_options(), run_options()],
        help=HELP,
        description="The default scene is simulate's: the combined LQR on NAO's torque and velocity limits, "
        "upright, a 1 N·s push at the trunk's CoM, 3 s (--paper: the paper's design).",
    )
    parser.add_argument("--out", default="animate-output", help="output directory (default ./animate-output)")
    add_force(parser)
    parser.add_argument(
        "--fps",
        type=float_in(1.0, 120.0, "frames/s"),
        default=30.0,
        help=f"frames per second (default 30; at most {MAX_FRAMES} frames)",
    )
    parser.add_argument("--formats", default="gif,mp4", help="comma-separated: gif, mp4 (default both)")
    parser.add_argument(
        "--strip", type=int, default=6, help="key frames in the strip image, spaced over the motion (default 6)"
    )
    return parser


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance animate`` with the parsed ``args``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options ``add_parser`` defines.

    Returns
    -------
    int
        The exit code: 0 on success.
    """
    from biped_balance.io.files import save_figure
    from biped_balance.model.nao import NAO_FOOT
    from biped_balance.reports import animation, simulation

    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    if not formats or any(f not in ("gif", "mp4") for f in formats):
        raise UsageError(f"--formats must list gif and/or mp4 (got {args.formats!r})")
    if not 1 <= args.strip <= 20:
        raise UsageError(f"--strip must be within 1 … 20 frames (got {args.strip})")
    if args.dynamics != "nonlinear":
        raise UsageError("animate draws the nonlinear model (--dynamics nonlinear)")
    out = output_dir(args)
    size_within("--duration", args.duration * args.fps, MAX_FRAMES, "frames (duration x fps)")
    result = run_simulation(args)
    traj, robot, push, criteria = result.trajectory, result.params, result.push, result.criteria
    foot = NAO_FOOT if criteria is None or criteria.foot is None else criteria.foot
    stance = None if criteria is None else criteria.stance
    frames = animation.render_frames(traj, robot, fps=args.fps, push=push, foot=foot, stance=stance)
    key_frames = animation.strip(traj, robot, frames=args.strip, push=push, foot=foot, stance=stance)
    with writing(args) as tmp:
        written = animation.write_animation(frames, tmp / "animation", fps=args.fps, formats=formats)
        written += save_figure(key_frames, tmp / "strip")
    paths = [out / p.name for p in written]
    m = traj.metrics
    outcome = f"{m.event} at {m.event_time:.3f} s" if m.failed else "no failure"
    print(f"{len(frames)} frames of {traj.t[-1]:.3f} s ({outcome}); wrote " + ", ".join(str(p) for p in paths))
    if m.failed:
        print(f"why: {simulation.explain_failure(result)}")
    return 0

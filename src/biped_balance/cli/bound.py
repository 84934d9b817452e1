"""``biped-balance bound``: the largest push any torque history recovers (trajectory optimisation)."""

from __future__ import annotations

import argparse
import os
from typing import Any

from biped_balance.cli.common import (
    UsageError,
    actuator_limits,
    add_force,
    add_quiet,
    add_source_options,
    add_support_options,
    failure_criteria,
    floats,
    integer_in,
    joint_limit,
    output_dir,
    params,
    positive,
    size_within,
    writing,
)
from biped_balance.model.nao import NAO_TORQUE_LIMIT

MAX_HEIGHTS = 20
"""Most push heights of one run: each is one search of minutes per mode (the default's one height, three
modes: about 6 minutes)."""
HELP = "largest push any torque history recovers (trajectory optimisation, extra [optimal])"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``bound`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser (what
        ``ArgumentParser.add_subparsers`` returns).

    Returns
    -------
    argparse.ArgumentParser
        The ``bound`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser("bound", help=HELP)
    add_source_options(parser)
    add_support_options(parser)
    parser.add_argument("--modes", default="ankle,hip,ankle+hip", help="comma-separated (default all three)")
    parser.add_argument("--heights", default=None, help="push heights above the ankle, m (default: the trunk's CoM)")
    parser.add_argument(
        "--torque-limit",
        default=None,
        help="N·m for both joints, or ankle,hip, or 'nao' (default: the robot's own, NAO's for a preset)",
    )
    parser.add_argument("--horizon", type=positive, default=2.0, help="time to come to rest, s (default 2)")
    parser.add_argument("--dt", type=positive, default=0.01, help="torque hold, s (default 0.01, NAO's DCM period)")
    parser.add_argument(
        "--substeps",
        type=integer_in(1, 100),
        default=2,
        help="RK4 steps per hold, also the re-simulation's step dt/substeps (default 2: 5 ms; 10 for 1 ms, far slower)",
    )
    parser.add_argument(
        "--jobs",
        type=integer_in(1, 3),
        default=min(2, os.cpu_count() or 1),
        help="processes for the searches, 1 or 2 (default 2 where there are 2 CPUs; same records either way)",
    )
    parser.add_argument("--no-animation", action="store_true", help="skip the GIF/MP4")
    parser.add_argument(
        "--no-jit",
        action="store_true",
        help="interpret the NLP (default: compile it with cc, once; cached)",
    )
    add_quiet(parser)
    parser.add_argument("--out", default="bound-output", help="output directory (default ./bound-output)")
    add_force(parser)
    return parser


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance bound`` with the parsed ``args``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options ``add_parser`` defines.

    Returns
    -------
    int
        The exit code: 0 on success.
    """
    from biped_balance.reports import bound
    from biped_balance.studies.bound.recovery_model import MODES, OcpSettings
    from biped_balance.studies.bound.study import BoundSettings, search_upper

    robot = params(args)
    output_dir(args)
    modes = tuple(m.strip() for m in args.modes.split(","))
    for m in modes:
        if m not in MODES:
            raise UsageError(f"--modes: {m!r} is not a mode; choose from {', '.join(MODES)}")
    heights = None if args.heights is None else tuple(floats(args.heights, None, "--heights"))
    if heights is not None:
        size_within("--heights", len(heights), MAX_HEIGHTS, "heights")
    top = robot.l1 + robot.l2
    if heights is not None and not all(0 < h <= top for h in heights):
        raise UsageError(f"--heights must be within (0, l1 + l2 = {top:g}] m (got {args.heights!r})")
    owner, own_torque, own_velocity = actuator_limits(args)
    torque = joint_limit(args.torque_limit, "--torque-limit", NAO_TORQUE_LIMIT, "N·m") or own_torque
    ocp = OcpSettings(
        torque_limit=torque,
        velocity_limit=own_velocity,
        criteria=failure_criteria(args),
        horizon=args.horizon,
        dt=args.dt,
        substeps=args.substeps,
        jit=not args.no_jit,
    )
    # The re-simulation integrates with the optimiser's own step (see studies/bound/study.py).
    settings = BoundSettings(ocp=ocp, resim_dt=args.dt / args.substeps, upper=search_upper(robot))
    result = bound.run(
        robot, modes=modes, heights=heights, settings=settings, owner=owner, progress=not args.quiet, jobs=args.jobs
    )
    with writing(args) as tmp:
        bound.write(result, tmp, animation=not args.no_animation)
    print(bound.render(result))
    print(f"wrote {args.out}/bound.json, bound.md, figures in {result.seconds:.1f} s")
    return 0

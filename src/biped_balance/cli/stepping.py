"""``biped-balance stepping``: N-step capturability with NAO's step limits, the strategy-selection map, MuJoCo check."""

from __future__ import annotations

import argparse
from typing import Any

from biped_balance.cli.common import add_quiet, check_out_dir, positive

HELP = "how far stepping extends recovery: N-step capture limits, strategy-selection map, MuJoCo one-step check"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``stepping`` subcommand and its options to ``subparsers``."""
    from biped_balance.model.lip import NAO_STEPS

    parser: argparse.ArgumentParser = subparsers.add_parser("stepping", help=HELP)
    parser.add_argument(
        "--step-length",
        type=positive,
        default=NAO_STEPS.step_length,
        help=f"largest step, forward and backward, m (default {NAO_STEPS.step_length:g}: NAOqi's MaxStepX bound)",
    )
    parser.add_argument(
        "--step-time",
        type=positive,
        default=NAO_STEPS.step_time,
        help=f"push to touchdown, s (default {NAO_STEPS.step_time:g}: a NAO walk engine's step)",
    )
    parser.add_argument("--heights", type=int, default=6, help="push heights of the map (default 6, at least 2)")
    parser.add_argument(
        "--ankle-hip",
        default="combined,mpc",
        help="strategies whose best recovered push is the map's ankle+hip limit (default combined,mpc)",
    )
    parser.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo one-step check")
    add_quiet(parser)
    parser.add_argument("--out", default="stepping-output", help="output directory (default ./stepping-output)")
    return parser


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance stepping`` with the parsed ``args``; return the exit code."""
    from dataclasses import replace

    from biped_balance.cli.common import UsageError
    from biped_balance.control.strategies import STRATEGIES
    from biped_balance.model.lip import NAO_STEPS
    from biped_balance.model.params import PRESETS
    from biped_balance.reports import stepping

    check_out_dir(args.out)
    ankle_hip = tuple(n.strip() for n in args.ankle_hip.split(","))
    for n in ankle_hip:
        if n not in STRATEGIES:
            raise UsageError(f"--ankle-hip: {n!r} is not a strategy; choose from {', '.join(STRATEGIES)}")
    if args.heights < 2:
        raise UsageError(f"--heights must be >= 2 (got {args.heights})")
    steps = NAO_STEPS
    if (args.step_length, args.step_time) != (steps.step_length, steps.step_time):
        steps = replace(
            steps,
            step_length=args.step_length,
            step_length_back=args.step_length,
            step_time=args.step_time,
            source=f"given on the command line (--step-length {args.step_length:g} m, --step-time "
            f"{args.step_time:g} s); stance ankle 3.023 N·m (NAO V5 URDF effort limit)",
        )
    result = stepping.run(
        PRESETS["nao"],
        steps=steps,
        heights=args.heights,
        ankle_hip=ankle_hip,
        mujoco=not args.no_mujoco,
        progress=not args.quiet,
    )
    stepping.write(result, args.out)
    print(stepping.render(result))
    print(f"wrote {args.out}/stepping.json, stepping.md, stepping-map.png, .svg in {result.elapsed_s:.1f} s")
    return 0

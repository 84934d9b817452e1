"""``biped-balance robots``: the cross-robot study (which body plan balances best, and why)."""

from __future__ import annotations

import argparse
from typing import Any

from biped_balance.cli.common import add_force, add_quiet, float_in, output_dir, robot_file, writing

HELP = "largest recoverable push per strategy across the robot library, normalised by m sqrt(g h)"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``robots`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser (what
        ``ArgumentParser.add_subparsers`` returns).

    Returns
    -------
    argparse.ArgumentParser
        The ``robots`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser("robots", help=HELP, description=HELP)
    parser.add_argument(
        "--robot",
        action="append",
        default=[],
        metavar="NAME|FILE",
        help="robots to compare, repeatable (default: one library robot per body plan)",
    )
    parser.add_argument(
        "--max-push",
        type=float_in(0.0, 2.0, "m sqrt(g h)", open_low=True),
        default=1.5,
        help="search limit, units of m sqrt(g h) (1.5; at most 2, the bound's own search limit)",
    )
    parser.add_argument("--out", default="robots-output", help="output directory")
    add_force(parser)
    add_quiet(parser)
    return parser


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance robots`` with the parsed ``args``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options ``add_parser`` defines.

    Returns
    -------
    int
        The exit code: 0 on success.
    """
    from biped_balance.reports import robots as study
    from biped_balance.robots import STUDY_NAMES, robot_preset

    output_dir(args)
    robots = [robot_file(r) for r in (args.robot or STUDY_NAMES)]
    result = study.run(robots, reference=robot_preset("nao-v5"), max_push=args.max_push, progress=not args.quiet)
    with writing(args) as tmp:
        study.write(result, tmp)
    print(study.render(result), end="")
    print(f"wrote {args.out}/robots.json, .csv, .md, .png, .svg in {result.elapsed_s:.1f} s")
    return 0

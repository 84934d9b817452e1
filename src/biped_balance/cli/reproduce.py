"""``biped-balance reproduce``: the paper's experiments (figs 2-5, claims, report)."""

from __future__ import annotations

import argparse
from typing import Any

from biped_balance.cli.common import add_force, add_quiet, output_dir, writing

HELP = "reproduce the paper's experiments (figs 2-5, claims, report)"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``reproduce`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser (what
        ``ArgumentParser.add_subparsers`` returns).

    Returns
    -------
    argparse.ArgumentParser
        The ``reproduce`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser("reproduce", help=HELP)
    parser.add_argument("--out", default="reproduce-output", help="output directory (default ./reproduce-output)")
    add_force(parser)
    add_quiet(parser)
    return parser


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance reproduce`` with the parsed ``args``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options ``add_parser`` defines.

    Returns
    -------
    int
        The exit code: 0 on success.
    """
    from biped_balance.reports import reproduce

    output_dir(args)
    result = reproduce.run(progress=not args.quiet)
    with writing(args) as tmp:
        reproduce.write(result, tmp)
    for claim in result.claims:
        print(f"[{claim.verdict}] ({claim.variant}) {claim.claim}: {claim.measured}")
    print(
        f"wrote {args.out}/report.md, results.json, results.csv and {len(result.figures)} figures "
        f"in {result.elapsed_s:.1f} s"
    )
    return 0

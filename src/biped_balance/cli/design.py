"""``biped-balance design``: linearise and design an LQR."""

from __future__ import annotations

import argparse
import json
from typing import Any

from biped_balance.cli.common import design_choice, design_options, params

HELP = "linearise and design an LQR (default: the combined LQR; --paper: the paper's)"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``design`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser (what
        ``ArgumentParser.add_subparsers`` returns).

    Returns
    -------
    argparse.ArgumentParser
        The ``design`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser("design", parents=[design_options()], help=HELP)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance design`` with the parsed ``args``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options ``add_parser`` defines.

    Returns
    -------
    int
        The exit code: 0 on success.
    """
    from biped_balance.io.files import jsonable
    from biped_balance.reports import design

    actuation, q, r = design_choice(args)
    report = design.run(params(args), model=args.model, actuation=actuation, Q=q, R=r)
    print(json.dumps(jsonable(design.as_dict(report))) if args.json else design.render(report, label=args.preset))
    return 0

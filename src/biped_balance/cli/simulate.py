"""``biped-balance simulate``: simulate a closed loop."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from biped_balance.cli.common import UsageError, add_force, design_options, robot_inputs
from biped_balance.cli.loop import run_options, run_simulation

HELP = "simulate a closed loop (default: a push the combined LQR recovers on NAO; --paper: the paper's design)"
DEFAULT_NAME = "simulation.csv"
"""File name of the CSV when --out names a folder."""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``simulate`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser (what
        ``ArgumentParser.add_subparsers`` returns).

    Returns
    -------
    argparse.ArgumentParser
        The ``simulate`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "simulate", parents=[design_options(), run_options()], help=HELP
    )
    parser.add_argument(
        "--out",
        default=None,
        metavar="FILE.csv",
        help="write t,q1,q2,dq1,dq2,tau1,tau2 (+ CoM, ZMP, CoP, capture point, margins, GRF); "
        f"a path ending in / is a folder (then FOLDER/{DEFAULT_NAME})",
    )
    add_force(parser)
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")
    return parser


def output_file(text: str, default_name: str, args: argparse.Namespace) -> Path:
    """The file an ``--out`` names: a path ending in a separator is a folder, to hold ``default_name``.

    Checked by :func:`biped_balance.io.files.check_output` (not an input, not an existing file
    unless ``--force``) before anything is computed.

    Parameters
    ----------
    text : str
        The ``--out`` text: a file path, or a folder path ending in a separator.
    default_name : str
        The file's name inside a folder ``--out`` (``simulation.csv``).
    args : argparse.Namespace
        The parsed command line: its ``force`` and ``robot`` (inputs the file may not be).

    Returns
    -------
    Path
        The output file, not yet written.

    Raises
    ------
    UsageError
        ``text`` names an existing folder without a trailing separator, or a folder that is a file.
    """
    from biped_balance.io.files import check_output

    if text.strip() in ("", "-"):
        return check_output(text, folder=False)  # refused: no name, and no stdout output
    path = Path(text)
    if text.endswith(("/", os.sep)):
        # Path() drops the trailing separator: check the folder before it can be mistaken for a file
        if path.exists() and not path.is_dir():
            raise UsageError(f"--out {text!r} names a folder, but {str(path)!r} is a file")
        return check_output(path / default_name, folder=False, inputs=robot_inputs(args), force=args.force)
    if path.is_dir():
        raise UsageError(f"--out {text!r} is a directory; give a file name such as run.csv (or end it with /)")
    return check_output(text, folder=False, inputs=robot_inputs(args), force=args.force)


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance simulate`` with the parsed ``args``; return the exit code.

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
    from biped_balance.reports import simulation

    out = None if args.out is None else output_file(args.out, DEFAULT_NAME, args)
    report = run_simulation(args)
    if out is not None:
        simulation.write(report, out)
    if args.json:
        print(json.dumps(jsonable(simulation.as_dict(report))))
        return 0
    print(simulation.render(report, label=("paper's " if args.paper else "") + args.controller))
    if out is not None:
        print(f"wrote {out}")
    return 0

"""``biped-balance sweep``: a design-space sweep from a TOML spec (resumable Parquet output)."""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import Any

from biped_balance.cli.common import PROG, UsageError, add_quiet, executor_options

HELP = "design-space sweep from a TOML spec (resumable Parquet output)"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser (what
        ``ArgumentParser.add_subparsers`` returns).

    Returns
    -------
    argparse.ArgumentParser
        The ``sweep`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser("sweep", parents=[executor_options()], help=HELP)
    parser.add_argument("spec", help="TOML spec file (see examples/)")
    parser.add_argument("--out", default=None, help="output folder (default ./sweep-output/<spec file stem>)")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue an existing output folder of this spec: keep its finished chunks, compute the rest "
        "(without it an existing sweep folder is refused)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="delete an existing output folder (an earlier sweep's included) and start over",
    )
    parser.add_argument("--no-figures", action="store_true", help="write the tables only")
    add_quiet(parser)
    return parser


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance sweep`` with the parsed ``args``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options ``add_parser`` defines.

    Returns
    -------
    int
        The exit code: 0 when every chunk finished; 1 when none finished
        or some failed (the failed chunks are named on stderr; ``--resume`` retries them).
    """
    from biped_balance.io.files import check_output
    from biped_balance.reports import sweep as sweeps
    from biped_balance.studies.sweep.executor import ExecutorError, ExtraMissing
    from biped_balance.studies.sweep.parse import load_spec
    from biped_balance.studies.sweep.spec import SpecError

    if args.force and args.resume:
        raise UsageError("--force starts the sweep over, --resume continues it: give one")
    out = str(Path("sweep-output") / Path(args.spec).stem) if args.out is None else args.out
    # The folder is the sweep's checkpoint: an earlier sweep of it is the runner's to refuse (it says --resume)
    earlier = (Path(out) / "spec.json").is_file() and not args.force
    check_output(out, folder=True, inputs=[args.spec], force=args.force, keep=earlier)
    try:
        spec = load_spec(args.spec)
        if args.force and Path(out).is_dir():
            shutil.rmtree(out)  # --force: the earlier folder goes, this run starts over
        report = sweeps.run(
            spec,
            out,
            executor=args.executor,
            scheduler=args.scheduler,
            workers=args.workers,
            resume=args.resume,
            progress=not args.quiet,
        )
    except (SpecError, ExtraMissing, ExecutorError) as exc:
        raise UsageError(str(exc)) from None
    result = report.run
    if result.frame is None:
        print(f"{PROG}: no chunk finished; failures: {result.failed}", file=sys.stderr)
        return 1
    sweeps.write(report, result.folder, figures=not args.no_figures)
    print(sweeps.render(report), end="")
    figures = "" if args.no_figures else " and figures"
    print(f"wrote {result.folder}/chunks/*.parquet, results.csv, summary.md{figures}")
    if result.failed:
        print(
            f"{PROG}: {len(result.failed)} chunks failed (rerun with --resume to retry): {result.failed}",
            file=sys.stderr,
        )
        return 1
    return 0

"""``biped-balance validate``: two-link predictions against the MuJoCo twin and NAO."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from biped_balance.cli.common import (
    UsageError,
    add_force,
    add_quiet,
    add_source_options,
    check_model_hash,
    controller_period,
    float_in,
    floats,
    integer_in,
    output_dir,
    params,
    require_mujoco,
    robot_file,
    size_within,
    writing,
)

MAX_DURATION = 60.0
"""Longest trial, s: a push is recovered or has felled the robot within seconds (the default is 3)."""
MAX_DIRECTIONS = 360
"""Most push directions of ``--directions`` (every degree): each is a bisection of about ten MuJoCo runs, twice."""
MAX_DELAY = 100
"""Longest measurement delay, controller periods: the policy loop's own bound
(:mod:`biped_balance.sim.policy_loop`), checked here before the first trial rather than at the sixth part."""
MAX_IMPULSES = 200
"""Most pushes of the grid: each is one trial per engine and controller (the default grid has 25)."""
HELP = "two-link predictions against the MuJoCo twin and NAO (extra [mujoco])"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``validate`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser (what
        ``ArgumentParser.add_subparsers`` returns).

    Returns
    -------
    argparse.ArgumentParser
        The ``validate`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser("validate", help=HELP)
    add_source_options(parser)
    parser.add_argument(
        "--period",
        type=controller_period,
        default=0.01,
        help="controller (DCM) period, s (default 0.01: V5; 0.012: V6)",
    )
    parser.add_argument(
        "--duration",
        type=float_in(0.0, MAX_DURATION, "s", open_low=True),
        default=3.0,
        help=f"s per trial (default 3, at most {MAX_DURATION:g})",
    )
    parser.add_argument(
        "--delay",
        type=integer_in(0, MAX_DELAY + 1),
        default=0,
        help=f"measurement delay, controller periods (default 0, at most {MAX_DELAY})",
    )
    parser.add_argument(
        "--directions",
        type=integer_in(1, MAX_DIRECTIONS + 1),
        default=None,
        metavar="N",
        help=f"instead: the largest push per direction (N evenly spaced from forward, 1 … {MAX_DIRECTIONS}), "
        "predicted by the two-link and frontal models against MuJoCo's 3D NAO (roll joints free); with --robot "
        "FILE [--model FILE]: against that robot's 3D model (its robot file needs [frontal]; its DCM period)",
    )
    parser.add_argument("--impulses", help="push grid, comma-separated N·s at the trunk CoM (default -3 … 3 by 0.25)")
    parser.add_argument(
        "--model",
        default=None,
        metavar="FILE",
        help="with --robot: the URDF/MJCF the robot was imported from (default: the library's copy, or the robot "
        "file's source beside it)",
    )
    parser.add_argument("--out", default="validate-output", help="output directory")
    add_force(parser)
    add_quiet(parser)
    return parser


def _model_file(args: argparse.Namespace, robot: Any, scratch: Path, *, roll: bool = False) -> Path:
    """The model file ``--robot`` was imported from: ``--model``, the library's copy, or the file beside it.

    A library NAO's model is generated (:func:`~biped_balance.mujoco.nao.nao_mjcf`; with ``roll``, its
    roll joints free: the file its ``[frontal]`` table was lumped from) into ``scratch``.  The sha256 is
    checked against the robot file's record (:func:`~biped_balance.cli.common.check_model_hash`), but
    for NAO's generated roll file, whose record is that of ``nao_mjcf()`` (the same bodies without the roll hinges).
    """
    from biped_balance.robots import ROBOT_NAMES, robot_source, shipped_source

    model = args.model
    if model is not None and not Path(model).is_file():
        raise UsageError(f"--model {model!r} is not a file; give the URDF or MJCF file the robot was imported from")
    generated = False
    if model is None and args.robot in ROBOT_NAMES:
        source = robot_source(args.robot)
        if source is None and robot.source.file == "nao_mjcf":
            from biped_balance.mujoco.nao import nao_mjcf

            source = scratch / "nao.xml"
            source.write_text(nao_mjcf(roll=roll), encoding="utf-8")
            generated = roll
        model = source
    elif model is None:  # beside the robot file, or the shipped file it was imported from
        model = Path(args.robot).parent / robot.source.file
        model = model if model.is_file() else shipped_source(robot.source) or model
    if model is None or not Path(model).is_file():
        raise UsageError(
            f"--robot {args.robot}: its model file is not at hand (numbers only); give --model FILE "
            f"({robot.source.repository} {robot.source.file} @ {robot.source.commit or 'any'})"
        )
    if not generated:
        check_model_hash(args, robot, Path(model))
    return Path(model)


def _robot_check(args: argparse.Namespace) -> int:
    """``validate --robot X``: the push grid and confusion table on the robot's own multi-body model."""
    import tempfile

    from biped_balance.reports import robot_check

    robot = robot_file(args.robot)
    output_dir(args, args.model)
    if args.impulses is not None or args.delay:
        raise UsageError("--impulses and --delay are for NAO's validation; --robot uses a grid in m sqrt(g h)")
    with tempfile.TemporaryDirectory() as scratch:
        model = _model_file(args, robot, Path(scratch))
        check = robot_check.run(robot, model, duration=args.duration, progress=not args.quiet)
    with writing(args) as tmp:
        robot_check.write(check, tmp)
    print(robot_check.render(check), end="")
    print(f"wrote {args.out}/robot_check.json, robot_check.md in {check.elapsed_s:.1f} s")
    return 0


def _directions(args: argparse.Namespace) -> int:
    """``validate --directions N``: the per-plane prediction against MuJoCo's 3D NAO, direction by direction.

    With ``--robot``: against the robot's own 3D model (its roll joints kept; the robot file must
    have a ``[frontal]`` table), at the robot's DCM period (``--period`` is NAO's).
    """
    import tempfile

    from biped_balance.model.frontal_params import NAO_FRONTAL
    from biped_balance.reports import directions
    from biped_balance.studies.validation.direction_check import (
        DirectionCheck,
        direction_check,
        robot_direction_check,
        robot_spec,
    )
    from biped_balance.studies.validation.directions import DirectionsSpec

    if args.impulses is not None:
        raise UsageError("--directions searches each direction's limit; drop --impulses")
    check: DirectionCheck
    if args.robot is not None:
        from biped_balance.cli.common import require_frontal

        if args.param:
            raise UsageError("--param changes a preset; --directions --robot runs the robot file as imported")
        robot = robot_file(args.robot)
        require_frontal(robot, command="validate --directions --robot")
        output_dir(args, args.model)
        spec = robot_spec(robot, args.directions, duration=args.duration, delay=args.delay)
        with tempfile.TemporaryDirectory() as scratch:
            model = _model_file(args, robot, Path(scratch), roll=True)
            check = robot_direction_check(robot, model, spec, progress=not args.quiet)
    else:
        if args.model is not None:
            raise UsageError("--model is the file a --robot was imported from; give --robot FILE too")
        robot_params = params(args)
        output_dir(args)
        spec = DirectionsSpec(directions=args.directions, duration=args.duration, period=args.period, delay=args.delay)
        check = direction_check(robot_params, NAO_FRONTAL, spec, progress=not args.quiet)
    with writing(args) as tmp:
        directions.write(check, tmp)
    print(directions.render(check), end="")
    print(f"wrote {args.out}/directions.json, directions.md, directions.png, .svg in {check.elapsed_s:.1f} s")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance validate`` with the parsed ``args``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options ``add_parser`` defines.

    Returns
    -------
    int
        The exit code: 0 on success.
    """
    from biped_balance.reports import validate
    from biped_balance.studies.bound.study import search_upper

    require_mujoco()
    if args.directions is not None:
        return _directions(args)
    if args.robot is not None:
        return _robot_check(args)
    robot = params(args)
    output_dir(args, args.model)
    if abs(round(args.period / 1e-3) * 1e-3 - args.period) > 1e-12:
        raise UsageError(f"--period must be a whole number of milliseconds (got {args.period})")
    impulses = validate.IMPULSES if args.impulses is None else tuple(floats(args.impulses, None, "--impulses"))
    size_within("--impulses", len(impulses), MAX_IMPULSES, "pushes")
    upper = search_upper(robot)
    if not all(abs(j) <= upper for j in impulses):
        raise UsageError(
            f"--impulses must be within ±{upper:.4g} N·s = max(10, 2 m sqrt(g h)), the bound's own search limit "
            f"(got {args.impulses!r})"
        )
    result = validate.run(
        robot,
        period=args.period,
        duration=args.duration,
        delay=args.delay,
        impulses=impulses,
        progress=not args.quiet,
    )
    with writing(args) as tmp:
        validate.write(result, tmp)
    print(validate.render(result))
    print(
        f"wrote {args.out}/validation.json, validation.md and the validation_*.png/.svg figures "
        f"in {result.elapsed_s:.1f} s"
    )
    return 0

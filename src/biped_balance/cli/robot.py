"""``biped-balance robot import FILE`` and ``robot show FILE|NAME``: two-link equivalents of any humanoid.

``robot import --library-source NAME`` imports the model file shipped for a library robot
(:func:`biped_balance.robots.robot_source`), the README's example.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any, cast

from biped_balance.cli.common import (
    Parser,
    UsageError,
    add_force,
    controller_period,
    float_in,
    floats,
    positive,
    require_mujoco,
    robot_file,
)
from biped_balance.model.foot import MAX_FOOT_SIZE
from biped_balance.model.params import ACTUATOR_RANGES, RANGES

HELP = "import a URDF/MJCF humanoid as a robot file, or show one"


def _names(text: str | None, option: str) -> tuple[str, str] | None:
    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise UsageError(f"{option} must be LEFT,RIGHT joint or body names (got {text!r})")
    return parts[0], parts[1]


def _pair(text: str | None, option: str, kind: str) -> tuple[float, float] | None:
    """One or two limits (ankle,hip) within the robot file's range of ``kind`` (torque, velocity), checked now."""
    if text is None:
        return None
    low, high, unit = ACTUATOR_RANGES[kind]
    values = floats(text, None, option)
    if len(values) not in (1, 2) or not all(low <= v <= high for v in values):
        raise UsageError(
            f"{option} must be one or two numbers within [{low:g}, {high:g}] {unit} (ankle,hip; got {text!r})"
        )
    return values[0], values[-1]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``robot`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser (what
        ``ArgumentParser.add_subparsers`` returns).

    Returns
    -------
    argparse.ArgumentParser
        The ``robot`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser("robot", help=HELP, description=HELP)
    sub = parser.add_subparsers(dest="robot_command", required=True, parser_class=Parser)
    imp = sub.add_parser("import", help="two-link equivalent of a URDF or MJCF file (extra [mujoco])")
    imp.add_argument("file", nargs="?", default=None, help="URDF or MJCF file (meshes may be absent)")
    imp.add_argument(
        "--library-source",
        default=None,
        metavar="NAME",
        help="instead of FILE: the model file shipped for library robot NAME (berkeley-humanoid)",
    )
    imp.add_argument("--ankle-joints", required=True, metavar="L,R", help="left and right ankle pitch joints")
    imp.add_argument("--hip-joints", required=True, metavar="L,R", help="left and right hip pitch joints")
    imp.add_argument("--knee-joints", default=None, metavar="L,R", help="knee joints, held at --knee-angle")
    imp.add_argument(
        "--hip-roll-joints",
        default=None,
        metavar="L,R",
        help="left and right hip roll joints (with --ankle-roll-joints: the frontal model, [frontal])",
    )
    imp.add_argument("--ankle-roll-joints", default=None, metavar="L,R", help="left and right ankle roll joints")
    imp.add_argument(
        "--hip-yaw-joints",
        default=None,
        metavar="L,R",
        help="left and right hip yaw joints, which the MuJoCo walk steers with (default: found in the file, if any)",
    )
    imp.add_argument(
        "--knee-angle", default="0", help="knee angle held, rad, or 'pose' for the pose's own (default 0: straight)"
    )
    imp.add_argument("--pose", default="keyframe", help="keyframe (the first; zero without one), zero, or a key name")
    imp.add_argument("--foot-body", default=None, metavar="L,R", help="bodies whose collision geoms are the soles")
    foot_size = float_in(0.0, MAX_FOOT_SIZE, "m", open_low=True)
    imp.add_argument("--toe", type=foot_size, default=None, help="sole ahead of the ankle, m (with --heel, --sole)")
    imp.add_argument("--heel", type=foot_size, default=None, help="sole behind the ankle, m")
    imp.add_argument("--sole", type=foot_size, default=None, help="ankle axis above the sole, m")
    low, high, unit, _ = RANGES["l2"]
    imp.add_argument(
        "--l2", type=float_in(low, high, unit), default=None, help="hip to the top of the trunk, m (geometry only)"
    )
    imp.add_argument("--torque-limit", default=None, help="lumped ankle,hip N·m (both legs; default: the file's)")
    imp.add_argument("--velocity-limit", default=None, help="ankle,hip rad/s (default: the file's, if any)")
    imp.add_argument(
        "--roll-velocity-limit", default=None, help="ankle,hip roll rad/s per joint (default: the file's, if any)"
    )
    imp.add_argument(
        "--period", type=controller_period, default=0.01, help="joint control (DCM) period, s (default 0.01)"
    )
    imp.add_argument("--name", default=None, help="robot name (default: the file's model name)")
    imp.add_argument("--symmetry-tolerance", type=positive, default=1e-3, help="left/right, m and kg (1e-3)")
    imp.add_argument("--out", default=None, help="robot file to write (default: FILE's stem + .toml here)")
    add_force(imp)
    show = sub.add_parser("show", help="print a robot file or a library robot")
    show.add_argument("robot", help="robot file (TOML) or a name: a preset (nao, ...) or a library robot")
    return parser


def _source_file(args: argparse.Namespace) -> Path:
    """The model file to import: FILE, or the one shipped for ``--library-source NAME``."""
    from biped_balance.robots import ROBOT_NAMES, robot_source

    if (args.file is None) == (args.library_source is None):
        raise UsageError("give either FILE or --library-source NAME (not both)")
    if args.library_source is None:
        if not args.file.strip():  # Path("") is the current folder
            raise UsageError(f"FILE {args.file!r} is empty; give a URDF or MJCF file")
        return Path(args.file)
    shipped = [n for n in ROBOT_NAMES if robot_source(n) is not None]
    if args.library_source not in shipped:
        raise UsageError(
            f"--library-source {args.library_source!r}: a model file ships only for {', '.join(shipped)} "
            "(the other library robots are numbers only)"
        )
    return cast(Path, robot_source(args.library_source))


def _import(args: argparse.Namespace) -> int:
    from biped_balance.io.files import check_output
    from biped_balance.io.robot_file import describe, write_robot
    from biped_balance.mujoco.importer import import_robot

    require_mujoco()
    if (args.hip_roll_joints is None) != (args.ankle_roll_joints is None):
        raise UsageError("give --hip-roll-joints and --ankle-roll-joints together (or neither)")
    if args.roll_velocity_limit is not None and args.hip_roll_joints is None:
        raise UsageError("--roll-velocity-limit needs --hip-roll-joints and --ankle-roll-joints")
    sole_given = [v is not None for v in (args.toe, args.heel, args.sole)]
    if any(sole_given) and not all(sole_given):
        raise UsageError("give --toe, --heel and --sole together")
    knee_angle: float | None
    if args.knee_angle == "pose":
        knee_angle = None
    else:
        try:
            knee_angle = float(args.knee_angle)
        except ValueError:
            knee_angle = math.nan
        if not abs(knee_angle) <= math.pi:
            raise UsageError(f"--knee-angle must be within ±pi rad or 'pose' (got {args.knee_angle})")
    source = _source_file(args)
    out = check_output(
        Path(source.stem + ".toml") if args.out is None else args.out,
        folder=False,
        inputs=[source],
        force=args.force,
    )
    result = import_robot(
        source,
        ankle_joints=_names(args.ankle_joints, "--ankle-joints"),  # type: ignore[arg-type]
        hip_joints=_names(args.hip_joints, "--hip-joints"),  # type: ignore[arg-type]
        knee_joints=_names(args.knee_joints, "--knee-joints"),
        knee_angle=knee_angle,
        pose=args.pose,
        foot_bodies=_names(args.foot_body, "--foot-body"),
        sole=(args.toe, args.heel, args.sole) if all(sole_given) else None,
        l2=args.l2,
        torque_limit=_pair(args.torque_limit, "--torque-limit", "torque"),
        velocity_limit=_pair(args.velocity_limit, "--velocity-limit", "velocity"),
        dcm_period=args.period,
        name=args.name,
        symmetry_tolerance=args.symmetry_tolerance,
        hip_roll_joints=_names(args.hip_roll_joints, "--hip-roll-joints"),
        ankle_roll_joints=_names(args.ankle_roll_joints, "--ankle-roll-joints"),
        roll_velocity_limit=_pair(args.roll_velocity_limit, "--roll-velocity-limit", "velocity"),
        hip_yaw_joints=_names(args.hip_yaw_joints, "--hip-yaw-joints"),
    )
    for warning in result.warnings:
        print(f"warning: {warning}")
    if args.library_source is not None:
        print(f"model: {source} (shipped for {args.library_source})")
    print(describe(result.robot))
    print(f"wrote {write_robot(result.robot, out)}")
    return 0


def _show(args: argparse.Namespace) -> int:
    from biped_balance.io.robot_file import describe

    print(describe(robot_file(args.robot, option="robot show")))
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance robot`` with the parsed ``args``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options ``add_parser`` defines.

    Returns
    -------
    int
        The exit code: 0 on success.
    """
    return _import(args) if args.robot_command == "import" else _show(args)

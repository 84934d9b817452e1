"""``biped-balance walk``: NAO, or an imported robot (``--robot FILE --model FILE``), walks in MuJoCo ([mujoco])."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from biped_balance.cli.common import (
    UsageError,
    add_force,
    add_quiet,
    integer_in,
    output_dir,
    require_mujoco,
    writing,
)

HELP = (
    "NAO (or an imported robot: --robot FILE --model FILE) walks in MuJoCo: preview-control CoM plan, inverse "
    "kinematics, servos (extra [mujoco])"
)


def _number(allowed: str) -> Callable[[str], float]:
    """Argparse type: a float; text that is none names ``allowed`` (:class:`WalkSpec` checks the range)."""

    def parse(text: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number; must be within {allowed}") from None

    return parse


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``walk`` subcommand and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand group of the ``biped-balance`` parser.

    Returns
    -------
    argparse.ArgumentParser
        The ``walk`` parser; the caller sets its ``run`` default to ``run``.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser("walk", help=HELP)
    parser.add_argument("--steps", type=integer_in(1, 201), default=10, help="steps forward, 1 … 200 (default 10)")
    parser.add_argument(
        "--step-length",
        type=_number("[-0.08, 0.08] m"),
        default=None,
        help="m per step, [-0.08, 0.08], < 0 backward (default 0.04; with --robot its own, scaled)",
    )
    parser.add_argument(
        "--lateral",
        type=_number("±(0.16 - width) m"),
        default=0.0,
        help="sideways step of the leading foot, m, + left, within ±(0.16 - width) (default 0)",
    )
    parser.add_argument(
        "--turn",
        type=_number("±0.5 rad"),
        default=0.0,
        help="yaw per step, rad, + left, within ±0.5 and the leg-collision margin of the width "
        "(±0.033 at 0.1 m, ±0.5 from 0.13 m); frees HipYawPitch (with --robot: its hip yaw joints) (default 0)",
    )
    parser.add_argument(
        "--width",
        type=_number("[0.088, 0.16] m"),
        default=None,
        help="ankles apart, m, [0.088, 0.16] (default 0.1; with --robot its standing width)",
    )
    parser.add_argument(
        "--step-time",
        type=_number("[0.25, 2] s"),
        default=None,
        help="s per step, [0.25, 2] (default 0.5; with --robot its own, scaled)",
    )
    parser.add_argument(
        "--double-support",
        type=_number("(0, step time / 2] s"),
        default=None,
        help="s of double support per step, (0, step time / 2] (default 0.1; with --robot its own)",
    )
    parser.add_argument(
        "--com-height",
        type=_number("[0.23, 0.27] m"),
        default=None,
        help="CoM above the floor, m, [0.23, 0.27] (default 0.26; with --robot its own)",
    )
    parser.add_argument(
        "--lift",
        dest="lift_height",
        type=_number("(0, 0.05] m"),
        default=None,
        help="swing-foot lift, m, (0, 0.05] (default 0.03; with --robot its own, scaled)",
    )
    parser.add_argument(
        "--pushes",
        action="store_true",
        help="also push step 4 of the walk (IHMC's quick protocol: 0.05 s, forward/backward/inward/outward at "
        "20/45/70 %% of single support) and bisect the largest recovered Δv: walk_pushes.{json,md}",
    )
    parser.add_argument(
        "--protocol",
        default="quick",
        help="with --pushes: quick (0.05 s pushes), long (0.8 x swing time from 10 %% of it) or both (default quick)",
    )
    parser.add_argument(
        "--adaptation",
        default="none",
        help="with --pushes: none (fixed timing), location, location+timing, or a comma-separated list of them, "
        "or all (default none)",
    )
    parser.add_argument(
        "--no-animation",
        dest="animation",
        action="store_false",
        help="skip walk.gif (the walk replayed by MuJoCo's headless renderer: about 3 s on defaults)",
    )
    parser.add_argument(
        "--robot",
        default=None,
        metavar="FILE",
        help="walk this robot instead of NAO: a robot file with a [frontal] table (robot import ... --hip-roll-joints "
        "--ankle-roll-joints) and knee joints; its gait is NAO's scaled (biped_balance.mujoco.walk_robot); the ranges "
        "above are NAO's; backward, sideways and turning with hip yaw joints (found in --model, or robot import "
        "--hip-yaw-joints), else straight forward only; needs --model",
    )
    parser.add_argument(
        "--model", default=None, metavar="FILE", help="with --robot: the URDF/MJCF file the robot was imported from"
    )
    parser.add_argument("--out", default="walk-output", help="output directory")
    add_force(parser)
    add_quiet(parser)
    return parser


def run(args: argparse.Namespace) -> int:
    """Run ``biped-balance walk`` with the parsed ``args``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options ``add_parser`` defines.

    Returns
    -------
    int
        The exit code: 0 on success.
    """
    require_mujoco()
    from biped_balance.model.params import ParameterError
    from biped_balance.mujoco.walk import run_walk
    from biped_balance.mujoco.walk_robot import NAO_WALK
    from biped_balance.mujoco.walk_spec import robot_spec
    from biped_balance.reports import walk

    model, walker, robot = _robot(args)

    options = {
        "steps": "--steps",
        "step_length": "--step-length",
        "step_time": "--step-time",
        "double_support": "--double-support",
        "com_height": "--com-height",
        "lift_height": "--lift",
        "lateral": "--lateral",
        "turn": "--turn",
        "width": "--width",
    }
    try:
        spec = robot_spec(NAO_WALK if walker is None else walker, **{name: getattr(args, name) for name in options})
    except ParameterError as exc:
        field = str(exc).split(" ", 1)[0]
        raise UsageError(f"{options.get(field, field)}: {exc}") from None
    from biped_balance.mujoco.walk_adapt import ADAPTATIONS

    protocols = {"quick": ("quick",), "long": ("long",), "both": ("quick", "long")}.get(args.protocol)
    if protocols is None:
        raise UsageError(f"--protocol must be one of quick, long, both (got {args.protocol!r})")
    names = ADAPTATIONS if args.adaptation == "all" else tuple(args.adaptation.split(","))
    if not names or any(n not in ADAPTATIONS for n in names) or len(set(names)) != len(names):
        raise UsageError(
            f"--adaptation must be all or distinct ones of {', '.join(ADAPTATIONS)}, comma-separated "
            f"(got {args.adaptation!r})"
        )
    if not args.pushes and (args.protocol != "quick" or args.adaptation != "none"):
        raise UsageError("--protocol and --adaptation choose the pushed walks: add --pushes")
    push_specs = []
    if args.pushes:
        from biped_balance.studies.walk.push import WalkPushSpec

        try:
            push_specs = [push_study(spec, protocol=p, adaptation=a) for p in protocols for a in names]
        except ParameterError as exc:
            raise UsageError(f"--pushes: {exc}; --steps must be at least {WalkPushSpec().step}") from None
    output_dir(args, args.robot, args.model)
    if walker is not None and spec.steered:  # its hip yaw joints free (robot_walk(hip_yaw=True))
        from biped_balance.mujoco.walk_robot import robot_walk

        model, _ = robot_walk(args.model, robot, hip_yaw=True)
    result = run_walk(spec, model=model)
    frames = None
    if args.animation:
        from biped_balance.mujoco.walk_render import walk_frames

        frames = walk_frames(result, model=model)
    pushes: Any = None
    if push_specs:
        from biped_balance.studies.walk.push import run as run_pushes

        runs = [run_pushes(s, progress=not args.quiet, model=model) for s in push_specs]
        pushes = runs[0] if len(runs) == 1 else runs
    with writing(args) as tmp:
        walk.write(result, tmp)
        if frames is not None:
            from biped_balance.mujoco.walk_render import write_gif

            write_gif(frames, tmp / "walk.gif")
        if pushes is not None:
            from biped_balance.reports import walk_push

            walk_push.write(pushes, tmp)
    print(walk.render(result), end="")
    if pushes is not None:
        from biped_balance.reports import walk_push

        print()
        print(walk_push.render(pushes) if len(push_specs) == 1 else walk_push.render_all(pushes), end="")
    extra = ", walk_pushes.json, walk_pushes.md" if pushes is not None else ""
    gif = "" if frames is None else f", walk.gif ({frames.renderer} renderer)"
    print(f"wrote {args.out}/walk.json, walk.csv, walk.md, walk.png, .svg{gif}{extra}")
    return 0


def _robot(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    """``--robot FILE --model FILE``: the robot's walking model, :class:`WalkRobot` and robot file, or Nones for NAO.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    (mujoco.MjModel, WalkRobot, RobotFile) or (None, None, None)
        From :func:`~biped_balance.mujoco.walk_robot.robot_walk` (its hip yaw joints welded: the
        steered walks rebuild it with ``hip_yaw=True``) and the robot file.

    Raises
    ------
    UsageError
        One line, before anything is written: ``--robot`` without ``--model`` (or the reverse), a
        model that is not a file or not the file the robot file records (its sha256), a robot file
        without ``[frontal]``, ``--pushes`` with an ``--adaptation`` (the adaptive walk is NAO's), or a
        model lacking the robot file's leg joints (or its hip yaw joints).
    """
    from pathlib import Path

    if args.robot is None:
        if args.model is not None:
            raise UsageError("--model is the file a --robot was imported from; give --robot FILE too")
        return None, None, None
    if args.model is None:
        raise UsageError(f"--robot {args.robot} needs --model FILE: the URDF or MJCF file it was imported from")
    if not Path(args.model).is_file():
        raise UsageError(f"--model {args.model!r} is not a file; give the URDF or MJCF file --robot was imported from")
    if args.pushes and args.adaptation != "none":
        raise UsageError("--adaptation: with --robot only none (the adaptive walk is NAO's)")
    from biped_balance.cli.common import check_model_hash, require_frontal, robot_file
    from biped_balance.mujoco.humanoid import RobotImportError
    from biped_balance.mujoco.walk_robot import robot_walk

    robot = robot_file(args.robot)
    require_frontal(robot, command="walk --robot")
    check_model_hash(args, robot, Path(args.model))  # another file is another robot
    try:
        return (*robot_walk(args.model, robot), robot)
    except RobotImportError as exc:
        raise UsageError(f"--model {args.model}: {exc}") from None


def push_study(spec: Any, *, protocol: str = "quick", adaptation: str = "none") -> Any:
    """A ``--pushes`` study of the walk ``spec``: :func:`~biped_balance.studies.walk.push.protocol_spec`'s defaults.

    Parameters
    ----------
    spec : WalkSpec
        The walk the options describe.
    protocol : {"quick", "long"}, keyword-only
        IHMC's protocol.
    adaptation : str, keyword-only
        One of :data:`~biped_balance.mujoco.walk_adapt.ADAPTATIONS`.

    Returns
    -------
    WalkPushSpec
        Step 4 pushed, the four directions; quick: at 20, 45 and 70 % of its single support for
        0.05 s; long: from 10 % of it for 0.8 × its duration.  Another robot's (``spec.robot``):
        the search's top 1.6 m/s × √(h / 0.26 m), ``h`` its walk's CoM height (NAO's 1.6 m/s at the
        same Δv/√(gh)).

    Raises
    ------
    ParameterError
        When the walk has fewer steps than the step pushed.
    """
    from biped_balance.studies.walk.push import WalkPushSpec, protocol_spec

    if spec.robot is None:
        return protocol_spec(protocol, spec, adaptation=adaptation)
    dv_max = round(WalkPushSpec().dv_max * (spec.com_height / WalkPushSpec().walk.com_height) ** 0.5, 3)
    return protocol_spec(protocol, spec, adaptation=adaptation, dv_max=dv_max)

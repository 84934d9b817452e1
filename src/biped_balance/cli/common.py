"""What the subcommands share: the usage error, argument types, and the option groups.

Every option group is a function returning a new parent parser (argparse shares the
actions of a parent between its children, so one object cannot serve two subcommands).
The translators (:func:`params`, :func:`weights`, ...) turn parsed options into the
library's objects and raise :class:`UsageError` naming the option on bad input.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, cast

from biped_balance.control.vocabulary import MAX_PD_GAIN
from biped_balance.model.params import ACTUATOR_RANGES, PRESETS, ParameterError, TwoLinkParams, preset
from biped_balance.model.vocabulary import MAX_FRICTION, MAX_STEP_LENGTH

if TYPE_CHECKING:
    from biped_balance.control.strategies import StrategySettings
    from biped_balance.io.robot_file import RobotFile
    from biped_balance.model.events import FailureCriteria
    from biped_balance.model.frontal_params import FrontalParams
    from biped_balance.model.linearize import Actuation

PROG = "biped-balance"
MIN_GRAVITY = 0.1
"""Smallest g, m/s², a command takes (Ceres, the smallest body one could stand on, has 0.28): with no
gravity there is nothing to balance, and the searches' brackets in m sqrt(g h) collapse to zero."""


class UsageError(Exception):
    """Bad command-line input (exit code 2, one line on stderr)."""


NEGATIVE_NUMBER = re.compile(r"^-(\.?\d|inf|nan)", re.IGNORECASE)
"""How an argument that starts with ``-`` and is a value begins (no option here starts so): argparse's
own pattern takes ``-1`` and ``-.5`` only, so ``-1e308``, ``-inf`` or ``-1,0,0,0`` made the option
"expect one argument" instead of naming the value and its range (Python 3.13's pattern is this one
without ``inf`` and ``nan``)."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one :class:`UsageError` line (no usage block).

    A negative number in any float notation (``-1e308``, ``-inf``) is a value
    (:data:`NEGATIVE_NUMBER`), so the option's type names it and its range.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        """Raise :class:`UsageError` with ``message`` (argparse would print usage and exit).

        Parameters
        ----------
        message : str
            argparse's description of the problem, e.g. ``the following arguments are required: --x``.

        Returns
        -------
        NoReturn
            Never returns.

        Raises
        ------
        UsageError
            Always: ``message``, printed as one line, exit code 2.
        """
        # One line, no usage block: the message already names the problem.
        raise UsageError(message)

    def format_help(self) -> str:
        """The help text; a long subcommand's ends with its measured run time (:mod:`.run_times`)."""
        if self.epilog is None and self.prog.startswith(f"{PROG} "):
            from biped_balance.cli.run_times import note  # read only when help is shown

            self.epilog = note(self.prog.removeprefix(f"{PROG} "))
        return super().format_help()


# ----------------------------------------------------------------------------- argument types


def positive(text: str) -> float:
    """Argparse type: a finite float > 0.

    Parameters
    ----------
    text : str
        The option's value as typed.

    Returns
    -------
    float
        The number, finite and > 0.
    """
    value = finite(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be finite and > 0 (got {text})")
    return value


def finite(text: str) -> float:
    """Argparse type: a finite float.

    Parameters
    ----------
    text : str
        The option's value as typed.

    Returns
    -------
    float
        The number (not nan, not ±inf).
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite (got {text})")
    return value


def float_in(low: float, high: float, unit: str = "", *, open_low: bool = False) -> Callable[[str], float]:
    """Argparse type: a finite float with ``low <= value <= high`` (``low < value`` with ``open_low``).

    Parameters
    ----------
    low, high : float
        The bounds of the value, in ``unit``.
    unit : str
        The unit named in the error message (e.g. ``"m"``); empty for none.
    open_low : bool
        Exclude ``low`` itself.

    Returns
    -------
    callable
        ``parse(text) -> float``: the type to give ``add_argument``.
    """
    span = f"({low:g}, {high:g}]" if open_low else f"[{low:g}, {high:g}]"
    span = f"{span} {unit}" if unit else span

    def parse(text: str) -> float:
        try:
            value = finite(text)
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"{exc}; must be within {span}") from None
        if not (low < value if open_low else low <= value) or not value <= high:
            raise argparse.ArgumentTypeError(f"must be within {span} (got {text})")
        return value

    parse.__doc__ = f"""Argparse type: a finite float within {span}.

    Parameters
    ----------
    text : str
        The option's value as typed.

    Returns
    -------
    float
        The number, within {span}.
    """
    return parse


MAX_Q = 1e10
"""Largest state weight (--q): with R >= :data:`MIN_R` the Riccati solution stays finite."""
MIN_R, MAX_R = 1e-14, 1e10
"""Range of the torque weight R (--r): the paper's is 1e-11; beyond 1e10 the gain is zero to round-off."""
BAND_RANGE = (1e-6, 0.5)
"""Range of a recovery band, rad: a micro-radian to 0.5 rad (29°; past it "recovered" means little)."""

MIN_PERIOD, MAX_PERIOD = 1e-4, 1.0
"""Range of a controller period, s: 10 kHz to 1 Hz (NAO's DCM runs at 100 Hz, the H1's at 500 Hz)."""


def controller_period(text: str) -> float:
    """Argparse type: a controller period within :data:`MIN_PERIOD` … :data:`MAX_PERIOD` s.

    Parameters
    ----------
    text : str
        The option's value as typed, s.

    Returns
    -------
    float
        The period, s.
    """
    value = finite(text)
    if not MIN_PERIOD <= value <= MAX_PERIOD:
        raise argparse.ArgumentTypeError(f"must be within {MIN_PERIOD:g} … {MAX_PERIOD:g} s (got {text})")
    return value


band = float_in(*BAND_RANGE, "rad")
pd_gain = float_in(-MAX_PD_GAIN, MAX_PD_GAIN)  # an ankle PD gain (its docstring is the type's own)


def size_within(name: str, size: float, cap: float, unit: str) -> None:
    """Refuse a problem ``size`` beyond ``cap`` before anything is allocated.

    Parameters
    ----------
    name : str
        The option the size comes from (e.g. ``--grid``), named in the message.
    size : float
        The size asked for, in ``unit``.
    cap : float
        The largest size allowed, in ``unit``.
    unit : str
        What ``size`` counts (e.g. ``"grid points"``).

    Raises
    ------
    UsageError
        ``size`` is beyond ``cap`` (or nan).
    """
    if not size <= cap:
        raise UsageError(f"{name} asks for {size:.4g} {unit}; the cap is {cap:.4g} {unit}")


def integer_in(low: int, high: int | None = None) -> Callable[[str], int]:
    """Argparse type: an integer with ``low <= value`` (``< high`` when given).

    Parameters
    ----------
    low : int
        The smallest value allowed.
    high : int or None
        One past the largest value allowed; None for no upper bound.

    Returns
    -------
    callable
        ``parse(text) -> int``: the type to give ``add_argument``.
    """

    allowed = f"be >= {low}" if high is None else f"satisfy {low} <= value < {high}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer; must {allowed}") from None
        if value < low or (high is not None and value >= high):
            raise argparse.ArgumentTypeError(f"must {allowed} (got {text})")
        return value

    parse.__doc__ = f"""Argparse type: an integer {low} <= value{"" if high is None else f" < {high}"}.

    Parameters
    ----------
    text : str
        The option's value as typed.

    Returns
    -------
    int
        The integer.
    """
    return parse


count = integer_in(1)
seed = integer_in(0, 2**32)


def floats(text: str, n: int | None, name: str) -> list[float]:
    """Comma-separated finite numbers (exactly ``n`` when given) of option ``name``.

    Parameters
    ----------
    text : str
        The option's value, e.g. ``"1,2.5,3"``.
    n : int or None
        How many numbers it must hold; None for any number (at least one).
    name : str
        The option, named in the message (e.g. ``--q``).

    Returns
    -------
    list of float
        The numbers, in order.

    Raises
    ------
    UsageError
        A value is not a finite number, or the count is not ``n``.
    """
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if not values or (n is not None and len(values) != n) or not all(math.isfinite(v) for v in values):
        want = f"{n} comma-separated finite numbers" if n else "comma-separated finite numbers"
        raise UsageError(f"{name} must be {want} (got {text!r})")
    return values


def pair(text: str, sep: str, name: str) -> tuple[str, str]:
    """``A<sep>B`` of option ``name`` as two stripped strings.

    Parameters
    ----------
    text : str
        The option's value, e.g. ``"q1,q2"``.
    sep : str
        The separator between the two parts (e.g. ``","``, ``":"``, ``"x"``).
    name : str
        The option, named in the message (e.g. ``--axes``).

    Returns
    -------
    tuple of str
        ``(A, B)``, each stripped of surrounding white space.

    Raises
    ------
    UsageError
        ``text`` does not split into two non-empty parts.
    """
    parts = text.split(sep)
    if len(parts) != 2 or not all(parts):
        raise UsageError(f"{name} must look like A{sep}B (got {text!r})")
    return parts[0].strip(), parts[1].strip()


def add_force(parser: argparse.ArgumentParser) -> None:
    """--force: replace an existing output (see :func:`output_dir`).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, given the option.
    """
    parser.add_argument(
        "--force", action="store_true", help="replace an existing output (a file, or an earlier run's folder)"
    )


def robot_inputs(args: argparse.Namespace) -> list[str]:
    """The robot files ``--robot`` names (not the library's robots): inputs no output may replace.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line; its ``robot`` (absent, None, one text or a list of them) is read.

    Returns
    -------
    list of str
        The ``--robot`` texts that are not names of :data:`biped_balance.robots.ROBOT_NAMES`.
    """
    from biped_balance.robots import ROBOT_NAMES

    given = getattr(args, "robot", None)
    texts = given if isinstance(given, list) else [given]
    return [t for t in texts if t is not None and t not in ROBOT_NAMES]


def output_dir(args: argparse.Namespace, *inputs: str | Path | None) -> Path:
    """``--out`` as an output folder, checked (:func:`~biped_balance.io.files.check_output`) before any computation.

    Refused (one line, exit 2): an empty name or ``-``, a path under a regular file, a folder
    that is or holds an input (``--robot FILE`` and ``inputs``), a folder holding an earlier
    run's files unless ``--force``. Write into it with :func:`writing`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: its ``out``, ``force`` and (when the command has it) ``robot``.
    *inputs : str, Path or None
        Further input files the output may neither be nor hold (None entries are skipped).

    Returns
    -------
    Path
        ``Path(args.out)``, not yet created.
    """
    from biped_balance.io.files import check_output

    return check_output(args.out, folder=True, inputs=[*robot_inputs(args), *inputs], force=args.force)


def writing(args: argparse.Namespace) -> AbstractContextManager[Path]:
    """The temporary folder a run writes into, moved to ``--out`` when the block ends without an error.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: its ``out`` (checked by :func:`output_dir` first) and ``force``.

    Returns
    -------
    contextlib.AbstractContextManager of Path
        A context manager (:func:`biped_balance.io.files.output_folder`) giving the temporary folder;
        on an exception the folder is removed and ``--out`` is left as it was.
    """
    from biped_balance.io.files import output_folder

    return output_folder(args.out, force=args.force)


def require_mujoco() -> None:
    """Fail with one line naming the ``[mujoco]`` extra when MuJoCo is not installed."""
    from biped_balance.mujoco.engine import load_mujoco

    try:
        load_mujoco()
    except ImportError as exc:  # the [mujoco] extra is missing: say so, no traceback
        raise UsageError(str(exc)) from None


def add_reactive(parser: argparse.ArgumentParser, *, directions: str, minutes: str) -> None:
    """--reactive: also measure the "ankle + hip + step" row on the MuJoCo NAO (off by default).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, given the option.
    directions : str, keyword-only
        The directions it measures, for the help.
    minutes : str, keyword-only
        About how long it adds, for the help.
    """
    parser.add_argument(
        "--reactive",
        action="store_true",
        help='also measure "ankle + hip + step" in MuJoCo: the standing NAO\'s largest recovered push in place and '
        f"with a reactive step chosen online, {directions} ({minutes} more; NAO only)",
    )


def require_reactive_robot(args: argparse.Namespace) -> None:
    """Refuse ``--reactive`` (one line) on a robot other than NAO, and without MuJoCo.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: its ``reactive``, ``robot`` and ``preset``.

    Raises
    ------
    UsageError
        With ``--reactive`` and ``--robot`` (or ``--preset``) other than ``nao``, or with ``--param``:
        the reactive step is NAO's MuJoCo model as it is; or when MuJoCo is not installed.
    """
    if not args.reactive:
        return
    robot = getattr(args, "robot", None)
    other = robot if robot not in (None, "nao") else (None if args.preset == "nao" else args.preset)
    if other is not None:
        option = "--robot" if robot not in (None, "nao") else "--preset"
        raise UsageError(f"--reactive measures NAO's MuJoCo model: it needs the nao robot (got {option} {other})")
    changed = getattr(args, "param", None)
    if changed:  # the row would be NAO's as it is, beside rows of another body
        raise UsageError(
            f"--reactive measures NAO's MuJoCo model as it is: it takes no --param (got --param {changed[0]})"
        )
    require_mujoco()


# ----------------------------------------------------------------------------- translators


def robot_file(text: str, option: str = "--robot") -> RobotFile:
    """A robot by name (:data:`biped_balance.robots.NAMES`: the presets and the library) or a robot file by path.

    Parameters
    ----------
    text : str
        A name of :data:`biped_balance.robots.NAMES`, or the path of a robot file.
    option : str
        The option the text comes from, named in the message.

    Returns
    -------
    RobotFile
        The named robot, or the file's robot as :func:`biped_balance.io.robot_file.read_robot` reads it.

    Raises
    ------
    UsageError
        ``text`` is neither a name nor an existing file.
    """
    from biped_balance.io.robot_file import read_robot
    from biped_balance.robots import NAMES, named_robot

    if text in NAMES:
        return named_robot(text)
    if not Path(text).is_file():
        raise UsageError(f"{option} {text!r} is neither a robot file nor one of {', '.join(NAMES)}")
    return read_robot(text)


def require_frontal(robot: RobotFile, *, command: str) -> FrontalParams:
    """The robot's frontal (lateral) model, or a :class:`UsageError` saying how to add it.

    Parameters
    ----------
    robot : RobotFile
        The robot a command runs on.
    command : str, keyword-only
        The command (and option) that needs the lateral data, named in the message.

    Returns
    -------
    FrontalParams
        ``robot.frontal``.

    Raises
    ------
    UsageError
        One line: the robot file has no ``[frontal]`` table, and the import that writes one.
    """
    if robot.frontal is None:
        source = f" (imported from {robot.source.file})" if robot.source.file else ""
        raise UsageError(
            f"{command} needs the lateral model, and the robot file of {robot.name!r}{source} has no [frontal] table "
            "(leg and upper-body masses, hip width, roll-joint limits): re-import it with "
            "'biped-balance robot import FILE ... --hip-roll-joints LEFT,RIGHT --ankle-roll-joints LEFT,RIGHT'"
        )
    return robot.frontal


def chosen_robot(args: argparse.Namespace) -> RobotFile | None:
    """The robot of ``--robot``, if given (it replaces ``--preset``).

    Read once per command line: the first call keeps the robot on ``args``
    (beside the ``--robot`` text it came from), and the translators that each
    need it (:func:`params`, :func:`failure_criteria`, :func:`actuator_limits`,
    the controller) share that one read.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line; its ``robot`` is read (and its ``_robot_read`` set).

    Returns
    -------
    RobotFile or None
        The robot; None when ``--robot`` is not given (or the command has no such option).
    """
    text = getattr(args, "robot", None)
    if text is None:
        return None
    read = getattr(args, "_robot_read", None)
    if read is None or read[0] != text:
        read = args._robot_read = (text, robot_file(text))
    return read[1]


def params(args: argparse.Namespace) -> TwoLinkParams:
    """The robot of ``--robot`` or ``--preset`` with every ``--param KEY=VALUE`` applied.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: its ``robot``, ``preset`` and ``param`` (a list of ``KEY=VALUE``).

    Returns
    -------
    TwoLinkParams
        The parameters, SI units, with g >= :data:`MIN_GRAVITY` m/s².

    Raises
    ------
    UsageError
        A ``--param`` that is malformed, names no field, is not a number or is out of range.
    """
    chosen = chosen_robot(args)
    robot = preset(args.preset) if chosen is None else chosen.params
    changes: dict[str, float] = {}
    names = TwoLinkParams.field_names()
    for item in args.param:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep:
            raise UsageError(f"--param must look like KEY=VALUE (got {item!r})")
        if key not in names:
            raise UsageError(f"--param: unknown parameter {key!r}; choose from {', '.join(names)}")
        try:
            changes[key] = float(value)
        except ValueError:
            raise UsageError(f"--param {key}: {value!r} is not a number") from None
    try:
        chosen_params = replace(robot, **changes)
    except ParameterError as exc:
        raise UsageError(f"--param: {exc}") from None
    if not chosen_params.g >= MIN_GRAVITY:
        raise UsageError(
            f"--param g={chosen_params.g:g}: g must be >= {MIN_GRAVITY:g} m/s² here (balance needs gravity; "
            "the library's TwoLinkParams takes g = 0 for a free plant)"
        )
    return chosen_params


def weights(q_text: str, r: float) -> tuple[tuple[float, float, float, float], float]:
    """The diagonal of Q (``--q``: one scalar or four entries, each >= 0) and the scalar R (> 0).

    Parameters
    ----------
    q_text : str
        ``--q``: one number (for all four entries) or four comma-separated numbers, each
        within [0, :data:`MAX_Q`].
    r : float
        ``--r``: the torque weight, within [``MIN_R``, ``MAX_R``].

    Returns
    -------
    tuple
        ``(q, r)``: the four diagonal entries of Q (state order q1, q2, dq1, dq2) and R.

    Raises
    ------
    UsageError
        A count or a value out of range.
    """
    q = floats(q_text, None, "--q")
    if len(q) not in (1, 4):
        raise UsageError(f"--q must be one number or 4 comma-separated numbers (got {q_text!r})")
    if len(q) == 1:
        q = q * 4
    if not all(0 <= v <= MAX_Q for v in q):
        raise UsageError(f"--q entries must be within [0, {MAX_Q:g}] (got {q_text!r})")
    if not (MIN_R <= r <= MAX_R):  # also nan
        raise UsageError(f"--r must be within [{MIN_R:g}, {MAX_R:g}] (got {r:g})")
    return (q[0], q[1], q[2], q[3]), r


def joint_limit(text: str | None, name: str, nao: tuple[float, float], unit: str) -> tuple[float, float] | None:
    """``'nao'``, one number for both joints or ``ankle,hip`` (> 0); None when not given or ``'none'``.

    Parameters
    ----------
    text : str or None
        The option's value: ``nao``, ``none``, ``X`` or ``ANKLE,HIP``.
    name : str
        The option (``--torque-limit...`` for a torque, anything else for a velocity), named in the
        message; it picks the allowed range of :data:`biped_balance.model.params.ACTUATOR_RANGES`.
    nao : tuple of float
        NAO's ``(ankle, hip)`` limits, what ``nao`` means, in ``unit``.
    unit : str
        The limit's unit (N·m or rad/s), named in the message.

    Returns
    -------
    tuple of float or None
        ``(ankle, hip)`` limits, in ``unit``; None for no limit.

    Raises
    ------
    UsageError
        Not one or two numbers within the allowed range.
    """
    if text is None or text == "none":
        return None
    if text == "nao":
        return nao
    values = floats(text, None, name)
    low, high, _ = ACTUATOR_RANGES["torque" if name.startswith("--torque") else "velocity"]
    if len(values) not in (1, 2) or not all(low <= v <= high for v in values):
        raise UsageError(
            f"{name} must be 'nao', or one or two numbers within [{low:g}, {high:g}] {unit} (got {text!r})"
        )
    return (values[0], values[-1])


def failure_criteria(args: argparse.Namespace) -> FailureCriteria:
    """FailureCriteria from the support options (--stance, --step-length, --mu) and ``--robot``'s foot and ranges.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: its ``stance``, ``step_length`` (m), ``mu`` and ``robot``.

    Returns
    -------
    FailureCriteria
        The criteria; with ``--robot``, its foot and joint ranges.
    """
    from biped_balance.model.contact import Stance
    from biped_balance.model.events import FailureCriteria

    stance = Stance(args.stance, args.step_length if args.stance == "step" else 0.0)
    criteria = FailureCriteria(stance=stance, friction_coefficient=args.mu)
    robot = chosen_robot(args)
    # a robot file brings its own foot and joint ranges
    return criteria if robot is None else replace(criteria, foot=robot.foot, joint_range=robot.joint_range)


def actuator_limits(args: argparse.Namespace) -> tuple[str, tuple[float, float], tuple[float, float]]:
    """Whose limits ``'nao'``-style defaults mean, and the torque (N·m) and velocity (rad/s) limits.

    NAO's, or ``--robot``'s when one is given (its file's limits).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line; its ``robot`` is read.

    Returns
    -------
    tuple
        ``(whose, torque, velocity)``: ``"NAO's"`` or ``"<robot name>'s"``, the ``(ankle, hip)``
        torque limits (N·m) and the ``(ankle, hip)`` velocity limits (rad/s).
    """
    from biped_balance.model.nao import NAO_TORQUE_LIMIT, NAO_VELOCITY_LIMIT

    robot = chosen_robot(args)
    if robot is None:
        return "NAO's", NAO_TORQUE_LIMIT, NAO_VELOCITY_LIMIT
    return f"{robot.name}'s", robot.torque_limit, robot.velocity_limit


def trial_settings(args: argparse.Namespace) -> StrategySettings:
    """StrategySettings of the trial options (strategies, basin).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options of :func:`trial_options` (``q``, ``r``, ``duration``
        in s, ``dt`` in s, ``band`` in rad, the support options and ``robot``).

    Returns
    -------
    StrategySettings
        The settings; with ``--robot``, its torque (N·m) and velocity (rad/s) limits.
    """
    from biped_balance.control.strategies import StrategySettings

    q, r = weights(args.q, args.r)
    criteria = failure_criteria(args)
    settings = StrategySettings(Q=q, R=r, duration=args.duration, dt=args.dt, band=args.band, criteria=criteria)
    steps = args.duration / args.dt  # capped above; the trials' time grid would refuse it only once they ran
    if round(steps) < 1 or abs(round(steps) * args.dt - args.duration) > 1e-9 * args.duration:
        raise UsageError(
            f"--duration / --dt = {args.duration:g} s / {args.dt:g} s = {steps:.6g} RK4 steps; "
            "it must be a whole number >= 1"
        )
    if chosen_robot(args) is None:
        return settings
    _, torque, velocity = actuator_limits(args)
    return replace(settings, torque_limit=torque, velocity_limit=velocity)


# ----------------------------------------------------------------------------- option groups


class _OneRobot(argparse.Action):
    """Store ``--robot`` or ``--preset``, refusing both: they were a contradiction whose ``--preset`` was dropped.

    (A mutually exclusive group misses ``--preset nao``, its default, when argparse sees the very default object.)
    """

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any, option: Any = None):
        given: dict[str, Any] = getattr(namespace, "_robot_options", {})
        other = "--preset" if self.dest == "robot" else "--robot"
        if other in given:
            raise UsageError(
                f"{other} {given[other]!r} and {option} {values!r} both name the robot; give one of them "
                "(--robot replaces --preset)"
            )
        namespace._robot_options = {**given, str(option): values}
        setattr(namespace, self.dest, values)


def add_source_options(parser: argparse.ArgumentParser, *, default: str | None = "nao") -> None:
    """--preset, --robot and --param (see :func:`params`).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser given the options.
    default : str or None
        The default ``--preset``; None for none (the help then names ``nao``).
    """
    shown = "nao" if default is None else default
    parser.add_argument(
        "--robot",
        action=_OneRobot,
        default=None,
        metavar="NAME|FILE",
        help="a robot file (biped-balance robot import) or a library robot (biped-balance robots); replaces --preset",
    )
    parser.add_argument(
        "--preset",
        action=_OneRobot,
        default=default,
        help=f"parameter preset: {', '.join(PRESETS)} (default {shown})",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter (repeatable), e.g. --param m1=1.5",
    )


def add_support_options(parser: argparse.ArgumentParser) -> None:
    """--stance, --step-length, --mu (see :func:`failure_criteria`).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser given the options.
    """
    parser.add_argument("--stance", choices=("single", "double", "step"), default="double")
    parser.add_argument(
        "--step-length",
        type=float_in(0.0, MAX_STEP_LENGTH, "m", open_low=True),
        default=0.05,
        help="front foot ahead (stance step), m",
    )
    parser.add_argument(
        "--mu",
        type=float_in(0.0, MAX_FRICTION, open_low=True),
        default=0.7,
        help=f"sole-ground friction coefficient (default 0.7, at most {MAX_FRICTION:g})",
    )


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """--quiet: no progress bar.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser given the option.
    """
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


DEFAULT_DESIGN = ("ankle+hip", "1", 1.0)
"""The default design: the combined (ankle and hip) LQR with Q = I, R = I, which recovers on NAO's limits."""
ACTUATION_ALIASES = {"both": "ankle+hip"}
"""Former ``--actuation`` names, still accepted (the vocabulary: :data:`biped_balance.model.linearize.Actuation`)."""


def actuation_name(text: str) -> str:
    """An ``--actuation`` value in the toolkit's vocabulary: ``both`` (its older name) is ``ankle+hip``.

    Parameters
    ----------
    text : str
        The option's value as typed.

    Returns
    -------
    str
        ``text``, or its current name when it is one of :data:`ACTUATION_ALIASES`.
    """
    return ACTUATION_ALIASES.get(text, text)


def design_options() -> Parser:
    """Model and design options (design, simulate, animate); see :func:`design_choice`."""
    from biped_balance.model.vocabulary import ACTUATIONS, MODELS

    parser = Parser(add_help=False)
    add_source_options(parser)
    parser.add_argument("--model", choices=MODELS, default="physical", help="linearisation (default physical)")
    parser.add_argument(
        "--paper",
        action="store_true",
        help="the paper's design: hip-only LQR, Q = I, R = 1e-11 I, no actuator limits (it fails on NAO; "
        "the output says why)",
    )
    parser.add_argument(
        "--actuation",
        type=actuation_name,
        choices=ACTUATIONS,
        default=None,
        help="actuated joints for design (default ankle+hip, also accepted as both; --paper: hip)",
    )
    parser.add_argument("--q", default=None, help="Q: one scalar or 4 diagonal entries (default 1 = I)")
    parser.add_argument("--r", type=positive, default=None, help="R = r I (default 1; --paper: 1e-11)")
    return parser


def design_choice(args: argparse.Namespace) -> tuple[Actuation, tuple[float, float, float, float], float]:
    """(actuation, diag Q, R) of the design options: the defaults, or the paper's with --paper.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the options of :func:`design_options` (``paper``, ``actuation``,
        ``q``, ``r``).

    Returns
    -------
    tuple
        ``(actuation, q, r)``: the actuated joints, the four diagonal entries of Q and R.

    Raises
    ------
    UsageError
        ``--paper`` given with ``--actuation``, ``--q`` or ``--r``, or a weight out of range.
    """
    from biped_balance.control.lqr import PAPER_R_SCALE  # scipy: only once a design is made

    # The paper's design: hip only, Q = I, R = 1e-11 I (eq 23).
    actuation, q_text, r = ("hip", "1", PAPER_R_SCALE) if args.paper else DEFAULT_DESIGN
    if args.paper:
        given = [f"--{name}" for name in ("actuation", "q", "r") if getattr(args, name) is not None]
        if given:
            raise UsageError(f"--paper is the paper's design (hip, Q = I, R = 1e-11): drop {', '.join(given)}")
    q, r = weights(q_text if args.q is None else args.q, r if args.r is None else args.r)
    return cast("Actuation", actuation if args.actuation is None else args.actuation), q, r


def trial_options() -> Parser:
    """Options of the push and basin trials (strategies, basin)."""
    parser = Parser(add_help=False)
    add_source_options(parser)
    parser.add_argument("--q", default="1", help="Q: one scalar or 4 diagonal entries (default 1 = I)")
    parser.add_argument("--r", type=positive, default=1.0, help="R = r I (default 1)")
    parser.add_argument("--duration", type=positive, default=4.0, help="trial horizon, s (default 4)")
    parser.add_argument("--dt", type=positive, default=2e-3, help="RK4 step, s (default 0.002)")
    parser.add_argument("--band", type=band, default=0.01, help="recovery band, rad (default 0.01)")
    add_support_options(parser)
    add_quiet(parser)
    return parser


def executor_options() -> Parser:
    """Where sweep and tune evaluate their points."""
    parser = Parser(add_help=False)
    parser.add_argument("--executor", choices=("local", "dask"), default="local", help="where tasks run")
    parser.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of a Dask scheduler (default: LocalCluster)")
    parser.add_argument("--workers", type=count, default=None, help="LocalCluster worker processes (dask only)")
    return parser


def check_model_hash(args: argparse.Namespace, robot: Any, model: Path) -> None:
    """Refuse a model file whose sha256 is not the one the robot file records (a warning, see below).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: its ``robot`` (a library name or a robot file).
    robot : RobotFile
        The robot ``--robot`` names.
    model : pathlib.Path
        The model file given with it (``--model``).

    Raises
    ------
    UsageError
        A file of another sha256 than the robot file records, unless the robot is a library
        robot whose record is of its processed file (then one warning line on stderr).

    A robot file of ``biped-balance robot import`` records the hash of the very file it was
    imported from, so another file is another robot: refused, naming both hashes.  A library
    robot whose file is not shipped records the hash of the file *as processed* (visual geoms
    and meshes removed, its ``source.notes`` say so), which the upstream file never matches:
    there a mismatch is a warning on stderr, and the check goes on.
    """
    import hashlib

    from biped_balance.robots import ROBOT_NAMES, robot_source

    recorded = robot.source.sha256
    if not recorded:
        return
    actual = hashlib.sha256(model.read_bytes()).hexdigest()
    if actual == recorded:
        return
    processed = args.robot in ROBOT_NAMES and robot_source(args.robot) is None and "sha256 is of" in robot.source.notes
    what = (
        f"--model {str(model)!r} has sha256 {actual[:16]}…, but {args.robot} records {recorded[:16]}… "
        f"for {robot.source.file!r}"
    )
    if not processed:
        raise UsageError(f"{what}: another file is another robot; give the file it was imported from")
    # one line, loud: the numbers are compared with a file they may not come from
    print(f"{PROG}: warning: {what}; a library robot records the hash of its processed file", file=sys.stderr)

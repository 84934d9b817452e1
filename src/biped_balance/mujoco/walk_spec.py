"""What a MuJoCo walk is asked and what it returns: :class:`WalkSpec`, :class:`WalkPush`, :class:`WalkResult`.

The walk itself is :func:`~biped_balance.mujoco.walk.run_walk` (its module docstring describes
the pipeline, the DCM feedback, the steering, the falls and the pushes); every name here is
importable from :mod:`biped_balance.mujoco.walk` too.  Axes: x forward, y left, z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_balance.control.gait.footsteps import (
    LEG_MARGIN,
    NAO_GAIT,
    FootstepPlan,
    GaitLimits,
    sole_clearance,
    support_phases,
    walk_plan,
)
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.foot import Foot
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import ParameterError
from biped_balance.mujoco.walk_robot import NAO_WALK, WalkRobot

__all__ = [
    "COM_HEIGHT_RANGE",
    "DCM_GAIN",
    "FALL_HEIGHT",
    "FALL_TILT",
    "LIFT_RANGE",
    "PUSH_DIRECTIONS",
    "WalkPush",
    "WalkResult",
    "WalkSpec",
    "push_window",
    "robot_mass",
    "robot_spec",
    "turn_limit",
]

DCM_GAIN = 0.4
"""Default gain of the DCM feedback on the IK's CoM target (dimensionless; our choice:
:mod:`biped_balance.mujoco.walk`)."""
COM_HEIGHT_RANGE = NAO_WALK.com_range
"""Allowed CoM height above the floor, m: (0.23, 0.27); below 0.23 the bent knees need more than their 3.023 N·m
and NAO falls within a few steps; above 0.27 the legs are almost straight (the upright stance's CoM is at
0.276 m) and the IK nears its singularity."""
LIFT_RANGE = NAO_WALK.lift_range
"""Allowed swing-foot lift (ankle rise above its standing height), m: (0, 0.05]."""
FALL_HEIGHT = 0.7
"""A fall: the torso below this fraction of its start height."""
FALL_TILT = 0.6
"""A fall: the torso tilted (roll or pitch) past this angle, rad."""


def _number(name: str, value: object, low: float, high: float, *, closed_low: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        v = float(value)  # type: ignore[arg-type]
        ok = (v >= low if closed_low else v > low) and v <= high
    if not ok:
        bracket = "[" if closed_low else "("
        raise ParameterError(f"{name} must be within {bracket}{low:g}, {high:g}] (got {value!r})")
    return float(value)  # type: ignore[arg-type]


@dataclass(frozen=True)
class WalkSpec:
    """A walk on flat ground: forward or backward, sideways, turning, or a mix.

    Attributes
    ----------
    steps : int
        Steps, 1 to 200; a closing step then brings the feet side by side
        (``steps + 1`` steps in all).
    step_length : float
        Progress per step along the walk's heading, m (< 0: backward), within
        [-``NAO_GAIT.step_length_back``, ``NAO_GAIT.step_length``] = [-0.08, 0.08].
    step_time : float
        One step (single plus double support), s, within [``NAO_GAIT.step_time`` = 0.25, 2].
    double_support : float
        Double support of each step, s, within (0, step_time / 2].
    com_height : float
        CoM height above the floor, m, within :data:`COM_HEIGHT_RANGE`.
    lift_height : float
        Swing-foot lift, m, within :data:`LIFT_RANGE` (0 excluded).
    width : float
        Lateral distance of the ankles, m, within NAO's [0.088, 0.16].
    rest : float
        Standing time before and after the walk, s, within [0.2, 5].
    lateral : float
        Sideways step of the leading foot, m (+: to the left), within
        ``±(NAO_GAIT.max_width - width)`` (the feet at most 0.16 m apart, NAOqi's MaxStepY);
        the leading foot opens the stance by ``lateral`` and the other foot closes it, so the walk
        moves ``lateral`` sideways every two steps (:func:`~biped_balance.control.gait.footsteps.walk_plan`).
    turn : float
        Yaw per step, rad (+: counter-clockwise, turning left), within ``±NAO_GAIT.max_turn`` = 0.5
        and within the turn at which a step's soles come closer than
        :data:`~biped_balance.control.gait.footsteps.LEG_MARGIN` (:func:`turn_limit`: about
        0.03 rad at the default width, 0.3 rad at 0.13 m).
    hip_yaw : bool or None
        Free NAO's HipYawPitch (another robot's hip yaw joints) and steer the feet's yaw with it
        (:func:`~biped_balance.mujoco.walk_ik.walk_model`); None
        (default): for every walk but a straight one forward (``turn``, ``lateral`` or a negative
        ``step_length``), so that the forward walk, the default, stays the one of the model
        without it (its results, the push table's included, unchanged); another robot's hip yaw
        joints are free on every walk (:attr:`steered`).
    robot : WalkRobot or None
        The robot whose ranges bound the fields above (the ones named here are NAO's) and whose
        gait bounds the plan (:mod:`biped_balance.mujoco.walk_robot`); None (default): NAO
        (:data:`~biped_balance.mujoco.walk_robot.NAO_WALK`).  A robot without hip yaw joints to
        steer with (``WalkRobot.hip_yaw`` None) walks straight forward only (``turn``, ``lateral``
        0, ``step_length`` >= 0, ``hip_yaw`` not True); one with them walks every way, ``hip_yaw``
        freeing its own (one per leg), the turn bounded by its gait and its feet
        (:func:`turn_limit`); :func:`robot_spec` gives its default walk.
    """

    steps: int = 10
    step_length: float = 0.04
    step_time: float = 0.5
    double_support: float = 0.1
    com_height: float = 0.26
    lift_height: float = 0.03
    width: float = 0.1
    rest: float = 1.0
    lateral: float = 0.0
    turn: float = 0.0
    hip_yaw: bool | None = None
    robot: WalkRobot | None = None

    def __post_init__(self) -> None:
        if not (self.robot is None or isinstance(self.robot, WalkRobot)):
            raise ParameterError(f"robot must be a WalkRobot or None (got {self.robot!r})")
        walker = self.walker
        gait = walker.gait
        if isinstance(self.steps, bool) or not isinstance(self.steps, (int, np.integer)) or not 1 <= self.steps <= 200:
            raise ParameterError(f"steps must be an integer within [1, 200] (got {self.steps!r})")
        _number("step_length", self.step_length, -gait.step_length_back, gait.step_length, closed_low=True)
        _number("step_time", self.step_time, gait.step_time, 2.0, closed_low=True)
        _number("double_support", self.double_support, 0.0, self.step_time / 2)
        _number("com_height", self.com_height, *walker.com_range, closed_low=True)
        _number("lift_height", self.lift_height, *walker.lift_range)
        _number("width", self.width, gait.min_width, gait.max_width, closed_low=True)
        _number("rest", self.rest, 0.2, 5.0, closed_low=True)
        room = round(gait.max_width - float(self.width), 12)
        _number("lateral", self.lateral, 0.0 - room, room, closed_low=True)  # 0.0 - room: no "-0" at 0.16 m
        _number("turn", self.turn, -gait.max_turn, gait.max_turn, closed_low=True)
        if walker.hip_yaw is None:  # no hip yaw joints to steer with: straight forward only
            straight = {"turn": self.turn == 0, "lateral": self.lateral == 0, "step_length": self.step_length >= 0}
            straight["hip_yaw"] = self.hip_yaw is not True
            for name, ok in straight.items():
                if not ok:
                    raise ParameterError(
                        f"{name} must be {'>= 0' if name == 'step_length' else 'off' if name == 'hip_yaw' else 0} "
                        f"for robot {walker.label}: it walks straight forward only (no hip yaw joints to steer "
                        f"with: robot import --hip-yaw-joints) (got {getattr(self, name)!r})"
                    )
        # a bool (numpy's too), not any value equal to one: 0 or 1.0 would pass ``in (None, True, False)`` and
        # ``hip_yaw=0`` then slipped past the ``is False`` test below, a turning walk with HipYawPitch welded
        if not (self.hip_yaw is None or isinstance(self.hip_yaw, (bool, np.bool_))):
            raise ParameterError(f"hip_yaw must be True, False or None (got {self.hip_yaw!r})")
        if self.hip_yaw is not None:
            object.__setattr__(self, "hip_yaw", bool(self.hip_yaw))
        if self.turn != 0:
            if self.hip_yaw is False:
                raise ParameterError("hip_yaw must be True or None for a turning walk (turn != 0)")
            step, lateral = float(self.step_length), float(self.lateral)
            limit = turn_limit(step, lateral, float(self.width), float(self.turn), limits=gait, foot=walker.foot)
            if abs(self.turn) > limit:
                # the bound is the soles' clearance or, at long steps, the robot's step length (a turned step
                # reaches further): name what would allow more
                widest = gait.max_width - abs(lateral)
                wider = turn_limit(step, lateral, widest, float(self.turn), limits=gait, foot=walker.foot) > limit
                hint = "a wider stance allows more" if wider else "a shorter step allows more"
                whose = "NAO's" if self.robot is None else "its"
                raise ParameterError(
                    f"turn must be within ±{limit:.3g} rad at width {self.width:g} m (the soles "
                    f"{LEG_MARGIN * 100:g} cm apart, each step within {whose} bounds; {hint}) (got {self.turn!r})"
                )

    @property
    def walker(self) -> WalkRobot:
        """The robot: ``robot``, or NAO's (:data:`~biped_balance.mujoco.walk_robot.NAO_WALK`) when None."""
        return NAO_WALK if self.robot is None else self.robot

    @property
    def steered(self) -> bool:
        """Whether the walk frees HipYawPitch (another robot's hip yaw joints) and steers the feet's yaw: ``hip_yaw``,
        or when None, for NAO every walk but a straight one forward (a turn, a sideways or a backward walk), for
        another robot every walk if it has hip yaw joints (with them welded the feet's yaw is not the IK's to
        set: the G1 and the T1 cannot start), none if not."""
        if self.hip_yaw is not None:
            return bool(self.hip_yaw)
        if self.robot is not None:
            return self.robot.hip_yaw is not None
        return self.turn != 0 or self.lateral != 0 or self.step_length < 0

    def plan(self) -> FootstepPlan:
        """The footstep plan (:func:`~biped_balance.control.gait.footsteps.walk_plan`, NAO's bounds).

        Returns
        -------
        FootstepPlan
            ``steps + 3`` footsteps; transfers of one step time.
        """
        return walk_plan(
            int(self.steps),
            step_length=float(self.step_length),
            width=float(self.width),
            single_support=float(self.step_time - self.double_support),
            double_support=float(self.double_support),
            transfer=float(self.step_time),
            rest=float(self.rest),
            limits=self.walker.gait,
            lateral=float(self.lateral),
            turn=float(self.turn),
        )


def robot_spec(robot: WalkRobot, **changes: Any) -> WalkSpec:
    """The default walk of ``robot`` (its :class:`~biped_balance.mujoco.walk_robot.WalkRobot`'s), with ``changes``.

    Parameters
    ----------
    robot : WalkRobot
        The robot.
    **changes
        :class:`WalkSpec` fields to set instead (None values are ignored).

    Returns
    -------
    WalkSpec
        With ``robot`` set (None for NAO's :data:`~biped_balance.mujoco.walk_robot.NAO_WALK`, so that NAO's
        default is ``WalkSpec()`` itself).

    Raises
    ------
    ParameterError
        For a field out of the robot's range.
    """
    fields = {name: getattr(robot, name) for name in ("step_length", "step_time", "double_support", "com_height")}
    fields |= {"lift_height": robot.lift_height, "width": robot.width}
    fields |= {k: v for k, v in changes.items() if v is not None}
    return WalkSpec(**fields, robot=None if robot == NAO_WALK else robot)


def turn_limit(
    step_length: float,
    lateral: float,
    width: float,
    turn: float = 1.0,
    *,
    limits: GaitLimits = NAO_GAIT,
    foot: Foot = NAO_FOOT,
) -> float:
    """The largest yaw per step of a walk whose steps keep the soles ``LEG_MARGIN`` apart and within NAO's bounds, rad.

    ``LEG_MARGIN``: :data:`~biped_balance.control.gait.footsteps.LEG_MARGIN`.

    Turning rotates each footstep with the walking frame about the path
    (:func:`~biped_balance.control.gait.footsteps.walk_plan`): the leading foot's heel swings towards
    the stance foot by about ``heel * sin(turn)``, so the turn is bounded by the stance width.
    Each step of the turned plan must also pass ``NAO_GAIT``'s bounds
    (:func:`~biped_balance.control.gait.footsteps.check_plan`): a turned step reaches further
    forward, so at the longest step (0.08 m) no turn is allowed at any width.
    Bisection (to 1e-4 rad) of :func:`~biped_balance.control.gait.footsteps.sole_clearance` over
    a four-step plan, within ``NAO_GAIT.max_turn``.

    Parameters
    ----------
    step_length, lateral, width : float
        The walk's, m (as in :class:`WalkSpec`).
    turn : float
        Only its sign counts: the turning direction.
    limits : GaitLimits, keyword-only
        The step bounds (another robot's: its ``WalkRobot.gait``), NAO's by default.
    foot : Foot, keyword-only
        The sole about the ankle (another robot's: its robot file's), NAO's by default.

    Returns
    -------
    float
        The bound on ``|turn|``, rad (0 when even a straight walk is closer than the margin, or when
        any turn puts a step out of the bounds).
    """
    sign = 1.0 if turn >= 0 else -1.0
    single = max(0.3, limits.step_time)  # the geometry is checked: a step the bounds' timing allows (NAO's 0.3 s)

    def ok(t: float) -> bool:
        try:
            plan = walk_plan(
                4,
                step_length=step_length,
                lateral=lateral,
                turn=sign * t,
                width=width,
                single_support=single,
                limits=limits,
            )
        except ParameterError:  # a turned step out of the bounds: its separation, or its forward reach
            return False
        return bool(sole_clearance(plan, foot).min() >= LEG_MARGIN)

    if ok(limits.max_turn):
        return limits.max_turn
    if not ok(0.0):
        return 0.0
    low, high = 0.0, limits.max_turn
    while high - low > 1e-4:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if ok(mid) else (low, mid)
    return math.floor(low * 1e4) / 1e4


PUSH_DIRECTIONS = ("forward", "backward", "inward", "outward")
"""A walking push's directions: along the walk, against it, towards the stance foot, away from it."""


@dataclass(frozen=True)
class WalkPush:
    """A quick horizontal push on the torso during one step's single support (:mod:`biped_balance.mujoco.walk`).

    Attributes
    ----------
    direction : str
        One of :data:`PUSH_DIRECTIONS`; inward / outward relative to the stance foot of ``step``.
    phase : float
        Push onset as a fraction of that single support, within [0, 1].
    dv : float
        Velocity change ``impulse / mass``, m/s, within [0, 10]; the force is ``dv m / duration``.
    duration : float
        Push length, s, within [0.001, 0.5] (IHMC's 0.05 s); rounded to the 1 ms physics step.
    step : int
        The step pushed, 1-based (its single support stands on footstep ``step``; step 1 is the
        first swing), at least 1 and at most the walk's ``steps``
        (checked by :func:`~biped_balance.mujoco.walk.run_walk`).
    """

    direction: str = "forward"
    phase: float = 0.45
    dv: float = 0.0
    duration: float = 0.05
    step: int = 4

    def __post_init__(self) -> None:
        if self.direction not in PUSH_DIRECTIONS:
            raise ParameterError(f"direction must be one of {', '.join(PUSH_DIRECTIONS)} (got {self.direction!r})")
        _number("phase", self.phase, 0.0, 1.0, closed_low=True)
        _number("dv", self.dv, 0.0, 10.0, closed_low=True)
        _number("duration", self.duration, 0.001, 0.5, closed_low=True)
        if isinstance(self.step, bool) or not isinstance(self.step, (int, np.integer)) or not 1 <= self.step <= 200:
            raise ParameterError(f"step must be an integer within [1, 200] (got {self.step!r})")


def push_window(plan: FootstepPlan, push: WalkPush, timestep: float) -> tuple[int, int, FloatArray]:
    """When and along which unit vector ``push`` acts on a walk of ``plan``.

    Parameters
    ----------
    plan : FootstepPlan
        The walk's plan.
    push : WalkPush
        The push; its ``step`` must be one of the plan's steps.
    timestep : float
        The physics step, s.

    Returns
    -------
    start : int
        First physics step (counted from 0 at t = 0) the force acts in.
    count : int
        Physics steps it acts for (``round(duration / timestep)``, at least 1).
    direction : ndarray, shape (2,)
        World (x, y) unit vector of the push.

    Raises
    ------
    ParameterError
        For a ``step`` past the plan's last step.
    """
    phases = support_phases(plan)
    singles = [i for i, kind in enumerate(phases.kinds) if kind == "single"]
    # the closing step is not one of the walk's steps
    if push.step > len(singles) - 1:
        raise ParameterError(f"step must be within [1, {len(singles) - 1}], the walk's steps (got {push.step!r})")
    i = singles[push.step - 1]
    stance = int(phases.feet[i, 0])
    t0 = phases.starts[i] + push.phase * (phases.ends[i] - phases.starts[i])
    yaw = float(plan.yaw[stance])
    forward = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-forward[1], forward[0]])
    inward = left if plan.sides[stance] == "left" else -left
    unit = {"forward": forward, "backward": -forward, "inward": inward, "outward": -inward}[push.direction]
    return round(t0 / timestep), max(1, round(push.duration / timestep)), unit


def robot_mass(model: Any) -> float:
    """The model's total mass, kg (every body's).

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model (:func:`~biped_balance.mujoco.walk_ik.walk_model`).

    Returns
    -------
    float
        Sum of ``model.body_mass``, kg.
    """
    return float(np.sum(model.body_mass))


@dataclass(frozen=True, eq=False)
class WalkResult:
    """A MuJoCo walk sampled once per controller period (10 ms), up to the end or the fall.

    Attributes
    ----------
    spec : WalkSpec
        What was asked.
    t : ndarray, shape (m,)
        Time, s.
    torso : ndarray, shape (m, 3)
        Torso (free body) position, m.
    com : ndarray, shape (m, 3)
        Whole-body CoM, m.
    com_plan : ndarray, shape (m, 2)
        The planned CoM (x, y), m.
    cop : ndarray, shape (m, 2)
        Centre of pressure of the sole contacts, m (NaN without contact).
    contacts : ndarray of bool, shape (m, 2)
        Left, right sole touching the floor (vertical force > 1 N).
    footsteps : ndarray, shape (n, 2)
        The planned ankle positions, m (rows 0, 1: the start stance).
    landings : ndarray, shape (n - 2, 2)
        Measured ankle (x, y) at the touch-down for footstep ``i + 2`` (row ``i``), m:
        the first sole contact after that foot left the floor in its swing,
        from the second half of the swing on; NaN where it did not happen.
    steps_taken : int
        Touch-downs measured (the rows of ``landings`` that are not NaN).
    fell : bool
        Whether the robot fell (see :mod:`biped_balance.mujoco.walk`).
    fall_time : float
        When, s (NaN if it did not).
    distance : float
        Torso x at the end minus at the start, m.
    mean_speed : float
        Torso x progress over the stepping time (first lift-off to last touch-down) divided by it, m/s.
    max_torque : float
        Largest servo torque over the run as a fraction of its limit (1: saturated).
    push : WalkPush or None
        The push applied, if any.
    heading : ndarray, shape (m,), or None
        Torso yaw, rad (counter-clockwise from +x; not unwrapped).
    qpos : ndarray, shape (m, nq), or None
        MuJoCo's ``qpos`` per sample (free joint then the hinges), for replays
        (:mod:`biped_balance.mujoco.walk_render`).
    """

    spec: WalkSpec
    t: FloatArray
    torso: FloatArray
    com: FloatArray
    com_plan: FloatArray
    cop: FloatArray
    contacts: np.ndarray
    footsteps: FloatArray
    landings: FloatArray
    steps_taken: int
    fell: bool
    fall_time: float
    distance: float
    mean_speed: float
    max_torque: float
    push: WalkPush | None = None
    heading: FloatArray | None = None
    qpos: FloatArray | None = None

"""The explorer's walking view: its validated state, its address form and what it computes.

The view (:mod:`biped_balance.explore.walk_page`, served at ``/walk``) shows NAO's
MuJoCo walk (:func:`biped_balance.mujoco.walk.run_walk`) seen from above and over
time.  Its state is one frozen :class:`WalkConfig`: the walk (steps, step length,
sideways step, turn, stance width), what it adapts online (nothing, the footstep, or the
footstep and the step time: :func:`~biped_balance.mujoco.walk_adapt.run_adaptive_walk`)
and a push mid-walk (direction, Δv, onset as a
fraction of a step's single support, that step) applied or not.  Its query string
(``/walk?turn=0.02&pushed=1&dv=0.3``) is :meth:`WalkConfig.to_query`; a shared link
is read back by :meth:`WalkConfig.from_link`, which keeps each bad setting's default
and names it (the page shows the notices; no address makes the server raise, and no
value of an address is used before it is checked: there are only numbers, one of
:data:`~biped_balance.mujoco.walk.PUSH_DIRECTIONS`, one of
:data:`~biped_balance.mujoco.walk_adapt.ADAPTATIONS` and a yes/no).

:func:`walk_view` turns a :class:`~biped_balance.mujoco.walk.WalkResult` into what
the page draws (:class:`WalkView`): the planned footprints (ankle position, heading, NAO's
sole) and the measured touch-downs (where an adaptive walk's adjusted steps landed), the
CoM path (measured and planned), the CoP, the DCM ``xi = c + dc/dt / omega`` (``omega = sqrt(g / z_c)``, the plan's CoM
height; the measured CoM's velocity by central differences of the 10 ms samples) and
the support of the plan over time (the footprints on the ground in each phase:
:func:`~biped_balance.control.gait.footsteps.support_phases`).  :class:`WalkExplorer`
runs the walks on a worker thread (a walk of 8 steps takes a few seconds) and caches
them: the unpushed walk per spec, so a push, and clearing it, re-runs only the pushed walk.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from concurrent.futures import Future
from dataclasses import dataclass, fields, replace
from functools import partial
from typing import Any

import numpy as np

from biped_balance.control.gait.footsteps import NAO_GAIT, support_phases
from biped_balance.explore.config import ConfigError, Query, Range, _shown_number
from biped_balance.model.dynamics import FloatArray
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import ParameterError
from biped_balance.mujoco.walk import PUSH_DIRECTIONS, WalkPush, WalkResult, WalkSpec, run_walk
from biped_balance.mujoco.walk_adapt import ADAPTATIONS

__all__ = [
    "PUSH_DURATION",
    "WALK_FIELDS",
    "WalkConfig",
    "WalkExplorer",
    "WalkView",
    "simulate_walk",
    "walk_view",
]

G = 9.81
"""Gravity of the DCM's time constant, m/s² (MuJoCo's default)."""
PUSH_DURATION = 0.05
"""Every push of the view lasts 0.05 s (IHMC's quick push), s."""

WALK_FIELDS: dict[str, Range] = {
    "steps": Range(1.0, 20.0, 1.0),
    "step_length": Range(-NAO_GAIT.step_length_back, NAO_GAIT.step_length, 0.005),
    "lateral": Range(-(NAO_GAIT.max_width - NAO_GAIT.min_width), NAO_GAIT.max_width - NAO_GAIT.min_width, 0.004),
    "turn": Range(-NAO_GAIT.max_turn, NAO_GAIT.max_turn, 0.005),
    "width": Range(NAO_GAIT.min_width, NAO_GAIT.max_width, 0.002),
    "dv": Range(0.0, 3.0, 0.05),
    "phase": Range(0.0, 1.0, 0.05),
    "push_step": Range(1.0, 20.0, 1.0),
}
"""Numeric fields of :class:`WalkConfig`: allowed closed range (the sliders span these) and step.
The walk's own bounds (:class:`~biped_balance.mujoco.walk.WalkSpec`) apply on top: the sideways step
within ``±(0.16 - width)`` m, the turn within the soles' clearance (:func:`~biped_balance.mujoco.walk.turn_limit`)."""
_INTEGERS = frozenset({"steps", "push_step"})


@dataclass(frozen=True)
class WalkConfig:
    """One state of the walking view (SI units; every field is a control).

    Attributes
    ----------
    steps : int
        Steps of the walk, 1 to 20 (then a closing step; :class:`~biped_balance.mujoco.walk.WalkSpec`).
    step_length : float
        Progress per step, m, within [-0.08, 0.08] (< 0: backward).
    lateral : float
        Sideways step of the leading foot, m (+: left), within ``±(0.16 - width)``.
    turn : float
        Yaw per step, rad (+: turning left), within the walk's :func:`~biped_balance.mujoco.walk.turn_limit`.
    width : float
        Ankles' lateral distance, m, within [0.088, 0.16].
    adaptation : str
        One of :data:`~biped_balance.mujoco.walk_adapt.ADAPTATIONS`: what the walk adapts online
        (``"none"``: the planned walk).
    pushed : bool
        Whether the push below is applied (the page's push button sets it).
    direction : str
        One of :data:`~biped_balance.mujoco.walk.PUSH_DIRECTIONS` (inward: towards that step's stance foot).
    dv : float
        Push size as a velocity change ``impulse / mass``, m/s, in [0, 3]; a force ``dv m / 0.05 s`` on the torso.
    phase : float
        Push onset as a fraction of the pushed step's single support, in [0, 1].
    push_step : int
        The step pushed, 1-based, at most ``steps``.
    """

    steps: int = 8
    step_length: float = 0.04
    lateral: float = 0.0
    turn: float = 0.0
    width: float = 0.1
    adaptation: str = "none"
    pushed: bool = False
    direction: str = "forward"
    dv: float = 0.3
    phase: float = 0.45
    push_step: int = 4

    def __post_init__(self) -> None:
        for name, rng in WALK_FIELDS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"{name} must be a finite number in [{rng.lo:g}, {rng.hi:g}] (got {value!r})")
            if not rng.lo <= value <= rng.hi:
                raise ConfigError(f"{name} must lie in [{rng.lo:g}, {rng.hi:g}] (got {_shown_number(value)})")
            if name in _INTEGERS and value != int(value):
                raise ConfigError(
                    f"{name} must be a whole number in [{rng.lo:g}, {rng.hi:g}] (got {_shown_number(value)})"
                )
        if self.pushed not in (True, False):
            raise ConfigError(f"pushed must be 0 or 1 (got {self.pushed!r})")
        if self.direction not in PUSH_DIRECTIONS:
            raise ConfigError(f"direction must be one of {', '.join(PUSH_DIRECTIONS)} (got {_shown(self.direction)})")
        if self.adaptation not in ADAPTATIONS:
            raise ConfigError(f"adaptation must be one of {', '.join(ADAPTATIONS)} (got {_shown(self.adaptation)})")
        if self.push_step > self.steps:
            raise ConfigError(
                f"push_step must be within [1, {int(self.steps)}], the walk's steps (got {self.push_step:g})"
            )
        try:
            self.spec()
        except ParameterError as exc:
            raise ConfigError(str(exc)) from None

    # --- what the library needs ---------------------------------------------------------------
    def spec(self) -> WalkSpec:
        """The walk (the other fields of :class:`~biped_balance.mujoco.walk.WalkSpec` at their defaults).

        Raises
        ------
        ParameterError
            For a walk beyond NAO's bounds (a sideways step or turn too large for the width).
        """
        return WalkSpec(
            steps=int(self.steps),
            step_length=float(self.step_length),
            lateral=float(self.lateral),
            turn=float(self.turn),
            width=float(self.width),
        )

    def push(self) -> WalkPush | None:
        """The push applied (None when not ``pushed``, or of zero size)."""
        if not self.pushed or self.dv == 0:
            return None
        return WalkPush(
            direction=self.direction,
            phase=float(self.phase),
            dv=float(self.dv),
            duration=PUSH_DURATION,
            step=int(self.push_step),
        )

    # --- the address form ---------------------------------------------------------------------
    def to_query(self) -> dict[str, str]:
        """The fields that differ from the defaults, as strings (the page's query string)."""
        default = WalkConfig()
        return {
            f.name: _text(getattr(self, f.name))
            for f in fields(self)
            if getattr(self, f.name) != getattr(default, f.name)
        }

    @classmethod
    def from_query(cls, query: Query) -> WalkConfig:
        """Parse a query string mapping strictly.

        Parameters
        ----------
        query : mapping
            Field name to text: a string, or a list of strings or UTF-8 bytes (the last one counts).

        Returns
        -------
        WalkConfig
            The defaults with every entry of ``query`` applied.

        Raises
        ------
        ConfigError
            An unknown key, a value that is not text, not a number, or out of range (one line).
        """
        return cls(**{key: _parse(key, raw) for key, raw in query.items()})  # type: ignore[arg-type]

    @classmethod
    def from_link(cls, query: Query) -> tuple[WalkConfig, tuple[str, ...]]:
        """Parse a page address's query leniently: each bad setting keeps its default and gets a notice.

        Settings apply in the order of the fields; one that its bounds refused (a
        ``lateral`` beyond the default width, a ``push_step`` beyond the default
        steps) is tried again once the others are set.  This never raises.

        Parameters
        ----------
        query : mapping
            Field name to value, as in :meth:`from_query`.

        Returns
        -------
        config : WalkConfig
        notices : tuple of str
            One line per setting ignored.
        """
        config, notices = cls(), []
        order = {f.name: i for i, f in enumerate(fields(cls))}
        parsed: list[tuple[str, object]] = []
        for key in sorted(query, key=lambda k: order.get(str(k), -1)):
            try:
                parsed.append((str(key), _parse(key, query[key])))
            except ConfigError as exc:
                notices.append(f"ignored {_shown(key)}: {exc}")
        later: list[tuple[str, object, ConfigError]] = []
        for name, value in parsed:
            try:
                config = config.with_value(name, value)
            except ConfigError as exc:
                later.append((name, value, exc))
        for name, value, _first in later:  # a bound set after it (the width, the steps) may admit it now
            try:
                config = config.with_value(name, value)
            except ConfigError as exc:
                notices.append(f"ignored {_shown(name)}: {exc}")
        return config, tuple(notices)

    def with_value(self, name: str, value: object) -> WalkConfig:
        """A copy with one field changed (validated; the integer fields take whole floats).

        Parameters
        ----------
        name : str
            A field name.
        value : object
            Its new value, in the field's SI unit.

        Returns
        -------
        WalkConfig
            The copy.

        Raises
        ------
        ConfigError
            The value is out of range or inconsistent with the other fields.
        """
        if name not in _NAMES:
            raise ConfigError(f"unknown setting {_shown(name)} (known: {', '.join(_NAMES)})")
        if name in _INTEGERS and isinstance(value, float) and value.is_integer():
            value = int(value)
        return replace(self, **{name: value})  # type: ignore[arg-type]  # __post_init__ validates


_NAMES = tuple(f.name for f in fields(WalkConfig))


def _shown(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "…"


def _text(value: object) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _parse(key: object, raw: object) -> object:
    """One setting's value: a direction name, a yes/no, an integer or a float (checked against its range)."""
    if not isinstance(key, str) or key not in _NAMES:
        raise ConfigError(f"unknown setting {_shown(key)} (known: {', '.join(_NAMES)})")
    text = raw[-1] if isinstance(raw, list) and raw else raw
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise ConfigError(f"{key} must be UTF-8 text (got {_shown(text)})") from None
    if not isinstance(text, str):
        raise ConfigError(f"{key} must be text (got {_shown(text)})")
    if key in ("direction", "adaptation"):
        return text
    if key == "pushed":
        if text not in ("0", "1"):
            raise ConfigError(f"pushed must be 0 or 1 (got {_shown(text)})")
        return text == "1"
    rng = WALK_FIELDS[key]
    try:
        number = float(text)
    except ValueError:
        raise ConfigError(f"{key} must be a number in [{rng.lo:g}, {rng.hi:g}] (got {_shown(text)})") from None
    if key in _INTEGERS and number.is_integer():
        return int(number)
    return number


@dataclass(frozen=True, eq=False)
class WalkView:
    """What the walking view draws of one walk (m samples every 10 ms; n footsteps; x forward, y left, m).

    Attributes
    ----------
    result : WalkResult
        The walk itself.
    soles : ndarray (n, 4, 2)
        Each planned footprint's sole corners (NAO's foot about the ankle, turned by the footstep's heading).
    sides : tuple of str
        ``"left"`` / ``"right"`` per footstep.
    landings : ndarray (n - 2, 2)
        Measured ankle position at each step's touch-down (NaN where it did not land).
    t : ndarray (m,)
        s.
    com, com_plan, cop, dcm, dcm_plan : ndarray (m, 2)
        Measured CoM, planned CoM, CoP (NaN without contact), measured and planned DCM, (x, y).
    support_lo, support_hi : ndarray (m, 2)
        The plan's support (the footprints on the ground at that time): its smallest and largest x and y.
    push_at : ndarray (2,) or None
        CoM (x, y) at the push's onset, and ``push_dir`` its unit direction; None without a push.
    push_dir : ndarray (2,) or None
    push_time : float or None
        The push's onset, s.
    """

    result: WalkResult
    soles: FloatArray
    sides: tuple[str, ...]
    landings: FloatArray
    t: FloatArray
    com: FloatArray
    com_plan: FloatArray
    cop: FloatArray
    dcm: FloatArray
    dcm_plan: FloatArray
    support_lo: FloatArray
    support_hi: FloatArray
    push_at: FloatArray | None
    push_dir: FloatArray | None
    push_time: float | None

    @property
    def verdict(self) -> str:
        """One line: fell (when) or walked, the steps landed and the distance (plain text)."""
        r = self.result
        landed = f"{r.steps_taken} of {self.landings.shape[0]} touch-downs"
        if r.fell:
            return f"fell at t = {r.fall_time:.2f} s ({landed})"
        return f"walked {r.distance:.3f} m, did not fall ({landed}, {r.mean_speed:.3f} m/s)"


def _sole(x: float, y: float, yaw: float) -> FloatArray:
    corners = np.array(
        [
            [-NAO_FOOT.heel, -NAO_FOOT.width / 2],
            [NAO_FOOT.toe, -NAO_FOOT.width / 2],
            [NAO_FOOT.toe, NAO_FOOT.width / 2],
            [-NAO_FOOT.heel, NAO_FOOT.width / 2],
        ]
    )
    c, s = math.cos(yaw), math.sin(yaw)
    return corners @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def _dcm(t: FloatArray, c: FloatArray, omega: float) -> FloatArray:
    if t.size < 2:
        return c.copy()
    return c + np.gradient(c, t, axis=0) / omega


def walk_view(result: WalkResult) -> WalkView:
    """What the view draws of ``result`` (see :class:`WalkView`).

    Parameters
    ----------
    result : WalkResult
        A finished (or fallen) walk of :func:`~biped_balance.mujoco.walk.run_walk`.

    Returns
    -------
    WalkView
        Footprints, touch-downs, CoM / CoP / DCM paths and the plan's support over time.
    """
    spec = result.spec
    plan = spec.plan()
    # the plan's footsteps: an adaptive walk's adjusted ones are commanded in the frame of the IK's
    # kinematic copy, not the world's; where its feet landed are the touch-downs
    soles = np.array([_sole(float(x), float(y), float(a)) for (x, y), a in zip(plan.positions, plan.yaw, strict=True)])
    t = np.asarray(result.t, dtype=float)
    omega = math.sqrt(G / spec.com_height)
    com, com_plan = np.asarray(result.com[:, :2], dtype=float), np.asarray(result.com_plan, dtype=float)
    phases = support_phases(plan)
    k = np.clip(np.searchsorted(phases.ends, t, side="right"), 0, len(phases.kinds) - 1)
    lo, hi = np.empty((t.size, 2)), np.empty((t.size, 2))
    for i, phase in enumerate(k):
        corners = soles[np.unique(phases.feet[phase])].reshape(-1, 2)
        lo[i], hi[i] = corners.min(axis=0), corners.max(axis=0)
    push_at = push_dir = push_time = None
    push = result.push
    if push is not None:
        singles = [i for i, kind in enumerate(phases.kinds) if kind == "single"]
        i = singles[push.step - 1]
        push_time = float(phases.starts[i] + push.phase * (phases.ends[i] - phases.starts[i]))
        stance = int(phases.feet[i, 0])
        yaw = float(plan.yaw[stance])
        forward = np.array([math.cos(yaw), math.sin(yaw)])
        left = np.array([-forward[1], forward[0]])
        inward = left if plan.sides[stance] == "left" else -left
        push_dir = {"forward": forward, "backward": -forward, "inward": inward, "outward": -inward}[push.direction]
        j = int(np.clip(np.searchsorted(t, push_time), 0, max(t.size - 1, 0)))
        push_at = com[j].copy() if t.size else np.zeros(2)
    return WalkView(
        result=result,
        soles=soles,
        sides=tuple(plan.sides),
        landings=np.asarray(result.landings, dtype=float),
        t=t,
        com=com,
        com_plan=com_plan,
        cop=np.asarray(result.cop, dtype=float),
        dcm=_dcm(t, com, omega),
        dcm_plan=_dcm(t, com_plan, omega),
        support_lo=lo,
        support_hi=hi,
        push_at=push_at,
        push_dir=push_dir,
        push_time=push_time,
    )


def simulate_walk(config: WalkConfig, *, pushed: bool | None = None) -> WalkView:
    """Walk ``config``'s walk in MuJoCo (with its push unless told otherwise) and make its view.

    Parameters
    ----------
    config : WalkConfig
        The view's state.
    pushed : bool or None, keyword-only
        Apply the push (None: as ``config.pushed`` says; False: the unpushed walk).

    Returns
    -------
    WalkView

    Raises
    ------
    ImportError
        MuJoCo (the ``mujoco`` extra) is not installed.
    ParameterError
        The walk's own checks (one line).
    """
    push = config.push() if pushed is None or pushed else None
    return walk_view(run_walk(config.spec(), push=push, adaptation=config.adaptation))


class WalkExplorer:
    """Runs the view's walks on a worker thread and caches them (shared by the tabs).

    The unpushed walk is cached per walk spec, the pushed one per spec and push,
    ``cache_size`` each (a second request for the same walk, from any tab, waits
    for the same computation).

    Parameters
    ----------
    cache_size : int, keyword-only
        Walks kept per kind (unpushed, pushed).
    workers : int, keyword-only
        Worker threads (a walk holds the interpreter: one by default).
    """

    def __init__(self, *, cache_size: int = 8, workers: int = 1) -> None:
        from biped_balance.explore.compute import _DaemonPool

        self._size = cache_size
        self._lock = threading.Lock()
        self._cache: OrderedDict[tuple[Any, ...], Future[WalkView]] = OrderedDict()
        self._pool = _DaemonPool(workers, "explorer-walk")

    def close(self) -> None:
        """Stop the worker threads (queued walks are dropped; a running one finishes)."""
        self._pool.shutdown()

    def walk(self, config: WalkConfig, *, pushed: bool | None = None) -> Future[WalkView]:
        """The walk of ``config`` (:func:`simulate_walk`), cached.

        Parameters
        ----------
        config : WalkConfig
            The view's state.
        pushed : bool or None, keyword-only
            As in :func:`simulate_walk`.

        Returns
        -------
        concurrent.futures.Future of WalkView
            Done at once when cached; the same future for the same walk.
        """
        push = config.push() if pushed is None or pushed else None
        key: tuple[Any, ...] = ("pushed" if push else "unpushed", config.spec(), config.adaptation, push)
        with self._lock:
            hit = self._cache.get(key)
            if hit is not None and not hit.cancelled():
                self._cache.move_to_end(key)
                return hit
            future = self._pool.submit(partial(simulate_walk, config, pushed=push is not None))
            self._cache[key] = future
            same = [k for k in self._cache if k[0] == key[0]]
            for old in same[: max(len(same) - self._size, 0)]:
                del self._cache[old]
            return future

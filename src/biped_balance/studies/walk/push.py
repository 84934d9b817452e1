"""The largest push NAO's (or an imported robot's) MuJoCo walk recovers from, per direction and phase.

IHMC's quick push protocol (``AvatarQuickPushRecoveryWalkingTest``, ihmc-open-robotics-software):
the torso is pushed for 0.05 s with the force ``Δv m / 0.05`` (``m`` the robot's mass) at 20, 45
and 70 % of a step's single support, forward, backward, inward (towards the stance foot) and
outward; Atlas survives Δv 0.8, 0.8, 0.3 and 0.5-0.6 m/s (:data:`~biped_balance.studies.polar.study.ATLAS_ANCHORS`).

IHMC's long protocol (``AvatarPushRecoveryWithCrossOverWalkingTest``): pushes lasting 0.8 × the
swing time (the single support), starting at 10 % of it, step adjustment and cross-over steps
allowed; Atlas survives Δv 1.2 forward, 1.3 backward, 0.45 inward, 0.35 outward
(:data:`ATLAS_LONG`).  :func:`protocol_spec` gives either protocol's spec.

Here the walk is :func:`~biped_balance.mujoco.walk.run_walk` with a
:class:`~biped_balance.mujoco.walk.WalkPush` on one step and the spec's ``adaptation``: ``"none"``
(fixed timing: the planned footsteps and step times), ``"location"`` or ``"location+timing"``
(online step adjustment, :mod:`biped_balance.mujoco.walk_adapt`, cross-over allowed).
A push is *recovered* when the walk reaches its end without a fall.  Per
direction and phase, the largest recovered Δv is bracketed by bisection on ``[0, dv_max]``: the
unpushed walk must recover and ``dv_max`` must fall (otherwise the limit is reported as at least
``dv_max``, ``bracketed`` False); the bisection then halves the bracket until it is narrower than
``tolerance``.  It assumes recovery is monotone in Δv (the limit is the edge of the bracket it
found; a recovered island above a fall is not searched).

The physical ceiling (:func:`lip_ceiling`, :mod:`biped_balance.control.gait.ceiling`): per direction
and onset, the largest Δv that any stepping strategy captures on the LIP of the walk's CoM height with
NAO's sole (toe 0.10 m, heel 0.05 m, half-width 0.044 m), NAO's step bounds
(:data:`~biped_balance.control.gait.footsteps.NAO_GAIT`: ±0.08 m, ankle separation 0.088-0.16 m, no
cross-over) and its shortest single support (0.25 s), unlimited steps, from the DCM of the walk's ZMP
preview plan at the onset.  Another robot's walk (``WalkSpec.robot``, :mod:`biped_balance.mujoco.walk_robot`)
is pushed the same way with its own mass, single support, sole, step bounds and control period
(:func:`run` with its model; fixed timing only: the adaptive walk is NAO's).

Δv is compared across robots as ``Δv / sqrt(g h)`` (:func:`~biped_balance.model.support.normalised_dv`)
with ``h`` the walk's CoM height (``com_height`` of :class:`~biped_balance.mujoco.walk.WalkSpec`) for NAO and
:data:`~biped_balance.studies.polar.study.ATLAS_COM_HEIGHT` for Atlas.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from biped_balance.control.gait.ceiling import PushCeiling
from biped_balance.model.params import ParameterError
from biped_balance.model.support import normalised_dv
from biped_balance.mujoco.walk import PUSH_DIRECTIONS, WalkPush, WalkSpec, robot_mass, run_walk, walk_model

__all__ = [
    "ATLAS_LONG",
    "CEILING_STEPS",
    "LONG_DURATION",
    "LONG_PHASE",
    "PROTOCOLS",
    "QUICK_PHASES",
    "PushLimit",
    "WalkPushResult",
    "WalkPushSpec",
    "bisections",
    "lip_ceiling",
    "protocol_spec",
    "run",
]

QUICK_PHASES = (0.2, 0.45, 0.7)
"""IHMC's quick-push onsets, fractions of the single support."""
PROTOCOLS = ("quick", "long")
"""IHMC's two walking push protocols (module docstring)."""
LONG_PHASE = 0.1
"""The long push's onset, fraction of the swing (single support)."""
LONG_DURATION = 0.8
"""The long push's duration, fraction of the swing time."""
ATLAS_LONG = {"forward": 1.2, "backward": 1.3, "inward": 0.45, "outward": 0.35}
"""Δv Atlas survives in the long protocol (``AvatarPushRecoveryWithCrossOverWalkingTest``), m/s."""

G = 9.81
"""Gravity, m/s² (MuJoCo's model)."""
CEILING_STEPS: int | None = None
"""Steps the LIP ceiling allows (None: unlimited; :func:`~biped_balance.control.gait.ceiling.push_ceiling`)."""


@dataclass(frozen=True)
class WalkPushSpec:
    """What ``walk --pushes`` computes.

    Attributes
    ----------
    walk : WalkSpec
        The walk pushed (default: ``biped-balance walk``'s, 10 steps).
    step : int
        The step pushed, 1-based, within [1, ``walk.steps``] (IHMC pushes a step of a walk under way).
    directions : tuple of str
        Some of :data:`~biped_balance.mujoco.walk.PUSH_DIRECTIONS`, each once.
    phases : tuple of float
        Push onsets, fractions of the single support within [0, 1], each once.
    dv_max : float
        Top of the search, m/s, within (0, 10].
    tolerance : float
        The bisection stops when the bracket is narrower, m/s, within [0.001, dv_max].
    duration : float
        Push length, s (IHMC's 0.05 s), within [0.001, 0.5].
    protocol : str
        One of :data:`PROTOCOLS`: whose Atlas figures the table is compared with (the phases and
        duration are the spec's own; :func:`protocol_spec` sets them).
    adaptation : str
        One of :data:`~biped_balance.mujoco.walk_adapt.ADAPTATIONS`.
    stance_cop : bool
        With an adaptation, the stance CoP in its QP (:data:`~biped_balance.mujoco.walk_adapt.STANCE_COP`,
        commanded); False: the point-foot QP.
    """

    walk: WalkSpec = field(default_factory=WalkSpec)
    step: int = 4
    directions: tuple[str, ...] = PUSH_DIRECTIONS
    phases: tuple[float, ...] = QUICK_PHASES
    dv_max: float = 1.6
    tolerance: float = 0.025
    duration: float = 0.05
    protocol: str = "quick"
    adaptation: str = "none"
    stance_cop: bool = False

    def __post_init__(self) -> None:
        from biped_balance.mujoco.walk_adapt import ADAPTATIONS

        if not isinstance(self.stance_cop, bool) or (self.stance_cop and self.adaptation == "none"):
            raise ParameterError(f"stance_cop must be a bool, True only with an adaptation (got {self.stance_cop!r})")
        if self.protocol not in PROTOCOLS:
            raise ParameterError(f"protocol must be one of {', '.join(PROTOCOLS)} (got {self.protocol!r})")
        if self.adaptation not in ADAPTATIONS:
            raise ParameterError(f"adaptation must be one of {', '.join(ADAPTATIONS)} (got {self.adaptation!r})")
        if not isinstance(self.walk, WalkSpec):
            raise ParameterError(f"walk must be a WalkSpec (got {type(self.walk).__name__})")
        if self.walk.robot is not None and self.adaptation != "none":
            raise ParameterError(
                f"adaptation must be none for robot {self.walk.walker.label} (the adaptive walk is NAO's) "
                f"(got {self.adaptation!r})"
            )
        steps = int(self.walk.steps)
        if isinstance(self.step, bool) or not isinstance(self.step, (int, np.integer)) or not 1 <= self.step <= steps:
            raise ParameterError(f"step must be an integer within [1, {steps}], the walk's steps (got {self.step!r})")
        bad = [d for d in self.directions if d not in PUSH_DIRECTIONS]
        if bad or not self.directions or len(set(self.directions)) != len(self.directions):
            got = ", ".join(map(str, self.directions)) or "none"
            raise ParameterError(f"directions must be distinct ones of {', '.join(PUSH_DIRECTIONS)} (got {got})")
        if not self.phases or len(set(self.phases)) != len(self.phases):
            raise ParameterError(f"phases must be distinct fractions within [0, 1] (got {self.phases!r})")
        for p in self.phases:
            WalkPush(phase=p)  # validates each within [0, 1]
        d = self.dv_max
        if not (isinstance(d, (int, float)) and not isinstance(d, bool) and math.isfinite(d) and 0 < d <= 10):
            raise ParameterError(f"dv_max must be within (0, 10] m/s (got {d!r})")
        WalkPush(duration=self.duration)  # validates it
        t = self.tolerance
        ok = isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t)
        if not (ok and 0.001 <= t <= self.dv_max):
            raise ParameterError(f"tolerance must be within [0.001, dv_max = {self.dv_max:g}] m/s (got {t!r})")

    def push(self, direction: str, phase: float, dv: float) -> WalkPush:
        """The push of one trial.

        Parameters
        ----------
        direction : str
            One of :data:`~biped_balance.mujoco.walk.PUSH_DIRECTIONS`.
        phase : float
            Onset, fraction of the single support.
        dv : float
            Velocity change, m/s.

        Returns
        -------
        WalkPush
            On the spec's ``step``, lasting its ``duration``.
        """
        return WalkPush(direction=direction, phase=phase, dv=dv, duration=self.duration, step=self.step)


@dataclass(frozen=True)
class PushLimit:
    """The largest recovered Δv of one direction and phase.

    Attributes
    ----------
    direction : str
        One of :data:`~biped_balance.mujoco.walk.PUSH_DIRECTIONS`.
    phase : float
        Push onset, fraction of the single support.
    recovered : float
        The largest Δv tried that the walk recovered from, m/s (0 at least: the unpushed walk).
    fell : float or None
        The smallest Δv tried that made it fall, m/s (``recovered < fell``); None when ``dv_max``
        did not (then ``bracketed`` is False).
    bracketed : bool
        Whether the limit lies in ``[recovered, fell)``.
    trials : int
        Walks run for this limit.
    fall_time : float or None
        When the walk pushed by ``fell`` fell, s.
    """

    direction: str
    phase: float
    recovered: float
    fell: float | None
    bracketed: bool
    trials: int
    fall_time: float | None


@dataclass(frozen=True, eq=False)
class WalkPushResult:
    """The quick-protocol table.

    Attributes
    ----------
    spec : WalkPushSpec
        What was asked.
    limits : tuple of PushLimit
        One per direction and phase, directions outer.
    mass : float
        The robot's mass, kg (the force is ``Δv mass / duration``).
    unpushed_fell : bool
        Whether the walk fell without a push (then no limit is meaningful; every ``recovered`` is 0).
    walks : int
        Walks run in all (the unpushed one included).
    elapsed_s : float
        Wall time, s.
    """

    spec: WalkPushSpec
    limits: tuple[PushLimit, ...]
    mass: float
    unpushed_fell: bool
    walks: int
    elapsed_s: float

    @property
    def com_height(self) -> float:
        """The walk's CoM height, m: the ``h`` of Δv/√(gh)."""
        return float(self.spec.walk.com_height)

    def normalised(self, dv: float) -> float:
        """``dv / sqrt(g h)`` with the walk's CoM height.

        Parameters
        ----------
        dv : float
            Velocity change, m/s.

        Returns
        -------
        float
            Dimensionless.
        """
        return float(normalised_dv(dv, com_height=self.com_height, g=G))

    def ceilings(self) -> tuple[PushCeiling, ...]:
        """The LIP ceiling of each limit's push (:func:`lip_ceiling`), in the order of ``limits``.

        Returns
        -------
        tuple of PushCeiling
        """
        return tuple(lip_ceiling(self.spec, lim.direction, lim.phase) for lim in self.limits)

    def worst(self, direction: str) -> PushLimit:
        """The phase with the smallest recovered Δv in ``direction`` (the one a robot passing every phase must pass).

        Parameters
        ----------
        direction : str
            One of the spec's directions.

        Returns
        -------
        PushLimit
            The first such phase on a tie.
        """
        return min((lim for lim in self.limits if lim.direction == direction), key=lambda lim: lim.recovered)

    def comparison(self) -> list[dict[str, Any]]:
        """Per direction: the robot's worst-phase limit and Atlas's figure, both as Δv/√(gh), and their ratio.

        Returns
        -------
        list of dict
            ``direction``, ``robot_dv`` (m/s; the walked robot's, NAO's on defaults), ``robot_phase``,
            ``robot_bracketed``, ``robot_normalised``, ``atlas_dv`` (m/s, low and high),
            ``atlas_normalised`` (low, high), ``ratio`` (the robot's normalised over Atlas's, against
            Atlas's high and low figures: ``[robot/high, robot/low]``), ``ceiling_dv`` (the smallest LIP
            ceiling over the phases, m/s: what a robot passing every phase could at best pass),
            ``ceiling_phase``, ``ceiling_normalised`` and ``atlas_possible`` (whether that ceiling
            beats Atlas's high figure).
        """
        from biped_balance.studies.polar.study import ATLAS_ANCHORS, ATLAS_COM_HEIGHT

        atlas = {a.direction: (a.dv_low, a.dv_high) for a in ATLAS_ANCHORS}
        if self.spec.protocol == "long":
            atlas = {d: (v, v) for d, v in ATLAS_LONG.items()}
        rows = []
        ceilings = list(zip(self.limits, self.ceilings(), strict=True))
        for direction in self.spec.directions:
            worst, (dv_low, dv_high) = self.worst(direction), atlas[direction]
            lim_c, ceiling = min(((lim, c) for lim, c in ceilings if lim.direction == direction), key=lambda x: x[1].dv)
            mine = self.normalised(worst.recovered)
            low, high = (float(v) for v in normalised_dv([dv_low, dv_high], com_height=ATLAS_COM_HEIGHT))
            rows.append(
                {
                    "direction": direction,
                    "robot_dv": worst.recovered,
                    "robot_phase": worst.phase,
                    "robot_bracketed": worst.bracketed,
                    "robot_normalised": mine,
                    "atlas_dv": [dv_low, dv_high],
                    "atlas_normalised": [low, high],
                    "ratio": [mine / high, mine / low],
                    "ceiling_dv": ceiling.dv,
                    "ceiling_phase": lim_c.phase,
                    "ceiling_normalised": self.normalised(ceiling.dv),
                    "atlas_possible": self.normalised(ceiling.dv) > high,
                }
            )
        return rows

    def as_dict(self) -> dict[str, Any]:
        """The ``walk_pushes.json`` contents.

        Returns
        -------
        dict
            The spec, the mass and CoM heights, every limit (with its normalised Δv), the comparison
            with Atlas (:meth:`comparison`), the walks run and the wall time.
        """
        from dataclasses import asdict

        from biped_balance.studies.polar.study import ATLAS_COM_HEIGHT

        spec = self.spec
        return {
            "protocol": (
                "IHMC quick push (AvatarQuickPushRecoveryWalkingTest)"
                if spec.protocol == "quick"
                else "IHMC long push (AvatarPushRecoveryWithCrossOverWalkingTest)"
            )
            + ": torso, force dv m / duration",
            "spec": {
                "walk": asdict(spec.walk),
                "step": spec.step,
                "directions": list(spec.directions),
                "phases": list(spec.phases),
                "dv_max": spec.dv_max,
                "tolerance": spec.tolerance,
                "duration": spec.duration,
                "protocol": spec.protocol,
                "adaptation": spec.adaptation,
                "stance_cop": spec.stance_cop,
            },
            "timing": {
                "none": "fixed (no step adjustment)",
                "location": "step location adapted online, step time fixed",
                "location+timing": "step location and step time adapted online",
            }[spec.adaptation],
            "mass": self.mass,
            "com_height": self.com_height,
            "atlas_com_height": ATLAS_COM_HEIGHT,
            "unpushed_fell": self.unpushed_fell,
            "limits": [
                {
                    **asdict(lim),
                    "recovered_normalised": self.normalised(lim.recovered),
                    "lip_ceiling": asdict(c),
                    "lip_ceiling_normalised": self.normalised(c.dv),
                }
                for lim, c in zip(self.limits, self.ceilings(), strict=True)
            ],
            "lip_ceiling": "N-step capturability of the LIP with NAO's sole and step bounds, unlimited steps, no "
            "cross-over (biped_balance.control.gait.ceiling): the largest dv any stepping strategy captures",
            "comparison": self.comparison(),
            "walks": self.walks,
            "elapsed_s": self.elapsed_s,
        }


def lip_ceiling(spec: WalkPushSpec, direction: str, phase: float, *, steps: int | None = CEILING_STEPS) -> PushCeiling:
    """The LIP's N-step ceiling for one push of the study (module docstring).

    Parameters
    ----------
    spec : WalkPushSpec
        The study (its walk, step pushed and push duration).
    direction : str
        One of :data:`~biped_balance.mujoco.walk.PUSH_DIRECTIONS`.
    phase : float
        Push onset, fraction of the single support.
    steps : int or None, keyword-only
        N, the current step counted (None: unlimited).

    Returns
    -------
    PushCeiling
        ``dv`` the ceiling, m/s; ``dcm`` the planned DCM's offset from the stance ankle along the push
        at the onset, m.
    """
    from biped_balance.control.gait.ceiling import push_ceiling
    from biped_balance.control.gait.footsteps import support_phases
    from biped_balance.control.gait.preview import preview_control
    from biped_balance.mujoco.walk_spec import push_window

    walker = spec.walk.walker  # NAO's: NAO_GAIT, NAO_FOOT, its 10 ms DCM period
    period, foot, g = walker.period, walker.foot, walker.gait
    push = spec.push(direction, phase, 0.0)
    plan = spec.walk.plan()
    phases = support_phases(plan)
    singles = [i for i, kind in enumerate(phases.kinds) if kind == "single"]
    i = singles[spec.step - 1]
    _, _, unit = push_window(plan, push, 1e-3)
    pattern = preview_control(plan, com_height=spec.walk.com_height, period=period)
    omega = math.sqrt(G / spec.walk.com_height)
    single = float(phases.ends[i] - phases.starts[i])
    onset = float(phases.starts[i]) + phase * single
    k = min(round(onset / period), pattern.com.shape[0] - 1)
    stance = np.asarray(plan.positions[int(phases.feet[i, 0])], dtype=float)
    dcm = float((pattern.com[k] + pattern.com_velocity[k] / omega - stance) @ unit)
    reach, advances = {
        "forward": (foot.toe, (g.step_length, g.step_length)),
        "backward": (foot.heel, (g.step_length_back, g.step_length_back)),
        "outward": (foot.width / 2, (g.max_width, -g.min_width)),
        "inward": (foot.width / 2, (-g.min_width, g.max_width)),
    }[direction]
    return push_ceiling(
        dcm=dcm,
        elapsed=phase * single,
        duration=spec.duration,
        omega=omega,
        reach=reach,
        advances=advances,
        min_step_time=g.step_time,
        steps=steps,
    )


def protocol_spec(protocol: str, walk: WalkSpec, *, adaptation: str = "none", **options: Any) -> WalkPushSpec:
    """The spec of one of IHMC's protocols on ``walk``.

    Parameters
    ----------
    protocol : {"quick", "long"}
        Quick: 0.05 s pushes at :data:`QUICK_PHASES`; long: pushes of :data:`LONG_DURATION` × the
        single support from :data:`LONG_PHASE` of it.
    walk : WalkSpec
        The walk.
    adaptation : str, keyword-only
        One of :data:`~biped_balance.mujoco.walk_adapt.ADAPTATIONS`.
    **options
        Other :class:`WalkPushSpec` fields (``step``, ``directions``, ``dv_max``, ``tolerance``).

    Returns
    -------
    WalkPushSpec

    Raises
    ------
    ParameterError
        For an unknown protocol or adaptation, or a long push over 0.5 s (a single support over 0.625 s).
    """
    if protocol not in PROTOCOLS:
        raise ParameterError(f"protocol must be one of {', '.join(PROTOCOLS)} (got {protocol!r})")
    if protocol == "long":
        swing = float(walk.step_time - walk.double_support)
        options = {"phases": (LONG_PHASE,), "duration": round(LONG_DURATION * swing, 3), **options}
    return WalkPushSpec(walk=walk, protocol=protocol, adaptation=adaptation, **options)


def bisections(spec: WalkPushSpec) -> int:
    """Walks of the bisection of one bracketed limit after the walk at ``dv_max``.

    Parameters
    ----------
    spec : WalkPushSpec
        The study.

    Returns
    -------
    int
        ``ceil(log2(dv_max / tolerance))`` (0 when the tolerance is ``dv_max``).
    """
    return max(0, math.ceil(math.log2(spec.dv_max / spec.tolerance) - 1e-9))


def run(spec: WalkPushSpec, *, progress: bool = True, model: Any | None = None) -> WalkPushResult:
    """Bisect the largest recovered Δv of each direction and phase (module docstring).

    Parameters
    ----------
    spec : WalkPushSpec
        What to compute.
    progress : bool, keyword-only
        Show a progress bar (one step per walk).
    model : mujoco.MjModel or None, keyword-only
        The walking model: NAO's :func:`~biped_balance.mujoco.walk.walk_model` by default (compiled
        here); for another robot (``spec.walk.robot``) its
        :func:`~biped_balance.mujoco.walk_robot.robot_walk` model, required (``hip_yaw=spec.walk.steered``).
        The push's force is ``Δv m / duration`` with ``m`` this model's mass, its onsets fractions of
        the robot's own single support.

    Returns
    -------
    WalkPushResult

    Raises
    ------
    ParameterError
        Another robot's study without its model.

    Notes
    -----
    Ctrl-C stops it within one walk (a walk of 10 steps takes a few seconds): the
    ``KeyboardInterrupt`` propagates and nothing is returned.
    """
    start = time.perf_counter()
    if model is None:
        if spec.walk.robot is not None:
            raise ParameterError(f"a push study of robot {spec.walk.walker.label} needs its model (robot_walk)")
        model = walk_model(hip_yaw=spec.walk.steered)
    mass = robot_mass(model)
    per_limit = 1 + bisections(spec)
    from biped_balance.mujoco.walk_adapt import STANCE_COP

    stance_cop = STANCE_COP if spec.stance_cop else None
    cells = [(d, p) for d in spec.directions for p in spec.phases]
    label = f"walk pushes ({spec.protocol}, {spec.adaptation})"
    bar = tqdm(total=1 + len(cells) * per_limit, desc=label, disable=not progress, unit="walk")
    walks = 0

    def falls(push: WalkPush | None) -> tuple[bool, float]:
        nonlocal walks
        result = run_walk(spec.walk, model=model, push=push, adaptation=spec.adaptation, stance_cop=stance_cop)
        walks += 1
        bar.update(1)
        return result.fell, result.fall_time

    try:
        unpushed_fell, _ = falls(None)
        limits = []
        for direction, phase in cells:
            n = 0
            if unpushed_fell:
                limits.append(PushLimit(direction, phase, 0.0, 0.0, False, 0, None))
                continue
            lo, hi = 0.0, spec.dv_max
            fell, when = falls(spec.push(direction, phase, hi))
            n += 1
            if not fell:
                limits.append(PushLimit(direction, phase, hi, None, False, n, None))
                continue
            hi_time = when
            while hi - lo > spec.tolerance * (1 + 1e-9):  # the bracket halves exactly to dv_max / 2^k
                mid = 0.5 * (lo + hi)
                fell, when = falls(spec.push(direction, phase, mid))
                n += 1
                if fell:
                    hi, hi_time = mid, when
                else:
                    lo = mid
            limits.append(PushLimit(direction, phase, lo, hi, True, n, hi_time))
    finally:
        bar.close()
    return WalkPushResult(
        spec=spec,
        limits=tuple(limits),
        mass=mass,
        unpushed_fell=unpushed_fell,
        walks=walks,
        elapsed_s=time.perf_counter() - start,
    )

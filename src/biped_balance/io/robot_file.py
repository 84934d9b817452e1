"""Robot files: a humanoid's two-link equivalent, foot, limits and provenance as TOML.

A robot file is what ``biped-balance robot import`` writes and what
``--robot FILE`` reads.  Reading is strict: every table and key is known,
every number is checked, and the first problem is one line naming the key and
its allowed range (:class:`RobotFileError`).

Layout (all SI)::

    format = "biped-balance robot 1"
    name = "..."
    [params]        the fields of TwoLinkParams but the armature Ja1, Ja2 (in [armature])
    [foot]          toe, heel, sole_height, width, mass, com_x, com_z (see model.foot.Foot)
    [limits]        torque = [ankle, hip] N·m (both legs summed), velocity = [ankle, hip] rad/s
                    (optional: absent = none), q1_range, q2_range = [lo, hi] rad (optional)
    [control]       dcm_period s
    [armature]      ankle, hip: reflected rotor inertia of the lumped joints, kg·m² (both legs summed)
    [offsets]       what the two-link model ignores: CoM offsets off the link axes, m, and the rest
    [frontal]       optional: the frontal (lateral) model, every field of
                    biped_balance.model.frontal_params.FrontalParams by its name (ranges as
                    [lo, hi]; inf: no velocity limit, [-inf, inf]: no range); absent = none
    [joints]        the names in the source file (optional; hip_roll, ankle_roll with [frontal];
                    hip_yaw: the hip yaw joints the MuJoCo walk steers with, optional)
    [source]        file, sha256, date, and optionally repository, commit, licence, url, notes

The format string stays "biped-balance robot 1" with ``[frontal]``: every file
without it reads as before (``frontal`` None), and a reader that predates it
already refuses a file with it, naming the table (unknown key 'frontal'), so no
reader can drop the lateral data unnoticed.

The sign convention is the toolkit's: ``q1`` is the leg line (ankle to hip)
from the vertical, positive leaning forward (+x), ``q2`` the trunk relative to
it.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from biped_balance.model.foot import Foot
from biped_balance.model.frontal_params import FRONTAL_MASS_TOLERANCE, FrontalParams, pairing_error
from biped_balance.model.params import ACTUATOR_RANGES, ParameterError, TwoLinkParams

__all__ = [
    "FORMAT",
    "FRONTAL_MASS_TOLERANCE",
    "JointNames",
    "Offsets",
    "Provenance",
    "RobotFile",
    "RobotFileError",
    "describe",
    "read_robot",
    "robot_from_dict",
    "robot_to_dict",
    "robot_toml",
    "write_robot",
]

FORMAT = "biped-balance robot 1"


class RobotFileError(ParameterError):
    """A robot file is unreadable or a value in it is out of range."""


Pair = tuple[float, float]


@dataclass(frozen=True)
class Offsets:
    """What the two-link equivalent leaves out, at the standing pose (m unless stated).

    Attributes
    ----------
    leg_com_forward, trunk_com_forward : float
        CoM of the legs (trunk) ahead of the ankle-hip line (the hip, along
        the leg line's normal), m; the two-link model puts both on the axis.
    com_lateral : float
        Whole-body CoM to the side of the mid-point of the ankles, m.
    leg_tilt : float
        Leg line (ankle to hip) from the vertical at the standing pose, rad
        (positive forward); the equivalent is measured along this line.
    gravity_torque : float
        Ankle torque the off-axis CoMs need at q = 0, N·m (g (m1 d1 + m2 d2)).
    total_mass : float
        All bodies including the feet, kg.
    com_height : float
        Whole-body CoM above the sole, m.
    """

    leg_com_forward: float = 0.0
    trunk_com_forward: float = 0.0
    com_lateral: float = 0.0
    leg_tilt: float = 0.0
    gravity_torque: float = 0.0
    total_mass: float = 0.0
    com_height: float = 0.0


@dataclass(frozen=True)
class JointNames:
    """The source file's names: (left, right) pairs, the knee angle held (rad; None: as posed), the pose used.

    ``hip_roll`` and ``ankle_roll`` are the roll joints the ``[frontal]`` table was lumped between;
    ``hip_yaw`` the hip yaw hinges the MuJoCo walk frees to steer the feet
    (:func:`~biped_balance.mujoco.walk_robot.robot_walk`; None: none recorded, the walk looks for them).
    """

    ankle: tuple[str, str] = ("", "")
    hip: tuple[str, str] = ("", "")
    knee: tuple[str, str] | None = None
    knee_angle: float | None = None
    foot_body: tuple[str, str] | None = None
    pose: str = "zero"
    hip_roll: tuple[str, str] | None = None
    ankle_roll: tuple[str, str] | None = None
    hip_yaw: tuple[str, str] | None = None


@dataclass(frozen=True)
class Provenance:
    """Where the numbers come from."""

    file: str
    sha256: str
    date: str
    repository: str = ""
    commit: str = ""
    licence: str = ""
    url: str = ""
    notes: str = ""


@dataclass(frozen=True)
class RobotFile:
    """A robot's two-link equivalent and everything the toolkit needs with it.

    Attributes
    ----------
    name : str
    params : TwoLinkParams
    foot : Foot
        Sole geometry relative to the ankle axis and the feet's mass and CoM.
    torque_limit : (float, float)
        [ankle, hip], N·m, summed over both legs.
    velocity_limit : (float, float)
        [ankle, hip], rad/s (inf: none given).
    joint_range : ((lo, hi), (lo, hi)) or None
        Ranges of q1 and q2, rad, the tighter of the two legs.
    dcm_period : float
        Period of the robot's joint-level control loop, s.
    armature : (float, float)
        Reflected rotor inertia [ankle, hip], kg·m², summed over both legs:
        ``params.Ja1``, ``params.Ja2``.  Give it here or in ``params``; the
        other follows (both, different: an error).
    offsets : Offsets
    joints : JointNames
    source : Provenance
    frontal : FrontalParams or None
        The frontal (lateral) model; None for a file without ``[frontal]``
        (see :func:`biped_balance.cli.common.require_frontal`).
    """

    name: str
    params: TwoLinkParams
    foot: Foot
    torque_limit: Pair
    velocity_limit: Pair = (math.inf, math.inf)
    joint_range: tuple[Pair, Pair] | None = None
    dcm_period: float = 0.01
    armature: Pair = (0.0, 0.0)
    offsets: Offsets = field(default_factory=Offsets)
    joints: JointNames = field(default_factory=JointNames)
    source: Provenance = field(default_factory=lambda: Provenance("", "", ""))
    frontal: FrontalParams | None = None

    def __post_init__(self) -> None:
        if not self.name.strip():
            raise RobotFileError("name must be a non-empty string")
        for label, pair, allow_inf in (
            ("limits.torque", self.torque_limit, False),
            ("limits.velocity", self.velocity_limit, True),
        ):
            low, high, unit = ACTUATOR_RANGES[label.removeprefix("limits.")]
            if len(pair) != 2 or not all(low <= v <= high or (allow_inf and v == math.inf) for v in pair):
                none = " (or inf: none)" if allow_inf else ""
                raise RobotFileError(
                    f"{label} must be two numbers within [{low:g}, {high:g}] {unit}{none} (got {list(pair)})"
                )
        if self.joint_range is not None:
            for i, (lo, hi) in enumerate(self.joint_range):
                if not lo < 0 < hi:
                    raise RobotFileError(f"limits.q{i + 1}_range must satisfy lo < 0 < hi (got [{lo}, {hi}])")
        if not (math.isfinite(self.dcm_period) and 0 < self.dcm_period <= 1):
            raise RobotFileError(f"control.dcm_period must be within (0, 1] s (got {self.dcm_period})")
        if not all(math.isfinite(v) and v >= 0 for v in self.armature):
            raise RobotFileError(f"armature must be finite and >= 0 kg·m² (got {list(self.armature)})")
        if self.frontal is not None:
            self._check_frontal(self.frontal)
        # one armature: the model's (params.Ja1, Ja2) and this table's
        in_params = (self.params.Ja1, self.params.Ja2)
        armature = (float(self.armature[0]), float(self.armature[1]))
        if in_params != armature:
            if in_params == (0.0, 0.0):
                object.__setattr__(self, "params", replace(self.params, Ja1=armature[0], Ja2=armature[1]))
            elif armature == (0.0, 0.0):
                object.__setattr__(self, "armature", in_params)
            else:
                raise RobotFileError(f"armature {list(armature)} differs from params Ja1, Ja2 = {list(in_params)}")

    def _check_frontal(self, frontal: FrontalParams) -> None:
        """The ``[frontal]`` table describes this robot: its gravity, and its mass within 10 %."""
        whole = self.params.m1 + self.params.m2 + self.foot.mass
        reason = pairing_error(self.params.g, whole, frontal)
        if reason is not None:
            raise RobotFileError(reason)


_ARMATURE = ("Ja1", "Ja2")
_TABLES = ("params", "foot", "limits", "control", "armature", "offsets", "frontal", "joints", "source")
_TOP = ("format", "name", *_TABLES)


def _number(table: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RobotFileError(f"{table}.{key} must be a finite number (got {value!r})")
    return float(value)


def _pair(table: str, key: str, value: Any) -> Pair:
    if not isinstance(value, list) or len(value) != 2:
        raise RobotFileError(f"{table}.{key} must be a list of two numbers (got {value!r})")
    a, b = (_number(table, key, v) for v in value)
    return a, b


def _names(table: str, key: str, value: Any) -> tuple[str, str]:
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, str) and v for v in value)):
        raise RobotFileError(f"{table}.{key} must be a list of two names (got {value!r})")
    return value[0], value[1]


def _keys(table: str, got: Any, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, Any]:
    if not isinstance(got, dict):
        raise RobotFileError(f"{table} must be a table (got {got!r})")
    unknown = sorted(set(got) - set(required) - set(optional))
    if unknown:
        raise RobotFileError(f"{table}: unknown key {unknown[0]!r}; allowed: {', '.join(required + optional)}")
    missing = [k for k in required if k not in got]
    if missing:
        raise RobotFileError(f"{table}: missing key {missing[0]!r}")
    return got


def robot_from_dict(doc: dict[str, Any]) -> RobotFile:
    """A :class:`RobotFile` from the parsed TOML mapping (strict; see module docstring).

    Parameters
    ----------
    doc : dict
        The parsed TOML document.

    Returns
    -------
    RobotFile
        The validated robot.

    Raises
    ------
    RobotFileError
        The first problem, naming its table and key.
    """
    _keys("robot file", doc, ("format", "name", "params", "foot", "limits", "source"), _TABLES[3:])
    if doc["format"] != FORMAT:
        raise RobotFileError(f"format must be {FORMAT!r} (got {doc['format']!r})")
    if not isinstance(doc["name"], str):
        raise RobotFileError(f"name must be a string (got {doc['name']!r})")
    names = tuple(n for n in TwoLinkParams.field_names() if n not in _ARMATURE)  # armature: its own table
    p = _keys("params", doc["params"], names)
    params = TwoLinkParams(**{k: _number("params", k, p[k]) for k in names})
    foot_keys = tuple(f.name for f in fields(Foot))
    f = _keys("foot", doc["foot"], foot_keys)
    foot = Foot(**{k: _number("foot", k, f[k]) for k in foot_keys})
    lim = _keys("limits", doc["limits"], ("torque",), ("velocity", "q1_range", "q2_range"))
    ranges = [lim.get(k) for k in ("q1_range", "q2_range")]
    if (ranges[0] is None) != (ranges[1] is None):
        raise RobotFileError("limits: give both q1_range and q2_range or neither")
    joint_range = None
    if ranges[0] is not None:
        joint_range = (_pair("limits", "q1_range", ranges[0]), _pair("limits", "q2_range", ranges[1]))
    ctl = _keys("control", doc.get("control", {"dcm_period": 0.01}), ("dcm_period",))
    arm = _keys("armature", doc.get("armature", {"ankle": 0.0, "hip": 0.0}), ("ankle", "hip"))
    off_keys = tuple(x.name for x in fields(Offsets))
    off = _keys("offsets", doc.get("offsets", {}), (), off_keys)
    jn = _keys("joints", doc.get("joints", {}), (), tuple(x.name for x in fields(JointNames)))
    joints = JointNames(
        ankle=_names("joints", "ankle", jn["ankle"]) if "ankle" in jn else ("", ""),
        hip=_names("joints", "hip", jn["hip"]) if "hip" in jn else ("", ""),
        knee=_names("joints", "knee", jn["knee"]) if "knee" in jn else None,
        knee_angle=_number("joints", "knee_angle", jn["knee_angle"]) if "knee_angle" in jn else None,
        foot_body=_names("joints", "foot_body", jn["foot_body"]) if "foot_body" in jn else None,
        pose=str(jn.get("pose", "zero")),
        hip_roll=_names("joints", "hip_roll", jn["hip_roll"]) if "hip_roll" in jn else None,
        ankle_roll=_names("joints", "ankle_roll", jn["ankle_roll"]) if "ankle_roll" in jn else None,
        hip_yaw=_names("joints", "hip_yaw", jn["hip_yaw"]) if "hip_yaw" in jn else None,
    )
    prov_keys = tuple(x.name for x in fields(Provenance))
    src = _keys("source", doc["source"], prov_keys[:3], prov_keys[3:])
    for k, v in src.items():
        if not isinstance(v, str):
            raise RobotFileError(f"source.{k} must be a string (got {v!r})")
    return RobotFile(
        name=doc["name"],
        params=params,
        foot=foot,
        torque_limit=_pair("limits", "torque", lim["torque"]),
        velocity_limit=_pair("limits", "velocity", lim["velocity"]) if "velocity" in lim else (math.inf, math.inf),
        joint_range=joint_range,
        dcm_period=_number("control", "dcm_period", ctl["dcm_period"]),
        armature=(_number("armature", "ankle", arm["ankle"]), _number("armature", "hip", arm["hip"])),
        offsets=Offsets(**{k: _number("offsets", k, v) for k, v in off.items()}),
        joints=joints,
        source=Provenance(**src),
        frontal=_frontal(doc["frontal"]) if "frontal" in doc else None,
    )


_FRONTAL_REQUIRED = tuple(f.name for f in fields(FrontalParams) if f.default is MISSING)
_FRONTAL_OPTIONAL = tuple(f.name for f in fields(FrontalParams) if f.default is not MISSING)


def _frontal(table: Any) -> FrontalParams:
    """The ``[frontal]`` table as :class:`FrontalParams` (its own checks name the field)."""
    got = _keys("frontal", table, _FRONTAL_REQUIRED, _FRONTAL_OPTIONAL)
    values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in got.items()}
    try:
        return FrontalParams(**values)
    except ParameterError as exc:
        raise RobotFileError(f"frontal.{exc}") from None


def robot_to_dict(robot: RobotFile) -> dict[str, Any]:
    """The TOML mapping of ``robot`` (inverse of :func:`robot_from_dict`).

    Parameters
    ----------
    robot : RobotFile
        The robot.

    Returns
    -------
    dict
        The TOML mapping (plain types).
    """
    limits: dict[str, Any] = {"torque": list(robot.torque_limit)}
    if all(math.isfinite(v) for v in robot.velocity_limit):
        limits["velocity"] = list(robot.velocity_limit)
    if robot.joint_range is not None:
        limits["q1_range"], limits["q2_range"] = (list(r) for r in robot.joint_range)
    j = robot.joints
    joints: dict[str, Any] = {"pose": j.pose}
    if j.knee_angle is not None:
        joints["knee_angle"] = j.knee_angle
    for key, names in (("ankle", j.ankle), ("hip", j.hip)):
        if all(names):
            joints[key] = list(names)
    if j.knee is not None:
        joints["knee"] = list(j.knee)
    if j.foot_body is not None:
        joints["foot_body"] = list(j.foot_body)
    for key, pair in (("hip_roll", j.hip_roll), ("ankle_roll", j.ankle_roll), ("hip_yaw", j.hip_yaw)):
        if pair is not None:
            joints[key] = list(pair)
    frontal: dict[str, Any] = {}
    if robot.frontal is not None:
        frontal["frontal"] = {
            f.name: list(v) if isinstance(v := getattr(robot.frontal, f.name), tuple) else float(v)
            for f in fields(FrontalParams)
        }
    return {
        "format": FORMAT,
        "name": robot.name,
        "params": {k: v for k, v in robot.params.as_dict().items() if k not in _ARMATURE},
        "foot": {f.name: float(getattr(robot.foot, f.name)) for f in fields(Foot)},
        "limits": limits,
        "control": {"dcm_period": robot.dcm_period},
        "armature": {"ankle": robot.armature[0], "hip": robot.armature[1]},
        "offsets": {f.name: float(getattr(robot.offsets, f.name)) for f in fields(Offsets)},
        **frontal,
        "joints": joints,
        "source": {f.name: getattr(robot.source, f.name) for f in fields(Provenance)},
    }


def robot_toml(robot: RobotFile) -> str:
    """TOML text of ``robot``.

    Parameters
    ----------
    robot : RobotFile
        The robot.

    Returns
    -------
    str
        The TOML text.
    """
    import tomli_w

    return tomli_w.dumps(robot_to_dict(robot))


def read_robot(path: str | os.PathLike[str]) -> RobotFile:
    """Read and validate a robot file; :class:`RobotFileError` names the first problem.

    Parameters
    ----------
    path : str or os.PathLike
        A robot file (TOML).

    Returns
    -------
    RobotFile
        The validated robot: two-link parameters, foot, limits, source.

    Raises
    ------
    RobotFileError
        Unreadable, not TOML, or a missing, unknown or out-of-range field.

    Examples
    --------
    A shipped robot (:func:`biped_balance.robots.robot_preset` reads the same file):

    >>> from importlib import resources
    >>> robot = read_robot(resources.files("biped_balance.robots") / "nao-v5.toml")
    >>> robot.name, round(robot.params.total_mass, 4), robot.torque_limit, robot.dcm_period
    ('nao-v5', 4.6933, (6.046, 6.046), 0.01)
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotFileError(f"cannot read robot file {str(path)!r}: {exc}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(f"robot file {str(path)!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise RobotFileError(f"robot file {str(path)!r} is nested too deeply to be a robot file") from None
    try:
        return robot_from_dict(doc)
    except RobotFileError as exc:
        raise RobotFileError(f"robot file {str(path)!r}: {exc}") from None
    except ParameterError as exc:  # a TwoLinkParams or Foot range
        raise RobotFileError(f"robot file {str(path)!r}: {exc}") from None


def write_robot(robot: RobotFile, path: str | os.PathLike[str]) -> Path:
    """Write ``robot`` atomically as TOML; return the path.

    Parameters
    ----------
    robot : RobotFile
        The robot.
    path : str or os.PathLike
        Where to write.

    Returns
    -------
    Path
        The path written.
    """
    from biped_balance.io.files import atomic_write_text

    return atomic_write_text(path, robot_toml(robot))


def describe(robot: RobotFile) -> str:
    """A human-readable summary of ``robot`` (``biped-balance robot show``).

    Parameters
    ----------
    robot : RobotFile
        The robot.

    Returns
    -------
    str
        Several lines, SI units.
    """
    p, f, o, s = robot.params, robot.foot, robot.offsets, robot.source

    def pair(values: tuple[float, float], unit: str) -> str:
        return " / ".join("none" if not math.isfinite(v) else f"{v:.4g}" for v in values) + f" {unit}"

    lines = [
        f"robot {robot.name}: two-link equivalent (SI units)",
        f"  legs   m1 = {p.m1:.6g} kg, l1 = {p.l1:.6g} m, lc1 = {p.lc1:.6g} m, J1 = {p.J1:.6g} kg·m²",
        f"  trunk  m2 = {p.m2:.6g} kg, l2 = {p.l2:.6g} m, lc2 = {p.lc2:.6g} m, J2 = {p.J2:.6g} kg·m²",
        f"  friction c1, c2 = {p.c1:.4g}, {p.c2:.4g} N·m; v1, v2 = {p.v1:.4g}, {p.v2:.4g} N·m·s/rad; g = {p.g:.4g}",
        f"  foot   toe {f.toe:.4g} m, heel {f.heel:.4g} m, ankle {f.sole_height:.4g} m above the sole, "
        f"width {f.width:.4g} m; feet {f.mass:.4g} kg at ({f.com_x:+.4f}, {f.com_z:+.4f}) m from the ankle",
        f"  limits torque (ankle / hip) {pair(robot.torque_limit, 'N·m')}, "
        f"velocity {pair(robot.velocity_limit, 'rad/s')}",
    ]
    if robot.joint_range is not None:
        (a, b), (c, d) = robot.joint_range
        lines.append(f"         q1 {a:+.4g} … {b:+.4g} rad, q2 {c:+.4g} … {d:+.4g} rad")
    lines += [
        f"  armature (ankle / hip) {pair(robot.armature, 'kg·m²')}; DCM period {1000 * robot.dcm_period:g} ms",
        f"  ignored by the two-link model: leg CoM {1000 * o.leg_com_forward:+.2f} mm and trunk CoM "
        f"{1000 * o.trunk_com_forward:+.2f} mm ahead of the leg line, whole-body CoM {1000 * o.com_lateral:+.2f} mm "
        f"to the side, leg line {o.leg_tilt:+.4f} rad from vertical; holding them needs {o.gravity_torque:+.3f} N·m "
        "at the ankle",
        f"  whole robot {o.total_mass:.5g} kg, CoM {o.com_height:.4f} m above the sole",
        f"  source {s.repository + ': ' if s.repository else ''}{s.file}"
        f"{' @ ' + s.commit if s.commit else ''} ({s.licence or 'licence not given'}), sha256 {s.sha256[:12]}…, "
        f"imported {s.date}",
    ]
    if s.notes:
        lines.append(f"  notes  {s.notes}")
    return "\n".join(lines + _describe_frontal(robot))


def _describe_frontal(robot: RobotFile) -> list[str]:
    """The ``[frontal]`` lines of :func:`describe` (one line saying it is absent)."""
    fp, j = robot.frontal, robot.joints
    if fp is None:
        return ["  frontal model: none in this robot file (robot import --hip-roll-joints, --ankle-roll-joints)"]

    def limit(value: float, unit: str) -> str:
        return f"{value:.4g} {unit}" if math.isfinite(value) else "none"

    def span(r: tuple[float, float]) -> str:
        return f"{r[0]:+.4g} … {r[1]:+.4g} rad" if all(math.isfinite(v) for v in r) else "unlimited"

    names = f" ({', '.join(j.hip_roll)}; {', '.join(j.ankle_roll)})" if j.hip_roll and j.ankle_roll else ""
    return [
        f"  frontal model (per leg, roll about x){names}:",
        f"    leg    {fp.leg_mass:.6g} kg, ankle-roll to hip-roll {fp.leg_length:.6g} m, CoM {fp.leg_com:.6g} m up, "
        f"J {fp.leg_inertia:.6g} kg·m²; foot {fp.foot_mass:.6g} kg",
        f"    upper  {fp.upper_mass:.6g} kg, CoM {fp.upper_com:.6g} m above the hip-roll axes, "
        f"J {fp.upper_inertia:.6g} kg·m²; hip width {fp.hip_width:.6g} m; whole robot {fp.total_mass:.5g} kg",
        f"    limits (one joint; torque, velocity, left range) ankle roll {limit(fp.ankle_torque, 'N·m')}, "
        f"{limit(fp.ankle_velocity, 'rad/s')}, {span(fp.ankle_range)}; hip roll {limit(fp.hip_torque, 'N·m')}, "
        f"{limit(fp.hip_velocity, 'rad/s')}, {span(fp.hip_range)}",
        f"    friction {fp.coulomb:.4g} N·m, {fp.viscous:.4g} N·m·s/rad per joint; g = {fp.g:.4g}",
    ]

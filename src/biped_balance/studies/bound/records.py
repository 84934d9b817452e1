"""Bound records: the ``bound.json`` files of ``biped-balance bound``, and those shipped with the toolkit.

A bound takes minutes of trajectory optimisation per mode, so the toolkit
ships the records of its library robots in ``biped_balance/robots/bounds/``:
each file is the ``bound.json`` that ``biped-balance bound`` wrote for that
robot on its defaults (the command, the toolkit's version and the date are in
the file's ``provenance``).  A shipped record is used only for exactly the
robot, limits and failure criteria it was computed for (:func:`shipped_bound`);
anything else gets no bound rather than a wrong one.  The tests replay every
shipped torque history on the simulator (:func:`biped_balance.studies.bound.resimulation.replay`),
so a shipped number that the current model no longer reproduces fails CI.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from biped_balance.io.files import jsonable, read_json
from biped_balance.model.events import FailureCriteria
from biped_balance.model.params import TwoLinkParams
from biped_balance.studies.bound.recovery_model import OcpSettings
from biped_balance.studies.bound.study import BoundSettings

__all__ = [
    "Bound",
    "bound_of",
    "load_bound",
    "load_matching_bound",
    "matches",
    "mismatch",
    "settings_dict",
    "settings_of",
    "shipped_bound",
    "shipped_records",
]


@dataclass(frozen=True)
class Bound:
    """A recovery bound of ``biped-balance bound`` at one height, both directions.

    Attributes
    ----------
    mode : str
        ``"ankle+hip"`` by default.
    height : float
        Push height above the ankle, m.
    forward, backward : float
        The bound, N·s (magnitudes).
    verified : bool
        Both records verified by the open-loop re-simulation.
    source : str
        Where it comes from (a file path, or ``shipped: robots/bounds/<name>.json``).
    """

    mode: str
    height: float
    forward: float
    backward: float
    verified: bool
    source: str = ""

    def of(self, direction: str) -> float:
        """The bound in ``direction`` ("forward" or "backward"), N·s.

        Parameters
        ----------
        direction : {"forward", "backward"}
            The push's direction (anything but ``"forward"`` reads as backward).

        Returns
        -------
        float
            The bound's magnitude, N·s.
        """
        return self.forward if direction == "forward" else self.backward


def bound_of(data: Any, height: float, *, mode: str = "ankle+hip", source: str = "") -> Bound:
    """The ``mode`` bound at ``height`` (m, to 1e-6 m) from the parsed contents of a ``bound.json``.

    Parameters
    ----------
    data : Any
        The parsed JSON of a ``bound.json`` (a dict with a ``records`` list).
    height : float
        Push height above the ankle, m (matched to 1e-6 m).
    mode : {"ankle", "hip", "ankle+hip"}, keyword-only
        The actuation mode.
    source : str, keyword-only
        Where ``data`` comes from, for the messages and the bound's ``source``.

    Returns
    -------
    Bound
        Both directions' bounds, N·s, verified only if both records are.

    Raises
    ------
    ValueError
        No such record in both directions, or not a bound file.
    """
    found: dict[str, tuple[float, bool]] = {}
    for rec in _records(data, source or "bound"):
        if rec.get("mode") == mode and abs(float(rec["height"]) - height) <= 1e-6:
            found[str(rec.get("direction"))] = (float(rec["impulse"]), rec.get("verified") is True)
    if not {"forward", "backward"} <= set(found):
        raise ValueError(f"{source or 'bound'}: no {mode} bound at height {height:.4f} m in both directions")
    return Bound(
        mode=mode,
        height=height,
        forward=found["forward"][0],
        backward=found["backward"][0],
        verified=found["forward"][1] and found["backward"][1],
        source=source,
    )


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _records(data: Any, where: str) -> list[dict[str, Any]]:
    """The ``records`` of a parsed ``bound.json``, each checked: an object with a finite height and impulse >= 0."""
    records = data.get("records") if isinstance(data, dict) else None
    if not isinstance(records, list):
        raise ValueError(f"{where}: not a bound.json (no 'records' list)")
    for i, rec in enumerate(records):
        if not isinstance(rec, dict):
            raise ValueError(f"{where}: records[{i}] must be an object (got {type(rec).__name__})")
        for key, unit in (("height", "m"), ("impulse", "N·s")):
            value: Any = rec.get(key)
            if not (_is_number(value) and value >= 0):
                raise ValueError(f"{where}: records[{i}].{key} must be a finite number >= 0 {unit} (got {value!r})")
    return records


def load_bound(path: str | Path, height: float, *, mode: str = "ankle+hip") -> Bound:
    """The ``mode`` bound at ``height`` (m, to 1e-6 m) from a ``bound.json`` file (see :func:`bound_of`).

    A file that is not JSON (binary, nested too deep, too large) is a :class:`ValueError` too.

    Parameters
    ----------
    path : str or Path
        The ``bound.json`` file.
    height : float
        Push height above the ankle, m (matched to 1e-6 m).
    mode : {"ankle", "hip", "ankle+hip"}, keyword-only
        The actuation mode.

    Returns
    -------
    Bound
        Both directions' bounds, N·s, with ``path`` as its source.

    Raises
    ------
    ValueError
        Not a JSON bound file, or no such record in both directions.
    """
    return bound_of(read_json(path, "bound"), height, mode=mode, source=str(path))


def load_matching_bound(
    path: str | Path,
    params: TwoLinkParams,
    *,
    torque_limit: tuple[float, float],
    velocity_limit: tuple[float, float],
    criteria: FailureCriteria,
    height: float,
    mode: str = "ankle+hip",
) -> Bound:
    """:func:`load_bound`, for a file computed for exactly this robot, these limits and criteria.

    The check a shipped record passes (:func:`matches`): a bound of another robot, another
    torque limit or another foot would be a wrong denominator.

    Parameters
    ----------
    path : str or Path
        The ``bound.json`` file.
    params : TwoLinkParams
        The robot's model constants.
    torque_limit : tuple of 2 floats, keyword-only
        The recovery problem's ``|tau|`` bound, N·m, [ankle, hip].
    velocity_limit : tuple of 2 floats, keyword-only
        The recovery problem's ``|dq|`` bound, rad/s, [ankle, hip].
    criteria : FailureCriteria, keyword-only
        Foot, stance, friction coefficient and joint ranges the bound was computed with.
    height : float, keyword-only
        Push height above the ankle, m (matched to 1e-6 m).
    mode : {"ankle", "hip", "ankle+hip"}, keyword-only
        The actuation mode.

    Returns
    -------
    Bound
        Both directions' bounds, N·s, with ``path`` as its source.

    Raises
    ------
    ValueError
        Not a bound file, or one of another setup (the first difference is named).
    """
    data = read_json(path, "bound")
    _records(data, str(path))  # a bound file at all, every record checked
    differs = mismatch(data, params, torque_limit=torque_limit, velocity_limit=velocity_limit, criteria=criteria)
    if differs is not None:
        raise ValueError(f"{path} was computed for another setup: {differs}")
    return bound_of(data, height, mode=mode, source=str(path))


def settings_dict(settings: BoundSettings) -> dict[str, Any]:
    """``settings`` as ``bound.json`` stores them: the search's fields, ``ocp`` and ``criteria`` (JSON-ready).

    Parameters
    ----------
    settings : BoundSettings
        The bound search's settings.

    Returns
    -------
    dict
        The search's fields, ``ocp`` (the recovery problem's settings less the criteria) and
        ``criteria``, made JSON-ready (tuples as lists, infinities as null).
    """
    ocp = {k: v for k, v in settings.ocp.__dict__.items() if k != "criteria"}
    search = {k: v for k, v in settings.__dict__.items() if k != "ocp"}
    return dict(jsonable(search | {"ocp": ocp, "criteria": settings.ocp.criteria.as_dict()}))


def settings_of(data: dict[str, Any]) -> BoundSettings:
    """The :class:`~biped_balance.studies.bound.study.BoundSettings` a ``bound.json`` was computed with.

    JSON has no infinity: a limit written as null (none in the robot's file) reads back as ``inf``.

    Parameters
    ----------
    data : dict
        The parsed JSON of a ``bound.json`` (its ``settings`` as :func:`settings_dict` wrote them).

    Returns
    -------
    BoundSettings
        The search's settings, with the recovery problem's and the failure criteria.
    """

    def value(v: Any) -> Any:
        if isinstance(v, list):
            return tuple(math.inf if e is None else e for e in v)
        return v

    raw = data["settings"]
    ocp = {k: value(v) for k, v in raw["ocp"].items()}
    search = {k: value(v) for k, v in raw.items() if k not in ("ocp", "criteria")}
    return BoundSettings(ocp=OcpSettings(**ocp, criteria=FailureCriteria.from_dict(raw["criteria"])), **search)


def shipped_records() -> dict[str, dict[str, Any]]:
    """The shipped ``bound.json`` contents by robot name (the file's stem), sorted by name."""
    folder = resources.files("biped_balance.robots").joinpath("bounds")
    out: dict[str, dict[str, Any]] = {}
    if folder.is_dir():
        for item in sorted(folder.iterdir(), key=lambda f: f.name):
            if item.name.endswith(".json"):
                out[item.name.removesuffix(".json")] = json.loads(item.read_text(encoding="utf-8"))
    return out


def _normal(value: Any) -> Any:
    """``value`` as JSON would give it back (tuples as lists, floats exact)."""
    return json.loads(json.dumps(jsonable(value)))


def mismatch(
    data: Any,
    params: TwoLinkParams,
    *,
    torque_limit: tuple[float, float],
    velocity_limit: tuple[float, float],
    criteria: FailureCriteria,
) -> str | None:
    """The first way a ``bound.json`` differs from this robot, limits and criteria (None: it matches).

    Parameters
    ----------
    data : Any
        The parsed JSON of a ``bound.json``.
    params : TwoLinkParams
        The robot's model constants.
    torque_limit : tuple of 2 floats, keyword-only
        The recovery problem's ``|tau|`` bound, N·m, [ankle, hip].
    velocity_limit : tuple of 2 floats, keyword-only
        The recovery problem's ``|dq|`` bound, rad/s, [ankle, hip].
    criteria : FailureCriteria, keyword-only
        Foot, stance, friction coefficient and joint ranges the bound was computed with.

    Returns
    -------
    str or None
        The first difference, one phrase (params, limits, then criteria); None if none.
    """
    settings = data.get("settings") if isinstance(data, dict) else None
    ocp = settings.get("ocp") if isinstance(settings, dict) else None
    if not isinstance(ocp, dict):
        return "it has no settings.ocp (not a bound.json of biped-balance bound)"
    assert isinstance(data, dict) and isinstance(settings, dict)
    theirs = data.get("params")
    ours = _normal(params.as_dict())
    if theirs != ours:
        if not isinstance(theirs, dict):
            return f"its params are {theirs!r}"
        key = next(k for k in ours if theirs.get(k) != ours[k]) if set(theirs) <= set(ours) else "params"
        return f"params.{key} is {theirs.get(key)!r} there, {ours.get(key)!r} here"
    for name, value in (("torque_limit", torque_limit), ("velocity_limit", velocity_limit)):
        if ocp.get(name) != _normal(value):
            return f"{name} is {ocp.get(name)!r} there, {_normal(value)!r} here"
    if settings.get("criteria") != _normal(criteria.as_dict()):
        return "its failure criteria (foot, stance, friction, joint ranges) differ from these"
    return None


def matches(
    data: dict[str, Any],
    params: TwoLinkParams,
    *,
    torque_limit: tuple[float, float],
    velocity_limit: tuple[float, float],
    criteria: FailureCriteria,
) -> bool:
    """Whether a ``bound.json`` was computed for exactly this robot, these limits and these criteria.

    Parameters
    ----------
    data : dict
        The parsed JSON of a ``bound.json``.
    params : TwoLinkParams
        The robot's model constants.
    torque_limit : tuple of 2 floats, keyword-only
        The recovery problem's ``|tau|`` bound, N·m, [ankle, hip].
    velocity_limit : tuple of 2 floats, keyword-only
        The recovery problem's ``|dq|`` bound, rad/s, [ankle, hip].
    criteria : FailureCriteria, keyword-only
        Foot, stance, friction coefficient and joint ranges the bound was computed with.

    Returns
    -------
    bool
        True if :func:`mismatch` finds no difference.
    """
    return mismatch(data, params, torque_limit=torque_limit, velocity_limit=velocity_limit, criteria=criteria) is None


def shipped_bound(
    params: TwoLinkParams,
    *,
    torque_limit: tuple[float, float],
    velocity_limit: tuple[float, float],
    criteria: FailureCriteria,
    height: float,
    mode: str = "ankle+hip",
) -> Bound | None:
    """The shipped ``mode`` bound at ``height`` for exactly this robot and these limits, else None.

    Parameters
    ----------
    params : TwoLinkParams
        The robot's model constants.
    torque_limit : tuple of 2 floats, keyword-only
        The recovery problem's ``|tau|`` bound, N·m, [ankle, hip].
    velocity_limit : tuple of 2 floats, keyword-only
        The recovery problem's ``|dq|`` bound, rad/s, [ankle, hip].
    criteria : FailureCriteria, keyword-only
        Foot, stance, friction coefficient and joint ranges the bound was computed with.
    height : float, keyword-only
        Push height above the ankle, m (matched to 1e-6 m).
    mode : {"ankle", "hip", "ankle+hip"}, keyword-only
        The actuation mode.

    Returns
    -------
    Bound or None
        The first shipped record's bound (by robot name) that :func:`matches` and has this
        height and mode in both directions; None if no shipped record does.
    """
    for name, data in shipped_records().items():
        if matches(data, params, torque_limit=torque_limit, velocity_limit=velocity_limit, criteria=criteria):
            try:
                return bound_of(data, height, mode=mode, source=f"shipped: robots/bounds/{name}.json")
            except ValueError:
                continue
    return None

"""The robots the explorer offers: the paper's presets, the robot library, and robot files by path."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from biped_balance.io.robot_file import read_robot
from biped_balance.model.foot import Foot
from biped_balance.model.nao import NAO_FOOT, NAO_JOINT_RANGE, NAO_TORQUE_LIMIT, NAO_VELOCITY_LIMIT
from biped_balance.model.params import PRESETS, ParameterError, TwoLinkParams
from biped_balance.robots import ROBOT_NAMES, robot_preset

__all__ = ["ROBOTS", "Robot", "robot"]

ROBOTS: tuple[str, ...] = (*PRESETS, *ROBOT_NAMES)
"""Robots by name: the two-link presets (NAO's limits) and the robot library."""


@dataclass(frozen=True)
class Robot:
    """A robot's two-link model with its own foot and limits.

    Attributes
    ----------
    params : TwoLinkParams
    foot : Foot
    torque_limit, velocity_limit : (float, float)
        [ankle, hip], N·m and rad/s, both legs together.
    joint_range : ((float, float), (float, float))
        rad.
    """

    params: TwoLinkParams
    foot: Foot
    torque_limit: tuple[float, float]
    velocity_limit: tuple[float, float]
    joint_range: tuple[tuple[float, float], tuple[float, float]]

    @property
    def push_scale(self) -> float:
        """m sqrt(g h) of the links (h: the CoM height above the ankle), N·s: the size of a push for this robot."""
        p = self.params
        return p.total_mass * math.sqrt(p.g * p.com_height)

    @property
    def impulse_span(self) -> float:
        """The explorer's impulse range [0, span] (and the basin's [-span, span]): push_scale to 2 digits, N·s."""
        return float(f"{self.push_scale:.2g}")


@cache
def robot(name: str) -> Robot:
    """The robot ``name``: one of :data:`ROBOTS`, or the path of a robot file (``biped-balance robot import``).

    Raises
    ------
    ParameterError
        Neither a known name nor a readable robot file (one line).
    """
    if name in PRESETS:
        return Robot(PRESETS[name], NAO_FOOT, NAO_TORQUE_LIMIT, NAO_VELOCITY_LIMIT, NAO_JOINT_RANGE)
    if name in ROBOT_NAMES:
        file = robot_preset(name)
    elif name.endswith(".toml") and Path(name).is_file():
        file = read_robot(name)
    else:
        raise ParameterError(f"robot must be one of {', '.join(ROBOTS)} or a robot file (.toml) (got {name!r})")
    joint_range = file.joint_range or ((-math.pi / 2, math.pi / 2), (-math.pi / 2, math.pi / 2))
    velocity = tuple(v if math.isfinite(v) else 1e3 for v in file.velocity_limit)
    return Robot(file.params, file.foot, file.torque_limit, (velocity[0], velocity[1]), joint_range)

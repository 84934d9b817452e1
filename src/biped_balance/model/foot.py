"""The sagittal foot: sole geometry and the mass of the feet that stay on the ground.

Geometry relative to the ankle axis (x forward, z up).  NAO V5's feet are
:data:`biped_balance.model.nao.NAO_FOOT`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from biped_balance.model.params import ParameterError

__all__ = ["MAX_FOOT_MASS", "MAX_FOOT_SIZE", "Foot"]

MAX_FOOT_SIZE = 2.0
"""Largest foot dimension (toe, heel, sole height, width) and CoM offset, m: the robots here have soles of
10 to 30 cm; 2 m is a foot as long as the tallest robot, and a larger value is a wrong input."""
MAX_FOOT_MASS = 1e4
"""Largest mass of the feet, kg: that of a link (:data:`biped_balance.model.params.RANGES`)."""


@dataclass(frozen=True)
class Foot:
    """Sagittal foot geometry and mass.

    Attributes
    ----------
    toe : float
        Toe distance ahead of the ankle axis, m (> 0).
    heel : float
        Heel distance behind the ankle axis, m (> 0).
    sole_height : float
        Ankle axis height above the sole, m (> 0).
    width : float
        Sole width, m (> 0; drawing only in the sagittal model).
    mass : float
        Mass of the feet on the ground, kg (>= 0).
    com_x, com_z : float
        Feet's CoM relative to the ankle axis, m.
    """

    toe: float
    heel: float
    sole_height: float
    width: float
    mass: float
    com_x: float
    com_z: float

    def __post_init__(self) -> None:
        for name in ("toe", "heel", "sole_height", "width", "mass", "com_x", "com_z"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ParameterError(f"foot {name} must be a finite number (got {value!r})")
        for name in ("toe", "heel", "sole_height", "width"):
            if getattr(self, name) <= 0:
                raise ParameterError(f"foot {name} must be > 0 m (got {getattr(self, name)})")
            if getattr(self, name) > MAX_FOOT_SIZE:
                raise ParameterError(f"foot {name} must be <= {MAX_FOOT_SIZE:g} m (got {getattr(self, name):g})")
        for name in ("com_x", "com_z"):
            if abs(getattr(self, name)) > MAX_FOOT_SIZE:
                raise ParameterError(f"foot {name} must be within ±{MAX_FOOT_SIZE:g} m (got {getattr(self, name):g})")
        if not 0 <= self.mass <= MAX_FOOT_MASS:
            raise ParameterError(f"foot mass must be within [0, {MAX_FOOT_MASS:g}] kg (got {self.mass:g})")

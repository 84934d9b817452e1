"""biped-balance: balance analysis and control of a sagittal two-link biped.

The data flow is one way: :mod:`~biped_balance.model` → :mod:`~biped_balance.control`
→ :mod:`~biped_balance.sim` → :mod:`~biped_balance.studies` → reports, CLI.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# The public names load on first use (PEP 562): `import biped_balance` and the command line's
# `--version` / `--help` stay instant instead of importing scipy and numba.
_EXPORTS = {
    "DesignError": "biped_balance.control.analysis",
    "Controller": "biped_balance.control.law",
    "ankle_pd": "biped_balance.control.law",
    "lqr_controller": "biped_balance.control.law",
    "lqr_plus_pd": "biped_balance.control.law",
    "no_control": "biped_balance.control.law",
    "LQRDesign": "biped_balance.control.lqr",
    "lqr": "biped_balance.control.lqr",
    "bias": "biped_balance.model.dynamics",
    "energy": "biped_balance.model.dynamics",
    "forward_dynamics": "biped_balance.model.dynamics",
    "friction": "biped_balance.model.dynamics",
    "mass_matrix": "biped_balance.model.dynamics",
    "LinearModel": "biped_balance.model.linearize",
    "linearize": "biped_balance.model.linearize",
    "NAO_TORQUE_LIMIT": "biped_balance.model.nao",
    "PRESETS": "biped_balance.model.params",
    "ParameterError": "biped_balance.model.params",
    "TwoLinkParams": "biped_balance.model.params",
    "add_boots": "biped_balance.model.params",
    "golden_section": "biped_balance.model.params",
    "preset": "biped_balance.model.params",
    "SimulationError": "biped_balance.sim.grid",
    "Metrics": "biped_balance.sim.metrics",
    "Trajectory": "biped_balance.sim.result",
    "TrajectoryBatch": "biped_balance.sim.result",
    "simulate": "biped_balance.sim.simulate",
    "simulate_batch": "biped_balance.sim.simulate",
}

if TYPE_CHECKING:
    from biped_balance.control.analysis import DesignError
    from biped_balance.control.law import Controller, ankle_pd, lqr_controller, lqr_plus_pd, no_control
    from biped_balance.control.lqr import LQRDesign, lqr
    from biped_balance.model.dynamics import bias, energy, forward_dynamics, friction, mass_matrix
    from biped_balance.model.linearize import LinearModel, linearize
    from biped_balance.model.nao import NAO_TORQUE_LIMIT
    from biped_balance.model.params import (
        PRESETS,
        ParameterError,
        TwoLinkParams,
        add_boots,
        golden_section,
        preset,
    )
    from biped_balance.sim.grid import SimulationError
    from biped_balance.sim.metrics import Metrics
    from biped_balance.sim.result import Trajectory, TrajectoryBatch
    from biped_balance.sim.simulate import simulate, simulate_batch


__all__ = [
    "NAO_TORQUE_LIMIT",
    "PRESETS",
    "Controller",
    "DesignError",
    "LQRDesign",
    "LinearModel",
    "Metrics",
    "ParameterError",
    "SimulationError",
    "Trajectory",
    "TrajectoryBatch",
    "TwoLinkParams",
    "add_boots",
    "ankle_pd",
    "bias",
    "energy",
    "forward_dynamics",
    "friction",
    "golden_section",
    "linearize",
    "lqr",
    "lqr_controller",
    "lqr_plus_pd",
    "mass_matrix",
    "no_control",
    "preset",
    "simulate",
    "simulate_batch",
]


def __getattr__(name: str) -> Any:
    """The public name ``name``, imported from its module on first use."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'biped_balance' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])

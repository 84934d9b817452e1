"""The sweep spec: knobs, metrics, and the validated, hashable :class:`SweepSpec` (TOML form: :mod:`.parse`)."""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from biped_balance.model.dynamics import STATE_NAMES
from biped_balance.model.params import TwoLinkParams

__all__ = ["KNOBS", "METRICS", "Axis", "Sampling", "SpecError", "SweepSpec", "TrialSpec", "axis_marks"]

MODEL_FIELDS = TwoLinkParams.field_names()
DERIVED_MODEL = ("lc1_ratio", "lc2_ratio", "lc_ratio", "leg_trunk_ratio", "boot_mass", "boot_height")
CONTROLLER_KNOBS = (
    "strategy",
    "q1",
    "q2",
    "q3",
    "q4",
    "r",
    "kp",
    "kd",
    "torque_limit",
    "ankle_torque_limit",
    "hip_torque_limit",
)
TRIAL_KNOBS = ("push_impulse", "push_height", "x0_q1", "x0_q2", "x0_dq1", "x0_dq2", "model_error")
KNOBS: dict[str, str] = {
    **dict.fromkeys(MODEL_FIELDS, "model"),
    **dict.fromkeys(DERIVED_MODEL, "model"),
    **dict.fromkeys(CONTROLLER_KNOBS, "controller"),
    **dict.fromkeys(TRIAL_KNOBS, "trial"),
}
"""Every knob a spec may set, and the section its base value lives in."""

METRICS: dict[str, str] = {
    "return_time": "s, nominal trial: last exit from the band (NaN if not recovered)",
    "event": "outcome of the nominal trial (an Outcome label)",
    "peak_torque": "N·m, max |u| per joint in the nominal trial (columns peak_ankle_torque, peak_hip_torque)",
    "push_forward": "N·s, largest recovered forward impulse at limit_height",
    "push_backward": "N·s, largest recovered backward impulse at limit_height",
    "basin_area": "area of the recovered region of the basin grid, in its axes' units (also basin_fraction)",
    "spectral_abscissa": (
        "rad/s, max Re λ of the linear closed loop (saturation ignored); with trial.period, "
        "max log|z| / T of the loop sampled with zero-order hold"
    ),
    "spectral_radius": "rad/s, max |λ| of the linear closed loop",
}
"""Metric names and what each records."""

BASIN_AXES = STATE_NAMES
MAX_POINTS = 10_000_000
MAX_TRIALS_PER_POINT = 100_000


class SpecError(ValueError):
    """An invalid sweep specification (one line naming the key)."""


@dataclass(frozen=True)
class Axis:
    """One swept knob.

    Attributes
    ----------
    name : str
        A :data:`KNOBS` name.
    kind : {"values", "linspace", "logspace", "sample"}
    values : tuple
        The grid values (empty for ``sample``).
    low, high : float or None
        Sampling range (``sample`` only).
    log : bool
        Sample uniformly in log (``sample`` only).
    marks : tuple of float
        Reference values drawn on the figures (e.g. the golden section).
    """

    name: str
    kind: str
    values: tuple[Any, ...] = ()
    low: float | None = None
    high: float | None = None
    log: bool = False
    marks: tuple[float, ...] = ()

    @property
    def sampled(self) -> bool:
        """Whether the axis is drawn by the sampler (``sample = [low, high]``) rather than a grid."""
        return self.kind == "sample"


@dataclass(frozen=True)
class Sampling:
    """Joint sampling of the ``sample`` axes: ``method`` "sobol" or "random", ``n`` points, ``seed``."""

    method: str = "sobol"
    n: int = 16
    seed: int = 0


@dataclass(frozen=True)
class TrialSpec:
    """How each point is tried.

    Attributes
    ----------
    duration, dt : float
        Horizon and RK4 step of every trial, s.
    period : float or None
        Controller period (zero-order hold), s; None: every step.
    band : float
        Return band, rad.
    max_impulse : float
        Upper end of the recoverable-push search, N·s.
    push_grid, push_refine : int
        Magnitudes of the coarse and the refining pass of the push search.
    limit_height : float or None
        Height of the recoverable-push search above the ankle, m; None: the trunk CoM (l1 + lc2).
    basin_axes : (str, str)
        Two of q1, q2, dq1, dq2.
    basin_ranges : ((float, float), (float, float))
        rad or rad/s.
    basin_grid : (int, int)
    model_draws, model_seed : int
        With a ``model_error`` knob > 0: how many perturbed robots each point
        is tried on, and their seed (:func:`biped_balance.model.params.model_error_draws`,
        stream 2; the robustness benchmark draws from stream 1).
    """

    duration: float = 4.0
    dt: float = 2e-3
    period: float | None = None
    band: float = 0.01
    max_impulse: float = 4.0
    push_grid: int = 12
    push_refine: int = 8
    limit_height: float | None = None
    basin_axes: tuple[str, str] = ("q1", "q2")
    basin_ranges: tuple[tuple[float, float], tuple[float, float]] = ((-0.3, 0.3), (-0.5, 0.5))
    basin_grid: tuple[int, int] = (15, 15)
    model_draws: int = 8
    model_seed: int = 0


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep specification (see the module docstring for the TOML form).

    Attributes
    ----------
    name : str
    preset : str
        Base parameter preset.
    base : dict
        Base value of every knob (defaults filled in).
    axes : tuple of Axis
    sampling : Sampling
    trial : TrialSpec
    metrics : tuple of str
    chunk_size : int
        Points per chunk (one task, one Parquet file).
    """

    name: str
    preset: str
    base: Mapping[str, Any]
    axes: tuple[Axis, ...]
    sampling: Sampling
    trial: TrialSpec
    metrics: tuple[str, ...]
    chunk_size: int = 16

    def as_dict(self) -> dict[str, Any]:
        """Canonical, JSON-able form (what the hash is computed from)."""
        out = asdict(self)
        out["base"] = dict(self.base)
        return out

    @property
    def hash(self) -> str:
        """SHA-256 of the canonical form (every field, so name, metrics and chunk size count too).

        Comments and layout of the TOML file do not change it.
        """
        text = json.dumps(self.as_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SweepSpec:
        """Inverse of :meth:`as_dict`.

        Parameters
        ----------
        data : mapping of str to Any
            A spec as :meth:`as_dict` gives it (or as read back from a sweep's ``spec.json``).

        Returns
        -------
        SweepSpec
            The spec.
        """
        trial = dict(data["trial"])
        trial["basin_axes"] = tuple(trial["basin_axes"])
        trial["basin_ranges"] = tuple(tuple(r) for r in trial["basin_ranges"])
        trial["basin_grid"] = tuple(trial["basin_grid"])
        axes = tuple(Axis(**{**a, "values": tuple(a["values"]), "marks": tuple(a["marks"])}) for a in data["axes"])
        return cls(
            name=data["name"],
            preset=data["preset"],
            base=dict(data["base"]),
            axes=axes,
            sampling=Sampling(**data["sampling"]),
            trial=TrialSpec(**trial),
            metrics=tuple(data["metrics"]),
            chunk_size=int(data["chunk_size"]),
        )

    @property
    def n_points(self) -> int:
        """Points in the sweep: the grid axes' product times the samples."""
        grid = math.prod(len(a.values) for a in self.axes if not a.sampled)
        return grid * (self.sampling.n if any(a.sampled for a in self.axes) else 1)

    @property
    def n_chunks(self) -> int:
        """Chunks of ``chunk_size`` points (the last may be short)."""
        return -(-self.n_points // self.chunk_size)


def axis_marks(spec: SweepSpec) -> dict[str, tuple[float, ...]]:
    """Reference values to draw per axis.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.

    Returns
    -------
    dict of str to tuple of float
        Each axis that has marks, by name: its marks, in its unit.
    """
    return {a.name: a.marks for a in spec.axes if a.marks}

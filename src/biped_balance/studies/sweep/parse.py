"""Reading a sweep spec: TOML, strict validation (unknown keys, types, ranges, conflicts, size caps)."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from biped_balance.control.strategies import LQR_STRATEGIES, POLICY_STRATEGIES, StrategySettings
from biped_balance.model.params import PRESETS, RANGES, TwoLinkParams, preset
from biped_balance.studies.sweep.spec import (
    BASIN_AXES,
    KNOBS,
    MAX_POINTS,
    MAX_TRIALS_PER_POINT,
    METRICS,
    Axis,
    Sampling,
    SpecError,
    SweepSpec,
    TrialSpec,
)

__all__ = ["load_spec", "parse_spec"]

SWEPT_STRATEGIES = (*LQR_STRATEGIES, *POLICY_STRATEGIES)
"""The strategies a sweep may use: the LQR designs (their knobs q1..q4, r, kp, kd apply) and the policies
(MPC, capture point: their own weights; the model, torque-limit, trial and push knobs apply)."""
TOP_KEYS = ("name", "preset", "strategy", "metrics", "chunk_size", "model", "controller", "trial", "axes", "sampling")
TRIAL_SETTINGS = tuple(f for f in TrialSpec.__dataclass_fields__)


def _base_defaults(params: TwoLinkParams) -> dict[str, Any]:
    s = StrategySettings()
    return {
        **params.as_dict(),
        "lc1_ratio": None,
        "lc2_ratio": None,
        "lc_ratio": None,
        "leg_trunk_ratio": None,
        "boot_mass": 0.0,
        "boot_height": 0.0,
        "strategy": "combined",
        "q1": s.Q[0],
        "q2": s.Q[1],
        "q3": s.Q[2],
        "q4": s.Q[3],
        "r": s.R,
        "kp": s.kp,
        "kd": s.kd,
        "torque_limit": None,
        "ankle_torque_limit": s.torque_limit[0],
        "hip_torque_limit": s.torque_limit[1],
        "push_impulse": 0.0,
        "push_height": None,
        "model_error": 0.0,
        "x0_q1": 0.05,
        "x0_q2": 0.0,
        "x0_dq1": 0.0,
        "x0_dq2": 0.0,
    }


def _number(where: str, value: Any, *, positive: bool = False, nonnegative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SpecError(f"{where} must be a finite number (got {value!r})")
    if positive and value <= 0:
        raise SpecError(f"{where} must be > 0 (got {value!r})")
    if nonnegative and value < 0:
        raise SpecError(f"{where} must be >= 0 (got {value!r})")
    return float(value)


def _integer(where: str, value: Any, *, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise SpecError(f"{where} must be an integer >= {minimum} (got {value!r})")
    return int(value)


def _table(where: str, value: Any, allowed: Sequence[str]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise SpecError(f"{where} must be a table (got {value!r})")
    for key in value:
        if key not in allowed:
            raise SpecError(f"{where}: unknown key {key!r}; allowed: {', '.join(allowed)}")
    return dict(value)


def _knob_value(name: str, value: Any, where: str) -> Any:
    """Check one knob value (type and range)."""
    if name == "strategy":
        if value not in SWEPT_STRATEGIES:
            raise SpecError(f"{where} must be one of {', '.join(SWEPT_STRATEGIES)} (got {value!r})")
        return value
    if name in RANGES:  # a model field: its physical range (a sign error keeps its own message below)
        low, high, unit, _ = RANGES[name]
        v = _number(where, value)
        if v > high or 0 < v < low:
            raise SpecError(f"{where} must be within [{low:g}, {high:g}] {unit} (got {value!r})")
    if name in ("lc1_ratio", "lc2_ratio", "lc_ratio"):
        v = _number(where, value)
        if not 0.0 < v < 1.0:
            raise SpecError(f"{where} must lie in (0, 1) (got {value!r})")
        return v
    if name in ("leg_trunk_ratio", "r", "torque_limit", "ankle_torque_limit", "hip_torque_limit"):
        return _number(where, value, positive=True)
    if name in ("q1", "q2", "q3", "q4", "kp", "kd", "boot_mass", "boot_height", "c1", "c2", "v1", "v2"):
        return _number(where, value, nonnegative=True)
    if name in ("push_impulse", "x0_q1", "x0_q2", "x0_dq1", "x0_dq2"):
        return _number(where, value)
    if name == "model_error":
        v = _number(where, value, nonnegative=True)
        if v >= 1.0:
            raise SpecError(f"{where} must satisfy 0 <= model_error < 1 (got {value!r})")
        return v
    if name == "push_height":
        return _number(where, value, nonnegative=True)
    return _number(where, value, positive=True)  # the remaining model fields are all > 0


def _axis(name: str, data: Any) -> Axis:
    where = f"axes.{name}"
    if name not in KNOBS:
        raise SpecError(f"{where}: unknown knob {name!r}; choose from {', '.join(KNOBS)}")
    table = _table(where, data, ("values", "linspace", "logspace", "sample", "log", "marks"))
    kinds = [k for k in ("values", "linspace", "logspace", "sample") if k in table]
    if len(kinds) != 1:
        raise SpecError(f"{where} needs exactly one of values, linspace, logspace, sample (got {kinds or 'none'})")
    kind = kinds[0]
    raw = table[kind]
    raw_marks = table.get("marks", [])
    if not isinstance(raw_marks, list):
        raise SpecError(f"{where}.marks must be a list of numbers (got {raw_marks!r})")
    marks = tuple(_number(f"{where}.marks", m) for m in raw_marks)
    log = table.get("log", False)
    if not isinstance(log, bool):
        raise SpecError(f"{where}.log must be true or false (got {log!r})")
    if log and kind != "sample":
        raise SpecError(f"{where}.log applies to sample only (use logspace for a grid)")
    if name == "strategy" and kind != "values":
        raise SpecError(f"{where}: strategy takes values = [...] only")
    if kind == "values":
        if not isinstance(raw, list) or not raw:
            raise SpecError(f"{where}.values must be a non-empty list (got {raw!r})")
        values = tuple(_knob_value(name, v, f"{where}.values") for v in raw)
        if len(set(values)) != len(values):
            raise SpecError(f"{where}.values must not repeat a value")
        return Axis(name, kind, values, marks=marks)
    if not isinstance(raw, list) or len(raw) != (2 if kind == "sample" else 3):
        shape = "[low, high]" if kind == "sample" else "[start, stop, num]"
        raise SpecError(f"{where}.{kind} must be {shape} (got {raw!r})")
    lo = _number(f"{where}.{kind}[0]", raw[0])
    hi = _number(f"{where}.{kind}[1]", raw[1])
    if kind == "sample":
        if not lo < hi:
            raise SpecError(f"{where}.sample needs low < high (got {raw!r})")
        if log and lo <= 0:
            raise SpecError(f"{where}.sample with log = true needs low > 0 (got {raw!r})")
        for v in (lo, hi):
            _knob_value(name, v, f"{where}.sample")
        return Axis(name, kind, (), lo, hi, log, marks)
    num = _integer(f"{where}.{kind}[2]", raw[2], minimum=2)
    if num > MAX_POINTS:
        raise SpecError(f"{where}.{kind}[2] must be at most {MAX_POINTS} (got {num})")
    if lo == hi:
        raise SpecError(f"{where}.{kind} needs start != stop (got {raw!r})")
    if kind == "logspace" and (lo <= 0 or hi <= 0):
        raise SpecError(f"{where}.logspace takes the end values (> 0), not exponents (got {raw!r})")
    grid = np.geomspace(lo, hi, num) if kind == "logspace" else np.linspace(lo, hi, num)
    values = tuple(_knob_value(name, float(v), f"{where}.{kind}") for v in grid)
    return Axis(name, kind, values, marks=marks)


def _trial(data: dict[str, Any]) -> TrialSpec:
    t = TrialSpec()
    out: dict[str, Any] = {}
    for key in ("duration", "dt", "band", "max_impulse"):
        if key in data:
            out[key] = _number(f"trial.{key}", data[key], positive=True)
    if "period" in data:
        out["period"] = _number("trial.period", data["period"], positive=True)
    if "limit_height" in data:
        out["limit_height"] = _number("trial.limit_height", data["limit_height"], positive=True)
    if "model_seed" in data:
        out["model_seed"] = _integer("trial.model_seed", data["model_seed"], minimum=0)
    for key in ("push_grid", "push_refine", "model_draws"):
        if key in data:
            out[key] = _integer(f"trial.{key}", data[key], minimum=1)
    if "basin_axes" in data:
        axes = data["basin_axes"]
        if not (
            isinstance(axes, list | tuple)
            and len(axes) == 2
            and all(a in BASIN_AXES for a in axes)
            and axes[0] != axes[1]
        ):
            raise SpecError(f"trial.basin_axes must be two different of {', '.join(BASIN_AXES)} (got {axes!r})")
        out["basin_axes"] = tuple(axes)
    if "basin_ranges" in data:
        r = data["basin_ranges"]
        if not (
            isinstance(r, list | tuple) and len(r) == 2 and all(isinstance(x, list | tuple) and len(x) == 2 for x in r)
        ):
            raise SpecError(f"trial.basin_ranges must be [[min, max], [min, max]] (got {r!r})")
        ranges = tuple((_number("trial.basin_ranges", x[0]), _number("trial.basin_ranges", x[1])) for x in r)
        if any(lo >= hi for lo, hi in ranges):
            raise SpecError(f"trial.basin_ranges needs min < max (got {r!r})")
        out["basin_ranges"] = ranges
    if "basin_grid" in data:
        g = data["basin_grid"]
        if not (isinstance(g, list | tuple) and len(g) == 2):
            raise SpecError(f"trial.basin_grid must be [nx, ny] (got {g!r})")
        out["basin_grid"] = tuple(_integer("trial.basin_grid", v, minimum=2) for v in g)
    t = replace(t, **out)
    steps = t.duration / t.dt
    if steps > 1e6:
        raise SpecError(f"trial.duration / trial.dt must be at most 1e6 steps (got {steps:.3g})")
    if abs(steps - round(steps)) > 1e-9 * steps:
        raise SpecError(f"trial.duration ({t.duration} s) must be a whole multiple of trial.dt ({t.dt} s)")
    if t.period is not None:
        hold = t.period / t.dt
        if round(hold) < 1 or abs(hold - round(hold)) > 1e-9 * hold:
            raise SpecError(f"trial.period ({t.period} s) must be a whole multiple of trial.dt ({t.dt} s)")
    return t


def parse_spec(data: Mapping[str, Any]) -> SweepSpec:
    """Validate a spec given as a (TOML-decoded) mapping; unknown keys are errors.

    Parameters
    ----------
    data : mapping of str to Any
        The spec's tables and keys, as ``tomllib`` decodes a spec file.

    Returns
    -------
    SweepSpec
        The validated spec, defaults filled in.

    Raises
    ------
    SpecError
        An unknown key, a value of the wrong type or out of range, conflicting knobs, or a sweep
        over the size caps.
    """
    top = _table("spec", dict(data), TOP_KEYS)
    name = top.get("name", "sweep")
    if not isinstance(name, str) or not name:
        raise SpecError(f"name must be a non-empty string (got {name!r})")
    preset_name = top.get("preset", "nao")
    if not isinstance(preset_name, str) or preset_name not in PRESETS:
        raise SpecError(f"preset must be one of {', '.join(PRESETS)} (got {preset_name!r})")
    base = _base_defaults(preset(preset_name))
    if "strategy" in top:
        if "strategy" in top.get("controller", {}):
            raise SpecError("give strategy once: at the top or in [controller], not both")
        base["strategy"] = _knob_value("strategy", top["strategy"], "strategy")
    for section in ("model", "controller", "trial"):
        allowed = [k for k, s in KNOBS.items() if s == section]
        if section == "trial":
            allowed += list(TRIAL_SETTINGS)
        table = _table(section, top.get(section, {}), allowed)
        for key, value in table.items():
            if key in KNOBS:
                base[key] = _knob_value(key, value, f"{section}.{key}")
    trial = _trial({k: v for k, v in top.get("trial", {}).items() if k in TRIAL_SETTINGS})
    axes_table = top.get("axes", {})
    if not isinstance(axes_table, dict):
        raise SpecError(f"axes must be a table of [axes.<knob>] tables (got {axes_table!r})")
    axes = tuple(_axis(k, v) for k, v in axes_table.items())
    sampling_table = _table("sampling", top.get("sampling", {}), ("method", "n", "seed"))
    method = sampling_table.get("method", "sobol")
    if method not in ("sobol", "random"):
        raise SpecError(f"sampling.method must be sobol or random (got {method!r})")
    sampling = Sampling(
        method=method,
        n=_integer("sampling.n", sampling_table.get("n", 16), minimum=1),
        seed=_integer("sampling.seed", sampling_table.get("seed", 0), minimum=0),
    )
    if sampling_table and not any(a.sampled for a in axes):
        raise SpecError("sampling is given but no axis uses sample = [low, high]")
    metrics = top.get("metrics", ["return_time", "event", "peak_torque", "push_forward", "push_backward"])
    if not isinstance(metrics, list) or not metrics:
        raise SpecError(f"metrics must be a non-empty list (got {metrics!r})")
    for m in metrics:
        if not isinstance(m, str) or m not in METRICS:
            raise SpecError(f"metrics: unknown metric {m!r}; choose from {', '.join(METRICS)}")
    chunk_size = _integer("chunk_size", top.get("chunk_size", 16), minimum=1)
    spec = SweepSpec(
        name=name,
        preset=preset_name,
        base=base,
        axes=axes,
        sampling=sampling,
        trial=trial,
        metrics=tuple(dict.fromkeys(metrics)),
        chunk_size=chunk_size,
    )
    _check_conflicts(base, axes)
    grid = math.prod(len(a.values) for a in axes if not a.sampled)
    n_points = grid * (sampling.n if any(a.sampled for a in axes) else 1)
    if n_points > MAX_POINTS:
        raise SpecError(f"the spec has {n_points} points; at most {MAX_POINTS} are allowed")
    used = set(metrics)
    trials = 1 + (math.prod(trial.basin_grid) if "basin_area" in used else 0)
    trials += 2 * (trial.push_grid + trial.push_refine) if used & {"push_forward", "push_backward"} else 0
    if trials * trial.model_draws > MAX_TRIALS_PER_POINT:
        raise SpecError(
            f"a point would run {trials * trial.model_draws} trials (basin grid, push search, model draws); "
            f"at most {MAX_TRIALS_PER_POINT} are allowed"
        )
    return spec


def _check_conflicts(base: Mapping[str, Any], axes: Sequence[Axis]) -> None:
    """Refuse a swept knob that another knob overrides or disables (the axis would do nothing)."""
    swept = {a.name for a in axes}

    def given(name: str) -> bool:
        return name in swept or base.get(name) is not None

    rules = [
        ("lc1_ratio", given("lc_ratio"), "lc_ratio sets both links"),
        ("lc2_ratio", given("lc_ratio"), "lc_ratio sets both links"),
        ("lc1", given("lc_ratio") or given("lc1_ratio"), "an lc ratio sets lc1"),
        ("lc2", given("lc_ratio") or given("lc2_ratio"), "an lc ratio sets lc2"),
        ("ankle_torque_limit", given("torque_limit"), "torque_limit sets both joints"),
        ("hip_torque_limit", given("torque_limit"), "torque_limit sets both joints"),
        ("boot_height", "boot_mass" not in swept and base["boot_mass"] == 0, "boot_mass is 0"),
        ("push_height", "push_impulse" not in swept and base["push_impulse"] == 0, "push_impulse is 0"),
    ]
    for name, overridden, why in rules:
        if name in swept and overridden:
            raise SpecError(f"axes.{name} would have no effect: {why}")


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a TOML spec file.

    Parameters
    ----------
    path : str or Path
        The spec file (UTF-8 TOML).

    Returns
    -------
    SweepSpec
        The validated spec (:func:`parse_spec`).

    Raises
    ------
    SpecError
        An unreadable file, not UTF-8, not valid TOML, or an invalid spec.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SpecError(f"cannot read spec {p}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise SpecError(f"{p}: not UTF-8 text (a TOML spec must be)") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{p}: not valid TOML: {exc}") from None
    except RecursionError:
        raise SpecError(f"{p}: nested too deeply to be a spec") from None
    return parse_spec(data)

"""The points of a sweep: the product of the grid axes crossed with joint Sobol or random draws."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from biped_balance.studies.sweep.spec import SpecError, SweepSpec

__all__ = ["chunk_points", "points"]

_SAMPLE_CACHE: dict[str, list[dict[str, float]]] = {}


def _samples(spec: SweepSpec) -> list[dict[str, float]]:
    # Drawn once per spec and process: every chunk of a sampled sweep reads the same rows.
    key = spec.hash
    if key not in _SAMPLE_CACHE:
        if len(_SAMPLE_CACHE) >= 4:
            _SAMPLE_CACHE.pop(next(iter(_SAMPLE_CACHE)))
        _SAMPLE_CACHE[key] = _draw_samples(spec)
    return _SAMPLE_CACHE[key]


def _draw_samples(spec: SweepSpec) -> list[dict[str, float]]:
    sampled = [a for a in spec.axes if a.sampled]
    if not sampled:
        return [{}]
    from scipy.stats import qmc

    n, d = spec.sampling.n, len(sampled)
    if spec.sampling.method == "sobol":
        # scrambled Sobol; n need not be a power of two (balance warning silenced: the user chose n)
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(d, scramble=True, seed=spec.sampling.seed).random(n)
    else:
        u = np.random.default_rng(spec.sampling.seed).random((n, d))
    out = []
    for row in u:
        point = {}
        for a, v in zip(sampled, row, strict=True):
            assert a.low is not None and a.high is not None
            if a.log:
                value = math.exp(math.log(a.low) + v * (math.log(a.high) - math.log(a.low)))
            else:
                value = a.low + v * (a.high - a.low)
            point[a.name] = float(value)
        out.append(point)
    return out


def points(spec: SweepSpec) -> list[dict[str, Any]]:
    """Every point of the sweep: the swept knobs' values, in a fixed order.

    Parameters
    ----------
    spec : SweepSpec
        The sweep: its grid axes and sampled axes.

    Returns
    -------
    list of dict of str to Any
        ``n_points`` points, each the swept knobs' values by name: the grid combinations (last
        axis fastest), each crossed with the same Sobol or random samples.
    """
    return [point for _, point in _slice(spec, 0, spec.n_points)]


def _slice(spec: SweepSpec, lo: int, hi: int) -> list[tuple[int, dict[str, Any]]]:
    # Point i is grid combination i // n_samples (last axis fastest) with sample i % n_samples;
    # computed directly so that a chunk costs O(chunk), not O(sweep).
    grid_axes = [a for a in spec.axes if not a.sampled]
    samples = _samples(spec)
    shape = tuple(len(a.values) for a in grid_axes)
    out = []
    for i in range(lo, hi):
        g, k = divmod(i, len(samples))
        combo = np.unravel_index(g, shape) if shape else ()
        fixed = {a.name: a.values[int(j)] for a, j in zip(grid_axes, combo, strict=True)}
        out.append((i, {**fixed, **samples[k]}))
    return out


def chunk_points(spec: SweepSpec, chunk: int) -> list[tuple[int, dict[str, Any]]]:
    """(point index, point) of chunk number ``chunk``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    chunk : int
        The chunk's number, 0 … ``n_chunks - 1``.

    Returns
    -------
    list of (int, dict of str to Any)
        The chunk's points (at most ``chunk_size``), each with its index in :func:`points`.

    Raises
    ------
    SpecError
        When ``chunk`` is out of range.
    """
    if not 0 <= chunk < spec.n_chunks:
        raise SpecError(f"chunk must lie in 0..{spec.n_chunks - 1} (got {chunk})")
    lo = chunk * spec.chunk_size
    return _slice(spec, lo, min(lo + spec.chunk_size, spec.n_points))

"""Shipped coupled-bound records: the push-direction bound on the coupled model, per direction.

One coupled solve at the shipped records' discretisation takes minutes of IPOPT
(:func:`~biped_balance.studies.bound.coupled.coupled_bound`), so, as the sagittal
bound's records are, the coupled bound is computed once and shipped:
``robots/bounds/coupled/<robot>.json`` is the file ``benchmarks/coupled_bound.py``
writes (its per-direction solves, each warm one with the sagittal records it started from,
``sagittal_start``; the shipped sagittal file those records come from, ``sagittal_file``;
and the lateral bound).  A file applies to a ``polar`` run when the run's sagittal
bound comes from that shipped file and its lateral bound is the file's (the same
robot, limits and discretisation in both planes: :func:`shipped_coupled_bound`).
The sagittal records are only where the warm solves started (a certified coupled
impulse is a converged solve that re-simulates, however it was started), so the
per-plane figure each direction is compared with is recomputed from the run's
sagittal bound.
Directions run from forward to backward through the left; the right side is
their mirror image (the robot is left-right symmetric).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from importlib import resources
from typing import Any

from biped_balance.studies.bound.records import Bound

__all__ = ["CoupledRecord", "coupled_records", "shipped_coupled_bound"]


@dataclass(frozen=True)
class CoupledRecord:
    """The coupled bound in one direction.

    Attributes
    ----------
    phi : float
        Push direction, rad, in [0, pi] (0 forward, pi/2 towards the left).
    impulse : float
        The largest push certified by a converged solve that re-simulates, N·s (nan if none).
    maximised : float
        The maximisation's optimum, N·s (>= ``impulse``: the bound lies between them).
    verified : bool
        Whether ``impulse`` is certified (a converged solve whose torques re-simulate).
    per_plane : float
        The per-plane combination of the sagittal and lateral bounds at ``phi``, N·s
        (:func:`shipped_coupled_bound`: the run's).
    """

    phi: float
    impulse: float
    maximised: float
    verified: bool
    per_plane: float

    @property
    def difference(self) -> float:
        """``impulse / per_plane - 1``: what the coupling changes, a fraction (nan if not verified)."""
        return self.impulse / self.per_plane - 1.0 if self.verified else math.nan


def coupled_records(data: Any) -> tuple[CoupledRecord, ...]:
    """The records of a parsed ``benchmarks/coupled_bound.py`` file, sorted by direction.

    Parameters
    ----------
    data : dict
        The parsed JSON: ``rows`` with ``phi_deg``, ``per_plane`` and a ``warm`` and/or ``cold``
        solve each (``impulse``, ``maximised``, ``verified``).

    Returns
    -------
    tuple of CoupledRecord
        Per row, the larger verified solve's impulse (the larger maximum where none verified).

    Raises
    ------
    ValueError
        A row without a solve, or a direction outside [0, 180] degrees.
    """
    out = []
    for row in data["rows"]:
        deg = float(row["phi_deg"])
        solves = [row[k] for k in ("warm", "cold") if k in row]
        if not solves or not 0.0 <= deg <= 180.0:
            raise ValueError(f"coupled-bound row at {deg:g} deg: needs a solve and a direction in [0, 180]")
        verified = [s for s in solves if s["verified"]]
        best = max(verified or solves, key=lambda s: float(s["impulse"]))
        out.append(
            CoupledRecord(
                phi=math.radians(deg),
                impulse=float(best["impulse"]) if verified else math.nan,
                maximised=max(float(s.get("maximised", s["impulse"])) for s in solves),
                verified=bool(verified),
                per_plane=float(row["per_plane"]),
            )
        )
    return tuple(sorted(out, key=lambda r: r.phi))


def shipped_coupled_bound(sagittal: Bound, lateral: float) -> tuple[CoupledRecord, ...]:
    """The shipped coupled-bound records computed against this sagittal bound and lateral bound.

    Parameters
    ----------
    sagittal : Bound
        The run's sagittal ankle+hip bound (a shipped record's, at the trunk's CoM).
    lateral : float
        The run's lateral bound, N·s.

    Returns
    -------
    tuple of CoupledRecord
        The first shipped file's records (by name) computed beside the shipped sagittal file
        that ``sagittal`` comes from (its ``source``) and whose lateral bound equals
        ``lateral`` (relative 1e-9: the same solves), each ``per_plane`` the combination
        ``min(P_x / |cos phi|, P_y / |sin phi|)`` of ``sagittal`` and ``lateral`` (polar's
        :func:`~biped_balance.studies.polar.study.combine_planes`); empty if none applies.
    """
    folder = resources.files("biped_balance.robots").joinpath("bounds", "coupled")
    if not folder.is_dir():
        return ()
    for item in sorted(folder.iterdir(), key=lambda p: p.name):
        if not item.name.endswith(".json"):
            continue
        data = json.loads(item.read_text(encoding="utf-8"))
        same = sagittal.source == f"shipped: robots/bounds/{data['sagittal_file']}" and math.isclose(
            data["lateral_bound"], lateral, rel_tol=1e-9
        )
        if same:
            return tuple(replace(r, per_plane=_per_plane(sagittal, lateral, r.phi)) for r in coupled_records(data))
    return ()


def _per_plane(sagittal: Bound, lateral: float, phi: float) -> float:
    """``min(P_x / |cos phi|, P_y / |sin phi|)``, N·s: polar's per-plane bound curve at ``phi`` (rad)."""
    c, s = math.cos(phi), math.sin(phi)
    px = sagittal.forward if c > 0 else sagittal.backward
    along_x = px / abs(c) if abs(c) > 1e-12 else math.inf
    along_y = lateral / abs(s) if abs(s) > 1e-12 else math.inf
    return min(along_x, along_y)

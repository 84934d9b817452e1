"""NAO's push-direction bound on the coupled sagittal + frontal model against the per-plane combination.

    python benchmarks/coupled_bound.py               # 0, 45, 90, 135, 180 deg; the default discretisation
    python benchmarks/coupled_bound.py --phi 45 --starts cold --free-split --out /tmp/free.json

Per direction: the per-plane combination ``min(Px / |cos phi|, Py / |sin phi|)`` of the shipped
sagittal ankle+hip records (``robots/bounds/nao.json``, at the trunk's CoM) and the lateral bound
(:func:`~biped_balance.studies.bound.lateral.lateral_bound`, defaults), and the coupled bound
(:func:`~biped_balance.studies.bound.coupled.coupled_bound`, the same discretisation: 2 s horizon,
10 ms holds, 2 RK4 substeps) warm-started from the scaled per-plane optima
(:func:`~biped_balance.studies.bound.coupled.per_plane_start`) and from a cold start (``--starts``);
the larger verified one counts.  CPU time: the process's and its children's (the C
compiler).  Prints a table and writes ``benchmarks/coupled_bound.json`` after every
solve; a run into the same file with the same inputs skips the (direction, start) pairs already there,
so a long run resumes where it stopped, and runs in parallel (other ``--phi``) share the file.  A warm
solve records the sagittal records it started from (``sagittal_start``); one started from other
records than today's is solved again, and the row keeps the larger certified of the two (a certified
push is a converged solve that re-simulates, however it was started).
"""

from __future__ import annotations

import argparse
import fcntl
import json
import math
import os
import platform
import resource
import time
from pathlib import Path
from typing import Any

import numpy as np

from biped_balance.model.frontal_params import NAO_FRONTAL
from biped_balance.model.params import preset
from biped_balance.studies.bound.coupled import CoupledSettings, coupled_bound, per_plane_start
from biped_balance.studies.bound.lateral import LateralBoundSettings, lateral_bound
from biped_balance.studies.bound.ocp import RecoveryProblem
from biped_balance.studies.bound.recovery_model import OcpSettings
from biped_balance.studies.bound.study import BoundSettings, bound_search


def _cpu() -> float:
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phi", type=float, nargs="+", default=[0.0, 45.0, 90.0, 135.0, 180.0])
    parser.add_argument(
        "--starts", nargs="+", choices=("warm", "cold"), default=["cold", "warm"], help="which starts to solve from"
    )
    parser.add_argument("--out", default=None, help="the JSON file (default: benchmarks/coupled_bound.json)")
    parser.add_argument("--horizon", type=float, default=2.0, help="s (default: the shipped bounds' 2)")
    parser.add_argument("--dt", type=float, default=0.01, help="torque hold, s (default: 0.01)")
    parser.add_argument("--substeps", type=int, default=2, help="RK4 steps per hold (default: 2)")
    parser.add_argument("--free-split", action="store_true", help="each pitch motor up to the lumped limit")
    args = parser.parse_args()
    params = preset("nao")
    height = params.l1 + params.lc2
    ocp = OcpSettings(horizon=args.horizon, dt=args.dt, substeps=args.substeps)
    shipped = (args.horizon, args.dt, args.substeps) == (2.0, 0.01, 2)  # the shipped records' discretisation
    if shipped:
        data = json.loads((Path(__file__).parents[1] / "src/biped_balance/robots/bounds/nao.json").read_text())
        sag = {
            r["direction"]: (np.array(r["x"]), np.array(r["control"]), float(r["impulse"]))
            for r in data["records"]
            if r["mode"] == "ankle+hip" and abs(r["height"] - height) < 1e-6
        }
    else:  # the sagittal bound searched as `biped-balance bound` does, at this discretisation
        problem = RecoveryProblem(params, "ankle+hip", ocp)
        sag = {}
        for direction in ("forward", "backward"):
            rec = bound_search(problem, params, direction=direction, height=height, settings=BoundSettings(ocp=ocp))
            sag[direction] = (rec.solution.x, rec.solution.control, rec.impulse)
            print("sagittal", direction, rec.impulse, rec.bracket, flush=True)
    lateral_settings = LateralBoundSettings(horizon=args.horizon, dt=args.dt, substeps=args.substeps)
    side = lateral_bound(NAO_FRONTAL, settings=lateral_settings)
    print("lateral", side.impulse, side.verified, flush=True)
    base = CoupledSettings(sagittal=ocp)
    settings = CoupledSettings(sagittal=ocp, motor_limit=None) if args.free_split else base
    path = Path(args.out) if args.out else Path(__file__).parent / "coupled_bound.json"
    records = {k: v[2] for k, v in sag.items()}  # where today's warm solves start
    header = {
        "lateral_bound": side.impulse,
        # the shipped file whose records start the warm solves (None: searched here)
        "sagittal_file": "nao.json" if shipped else None,
        "motor_limit": settings.motor_limit,
        "discretisation": {"horizon": args.horizon, "dt": args.dt, "substeps": args.substeps},
    }
    for deg in args.phi:
        phi = math.radians(deg)
        c, s = math.cos(phi), math.sin(phi)
        px = sag["forward" if c >= 0 else "backward"]
        per_plane = min(
            px[2] / abs(c) if abs(c) > 1e-12 else math.inf, side.impulse / abs(s) if abs(s) > 1e-12 else math.inf
        )
        warm = per_plane_start(phi, px, (side.x, side.tau, side.impulse))
        for name in args.starts:
            done = _read(path, header).get(deg, {}).get(name)
            if done is not None and (name == "cold" or done.get("sagittal_start") == records):
                print(deg, name, "already in", path, flush=True)
                continue
            cpu, wall = _cpu(), time.perf_counter()
            b = coupled_bound(
                params, NAO_FRONTAL, phi, height=height, settings=settings, warm=warm if name == "warm" else None
            )
            solve = {
                "impulse": b.impulse,
                "maximised": b.maximised,
                "verified": b.verified,
                "status": b.status,
                "failure": b.resimulated_failure,
                "iterations": b.iterations,
                "fixed_solves": b.fixed_solves,
                "final_tolerance": settings.final_tolerance,  # the re-simulation's "at rest" test, rad, rad/s
                "peak_tilt": b.peak_tilt,
                "cpu_s": _cpu() - cpu,
                "wall_s": time.perf_counter() - wall,
                "load": os.getloadavg(),
            } | ({"sagittal_start": records} if name == "warm" else {})
            print(deg, name, solve, flush=True)
            _add(path, header, deg, per_plane, name, solve)  # after every solve: a stopped run resumes here
    rows = _read(path, header)
    print(f"{'phi':>5} {'per-plane':>10} {'coupled':>10} {'diff %':>8}")
    for deg in sorted(rows):
        r = rows[deg]
        print(f"{deg:5.1f} {r['per_plane']:10.4f} {r['coupled']:10.4f} {r['difference_pct']:8.2f}")


def _read(path: Path, header: dict[str, Any]) -> dict[float, dict[str, Any]]:
    """The rows in ``path`` by direction (an empty dict if there is no file); other inputs are refused."""
    if not path.exists():
        return {}
    old = json.loads(path.read_text())
    if any(old.get(k) != v for k, v in json.loads(json.dumps(header)).items()):
        raise SystemExit(f"{path} holds a run with other inputs: give another --out")
    return {float(r["phi_deg"]): r for r in old["rows"]}


def _add(path: Path, header: dict[str, Any], deg: float, per_plane: float, start: str, solve: dict[str, Any]) -> None:
    """Add one solve to ``path``'s rows: read, merged and replaced under a lock, so that runs in parallel share it."""
    with open(path.with_name(path.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        rows = _read(path, header)
        row = rows.setdefault(deg, {"phi_deg": deg})
        row["per_plane"] = per_plane  # against today's records
        old = row.get(start)
        if old is None or not old["verified"] or (solve["verified"] and solve["impulse"] >= old["impulse"]):
            row[start] = solve  # else the earlier solve (from other sagittal records) certifies more
        solved = [row[k] for k in ("warm", "cold") if k in row]
        row["coupled"] = max((r["impulse"] for r in solved if r["verified"]), default=math.nan)  # the larger verified
        row["difference_pct"] = 100.0 * (row["coupled"] / per_plane - 1.0)
        out = header | {
            "rows": [rows[d] for d in sorted(rows)],
            "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()},
        }
        tmp = path.with_name(path.name + ".partial")
        tmp.write_text(json.dumps(out, indent=1) + "\n")
        os.replace(tmp, path)  # atomic: never a half-written file


if __name__ == "__main__":
    main()

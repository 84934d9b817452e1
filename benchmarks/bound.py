"""Bound search cost: every IPOPT solve of ``biped-balance bound`` on NAO's defaults, and the records it finds.

    python benchmarks/bound.py                  # all three modes (the shipped record's settings)
    python benchmarks/bound.py --modes ankle    # one mode

Runs :func:`biped_balance.reports.bound.run` with the settings of the shipped
``robots/bounds/nao.json`` and times, per mode, the NLP's build and JIT
compile, per search (mode x direction) its wall time, and per solve its kind
(``maximize`` or a fixed-push ``solve``), impulse, IPOPT iterations and
return status, wall and CPU time (the process's and its finished children's,
the JIT compiler and ``--jobs`` workers included: it leaves out what the OS gave
to other jobs, so on a loaded machine compare CPU times, or wall times measured
in the same conditions).  ``--jobs 2`` then times the same search with the two
directions in two processes, and checks that its records are identical.  Each record's bound, bracket and optimum
are compared with the shipped one to the last printed digit (``repr``).

Prints a table and writes ``benchmarks/bound.json`` (``--json`` for another path;
``--traces`` adds each solve's per-iterate constraint violation and largest
multiplier, the data behind :func:`biped_balance.studies.bound.ocp._watch`'s thresholds).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

from biped_balance.io.files import write_json
from biped_balance.model.params import preset
from biped_balance.reports import bound as report
from biped_balance.studies.bound import ocp
from biped_balance.studies.bound.records import settings_of, shipped_records
from biped_balance.studies.bound.recovery_model import MODES

_SOLVES: list[dict[str, Any]] = []
_BUILDS: list[dict[str, Any]] = []
_SEARCHES: list[dict[str, Any]] = []


def _cpu() -> float:
    """CPU time of this process and its finished children (the JIT's compiler runs as one), s."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _instrument() -> None:
    """Wrap the problem's build, its solves and the search to record their times."""
    init, run, search = ocp.RecoveryProblem.__init__, ocp.RecoveryProblem._run, report.bound_search

    def timed_init(self: ocp.RecoveryProblem, params: Any, mode: str, settings: Any) -> None:
        wall, cpu = time.perf_counter(), _cpu()
        init(self, params, mode, settings)
        _BUILDS.append({"mode": mode, "wall_s": time.perf_counter() - wall, "cpu_s": _cpu() - cpu})

    def timed_run(self: ocp.RecoveryProblem, impulse: tuple[float, float], *args: Any) -> ocp.OcpSolution:
        wall, cpu = time.perf_counter(), _cpu()
        sol = run(self, impulse, *args)
        watch = getattr(self, "watch", None)  # None on a toolkit without it (a baseline run)
        _SOLVES.append(
            {
                "mode": self.mode,
                "kind": "solve" if impulse[0] == impulse[1] else "maximize",
                "impulse": sol.impulse,
                "iterations": sol.iterations,
                "status": sol.status,
                "success": sol.success,
                "wall_s": time.perf_counter() - wall,
                "cpu_s": _cpu() - cpu,
                "stopped": bool(watch is not None and watch.stopped),
                # Per iterate: (largest constraint violation, largest |constraint multiplier|).
                "trace": list(watch.log) if watch is not None else [],
            }
        )
        return sol

    def timed_search(problem: ocp.RecoveryProblem, params: Any, **kw: Any) -> Any:
        wall, cpu, first = time.perf_counter(), _cpu(), len(_SOLVES)
        rec = search(problem, params, **kw)
        for s in _SOLVES[first:]:
            s["direction"] = kw["direction"]
        _SEARCHES.append(
            {
                "mode": problem.mode,
                "direction": kw["direction"],
                "solves": rec.solves,
                "wall_s": time.perf_counter() - wall,
                "cpu_s": _cpu() - cpu,
            }
        )
        return rec

    ocp.RecoveryProblem.__init__ = timed_init  # type: ignore[method-assign]
    ocp.RecoveryProblem._run = timed_run  # type: ignore[method-assign, assignment]
    report.bound_search = timed_search


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default=",".join(MODES))
    parser.add_argument("--json", default=str(Path(__file__).with_suffix(".json")))
    parser.add_argument(
        "--traces", action="store_true", help="also store each solve's per-iterate (violation, largest multiplier)"
    )
    parser.add_argument("--jobs", type=int, default=1, help="also time run(jobs=JOBS) after the instrumented run")
    args = parser.parse_args(argv)
    modes = tuple(m.strip() for m in args.modes.split(","))
    shipped = shipped_records()["nao"]
    settings = settings_of(shipped)
    _instrument()
    load = [os.getloadavg()[0]]
    wall, cpu = time.perf_counter(), _cpu()
    result = report.run(preset("nao"), modes=modes, settings=settings, progress=False)
    total = {"wall_s": time.perf_counter() - wall, "cpu_s": _cpu() - cpu}
    load.append(os.getloadavg()[0])

    print(f"{'mode':<10} {'direction':<9} {'kind':<8} {'impulse':>10} {'iter':>5} {'wall s':>7} {'cpu s':>7}  status")
    for s in _SOLVES:
        print(
            f"{s['mode']:<10} {s.get('direction', ''):<9} {s['kind']:<8} {s['impulse']:>10.6f} "
            f"{s['iterations']:>5} {s['wall_s']:>7.2f} {s['cpu_s']:>7.2f}  {s['status']}"
        )
    print()
    for b in _BUILDS:
        print(f"build {b['mode']:<10} wall {b['wall_s']:6.2f} s  cpu {b['cpu_s']:6.2f} s")
    for s in _SEARCHES:
        print(
            f"search {s['mode']:<10} {s['direction']:<9} {s['solves']} solves  "
            f"wall {s['wall_s']:6.2f} s  cpu {s['cpu_s']:6.2f} s"
        )
    print(f"total wall {total['wall_s']:.1f} s  cpu {total['cpu_s']:.1f} s  load {load[0]:.1f} -> {load[1]:.1f}")

    parallel = None
    if args.jobs > 1:
        # The same search with the directions in processes (their solves are not instrumented).
        load.append(os.getloadavg()[0])
        wall, cpu = time.perf_counter(), _cpu()
        other = report.run(preset("nao"), modes=modes, settings=settings, progress=False, jobs=args.jobs)
        parallel = {"jobs": args.jobs, "wall_s": time.perf_counter() - wall, "cpu_s": _cpu() - cpu}
        load.append(os.getloadavg()[0])
        identical = [  # repr: every digit, and NaN (no converged optimum) equal to NaN
            repr((a.mode, a.direction, a.impulse, a.bracket, a.optimum, a.solves))
            == repr((b.mode, b.direction, b.impulse, b.bracket, b.optimum, b.solves))
            for a, b in zip(result.records, other.records, strict=True)
        ]
        parallel["records_identical"] = all(identical)
        print(
            f"jobs {args.jobs}: wall {parallel['wall_s']:.1f} s  cpu {parallel['cpu_s']:.1f} s (workers included) "
            f"load {load[-2]:.1f} -> {load[-1]:.1f}  records identical: {all(identical)}"
        )
    records = []
    same = True
    for rec in result.records:
        ref = next(r for r in shipped["records"] if (r["mode"], r["direction"]) == (rec.mode, rec.direction))
        new = {"impulse": rec.impulse, "bracket": list(rec.bracket), "optimum": rec.optimum}
        match = all(repr(new[k]) == repr(ref[k]) for k in new)
        same &= match
        records.append({"mode": rec.mode, "direction": rec.direction, **new, "solves": rec.solves, "shipped": match})
        print(f"record {rec.mode:<10} {rec.direction:<9} {rec.impulse!r:<20} {rec.bracket[1]!r:<20} shipped: {match}")
    write_json(
        args.json,
        {
            "machine": {
                "python": platform.python_version(),
                "platform": platform.platform(),
                "cpus": os.cpu_count(),
                "load_average_1min_before_after": load,
            },
            "modes": list(modes),
            "total": total,
            "parallel": parallel,
            "builds": _BUILDS,
            "searches": _SEARCHES,
            "solves": _SOLVES if args.traces else [{k: v for k, v in s.items() if k != "trace"} for s in _SOLVES],
            "records": records,
            "records_as_shipped": same,
        },
    )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

"""MPC cost: solve time per control step against NAO's 10 ms DCM period, DAQP against OSQP, and per trajectory.

    python benchmarks/mpc.py            # pushes at the trunk's CoM height, 4 s each
    python benchmarks/mpc.py --quick    # fewer pushes, shorter

Rows:

* ``mpc step``: wall time (and, separately, the thread's CPU time, which
  leaves out the time the OS gave to other jobs) of one MPC control step in the closed loop on the
  nonlinear model (prediction, nonlinear bound correction, unconstrained
  check and, where a constraint binds, the warm-started DAQP solve), median
  and worst over every step of every push; the steps that needed a QP
  separately.
* ``daqp`` / ``osqp``: the very QPs of those steps solved again by each
  solver, warm-started from the previous step of the same trajectory (OSQP
  on the same condensed problem, polished, eps 1e-9), median and worst
  solve time, and the largest difference of OSQP's first move from DAQP's.
* ``dual qp``: the same QPs (those DAQP solved without a soft violation)
  solved by the numba dual active-set solver
  (:func:`biped_balance.control.dual_qp.solve_dual_qp`), warm-started from the
  previous QP of the same trajectory, and its largest difference from DAQP's
  whole input sequence.
* ``per trajectory``: the batched policy loop (:func:`run_policy_batch`)
  against the compiled kernel (:func:`run_batch`, the combined LQR at the
  same period) on the same pushes, in a batch of 32 and one trajectory alone:
  the MPC in the kernel (its step compiled in with the dual QP solver,
  :mod:`biped_balance.control.mpc_kernel`, the default) and in the numpy loop
  with DAQP (``compiled=False``), the capture point in the kernel (its law
  compiled in, the default) and in the numpy loop (``compiled=False``, the
  same compiled law per period), each as a ratio to the kernel's LQR.

Prints a table and writes ``benchmarks/mpc.json``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse

import biped_balance as bb
from biped_balance.control.dual_qp import solve_dual_qp
from biped_balance.control.mpc import build_mpc
from biped_balance.control.mpc_kernel import mpc_dual_qp
from biped_balance.control.mpc_policy import MPCPolicy, MPCSolver, MPCStep
from biped_balance.control.mpc_settings import MPCSettings
from biped_balance.control.strategies import StrategySettings, strategy_controller, strategy_law
from biped_balance.io.files import write_json
from biped_balance.model.pushes import Push
from biped_balance.sim.kernel import run_batch
from biped_balance.sim.policy_loop import run_closed_loop, run_policy_batch

PARAMS = bb.preset("nao")
TRUNK = PARAMS.l1 + PARAMS.lc2


class _Recording(MPCSolver):
    """Records every QP (x0, bounds) and its wall time."""

    log: list[tuple[int, np.ndarray, np.ndarray, np.ndarray, float, MPCStep]]

    def solve_qp(self, x0, bounds=None):  # type: ignore[no-untyped-def, override]
        start = time.perf_counter()
        step = super().solve_qp(x0, bounds)
        wall = time.perf_counter() - start
        lower, upper = bounds if bounds is not None else self.mpc.row_bounds(np.asarray(x0)[None])
        self.log.append((id(self), np.array(x0), np.ravel(lower).copy(), np.ravel(upper).copy(), wall, step))
        return step


class _TimedPolicy(MPCPolicy):
    """Times each member's control step (one member per call, so the wall time is that step's)."""

    def start(self, batch: int) -> None:
        super().start(batch)
        self.step_times: list[float] = []
        self.step_cpu: list[float] = []
        self.qp_steps: list[float] = []
        self.log: list = []

    def make_solver(self) -> MPCSolver:
        solver = _Recording(self.mpc)
        solver.log = self.log
        return solver

    def torque(self, x, members):  # type: ignore[no-untyped-def]
        out = np.empty((len(members), 2))
        for i in range(len(members)):
            before = self.qp_solves
            start, cpu = time.perf_counter(), time.thread_time()
            out[i] = super().torque(x[i : i + 1], members[i : i + 1])[0]
            wall = time.perf_counter() - start
            # CPU time of this thread: the step's own work, without the time the OS gave to other jobs
            self.step_cpu.append(time.thread_time() - cpu)
            self.step_times.append(wall)
            if self.qp_solves > before:
                self.qp_steps.append(wall)
        return out


def _stats(values: list[float]) -> dict:
    arr = np.asarray(values)
    return {
        "n": int(arr.size),
        "median_s": float(np.median(arr)),
        "p99_s": float(np.percentile(arr, 99)),
        "worst_s": float(arr.max()),
    }


def osqp_resolve(mpc, log) -> tuple[dict, float]:  # type: ignore[no-untyped-def]
    """The logged QPs again with OSQP (warm-started per trajectory): solve times and max |u_osqp - u_daqp|."""
    import osqp

    n = mpc.u_max.size
    A = scipy.sparse.csc_matrix(np.vstack([np.eye(n), mpc.G]))
    solvers: dict[int, object] = {}
    times, diff = [], 0.0
    for key, x0, lower, upper, _, step in log:
        lo = np.concatenate([-mpc.u_max, lower])
        hi = np.concatenate([mpc.u_max, upper])
        q = mpc.F @ x0
        if key not in solvers:
            s = osqp.OSQP()
            s.setup(
                scipy.sparse.csc_matrix(np.triu(mpc.H)),
                q,
                A,
                lo,
                hi,
                verbose=False,
                polishing=True,
                eps_abs=1e-9,
                eps_rel=1e-9,
                max_iter=20000,
            )
            solvers[key] = s
        else:
            solvers[key].update(q=q, l=lo, u=hi)
        res = solvers[key].solve()
        times.append(res.info.run_time)
        if step.status == 1 and res.x is not None and np.all(np.isfinite(res.x)):
            diff = max(diff, float(np.abs(res.x[: mpc.inputs.size] - step.U[: mpc.inputs.size]).max()))
    return _stats(times), diff


def dual_resolve(mpc, log) -> tuple[dict | None, float, int]:  # type: ignore[no-untyped-def]
    """The logged QPs DAQP solved (status 1) again with the numba dual solver, warm-started per trajectory.

    Returns the solve-time statistics, the largest difference of the input sequence from DAQP's (N·m) and how
    many of those QPs the solver did not call optimal.
    """
    data = mpc_dual_qp(mpc)  # the compiled step's data: the scan's A x from the prediction layout
    n = mpc.u_max.size
    big = np.full(mpc.G.shape[0], np.inf)
    solve_dual_qp(data, np.zeros(n), np.concatenate([-mpc.u_max, -big]), np.concatenate([mpc.u_max, big]))  # compile
    active: dict[int, np.ndarray] = {}
    times, diff, missed = [], 0.0, 0
    for key, x0, lower, upper, _, step in log:
        lo = np.concatenate([-mpc.u_max, lower])
        hi = np.concatenate([mpc.u_max, upper])
        start = time.perf_counter()
        got = solve_dual_qp(data, mpc.F @ x0, lo, hi, warm=active.get(key))
        wall = time.perf_counter() - start
        active[key] = got.active
        if step.status == 1:
            times.append(wall)
            if got.status != 1:
                missed += 1
            else:
                diff = max(diff, float(np.abs(got.x - step.U).max()))
    return (_stats(times) if times else None), diff, missed


def _per_trajectory(fn, members: int, repeat: int = 3) -> float:  # type: ignore[no-untyped-def]
    """Best of ``repeat`` wall times of ``fn()`` per member, s (the least disturbed by other jobs)."""
    return _interleaved_best({"fn": fn}, members, repeat)["fn"]


def _interleaved_best(fns: dict[str, Any], members: int, rounds: int) -> dict[str, float]:
    """Best wall time per member of each of ``fns``, s, over ``rounds`` rounds that run each once in turn.

    A kernel batch lasts milliseconds, and its two threads reach their best time only now and then
    (measured: the kernel LQR's batch of 32 took 0.136-0.152 ms a trajectory as the best of 5 runs
    in a row, 0.081 ms as the best of 100 interleaved, on the quiet machine): interleaved, every
    kernel sees the same moments of the machine, so their ratios compare.
    """
    best = dict.fromkeys(fns, np.inf)
    for _ in range(rounds):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - start)
    return {name: t / members for name, t in best.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).with_name("mpc.json")))
    args = ap.parse_args()
    load_before = os.getloadavg()[0]
    impulses = [1.0, 2.0, 2.4, -0.8, -1.2] if not args.quick else [2.0, -1.0]
    duration = 2.0 if args.quick else 4.0
    s = StrategySettings()
    settings = MPCSettings()
    mpc = build_mpc(PARAMS, settings)
    pushes = [Push("impulse", m, TRUNK) for m in impulses]
    x0 = np.zeros((len(pushes), 4))
    common = dict(duration=duration, dt=s.dt, pushes=pushes, criteria=s.criteria, band=s.band)

    policy = _TimedPolicy(mpc)
    run_policy_batch(PARAMS, policy, x0, period=settings.period, compiled=False, **common)
    daqp_times = [entry[5].solve_time for entry in policy.log]
    try:
        osqp_stats, osqp_diff = osqp_resolve(mpc, policy.log)
    except ImportError:
        osqp_stats, osqp_diff = None, None
    dual_stats, dual_diff, dual_missed = dual_resolve(mpc, policy.log)

    # Per trajectory: the batched loop (all members at once) against the kernel; a batch and one alone.
    many = [Push("impulse", m, TRUNK) for m in np.linspace(-1.4, 2.8, 8 if args.quick else 32)]
    xs = np.zeros((len(many), 4))
    batch_common = dict(common, pushes=many)
    one_common = dict(common, pushes=[Push("impulse", 0.8, TRUNK)])  # one that every law recovers: 4 s simulated
    momentum = strategy_law("capture-point", PARAMS, s)
    lqr = strategy_controller("combined", PARAMS, s)
    nb = len(many)
    # The numpy loops first: once the kernel's parallel threads have run they may keep spinning for a while
    # and take CPU from single-threaded code on a small machine.
    mpc_batch = _per_trajectory(
        lambda: run_policy_batch(PARAMS, MPCPolicy(mpc), xs, period=settings.period, compiled=False, **batch_common),
        nb,
        1,
    )
    mpc_alone = _per_trajectory(
        lambda: run_policy_batch(PARAMS, MPCPolicy(mpc), xs[:1], period=settings.period, compiled=False, **one_common),
        1,
        1,
    )
    loop_batch = _per_trajectory(
        lambda: run_policy_batch(PARAMS, momentum, xs, period=settings.period, compiled=False, **batch_common), nb, 1
    )
    run_batch(PARAMS, lqr, xs[:1], period=settings.period, **one_common)  # compile/load
    run_closed_loop(PARAMS, momentum, xs[:1], **one_common)
    compiled_mpc = MPCPolicy(mpc)  # the kernel's law data made once per policy, as a study makes it
    run_closed_loop(PARAMS, compiled_mpc, xs[:1], **one_common)
    kernels = {
        "kernel_lqr": lambda: run_batch(PARAMS, lqr, xs, period=settings.period, **batch_common),
        "kernel_capture_point": lambda: run_closed_loop(PARAMS, momentum, xs, **batch_common),
        "kernel_mpc": lambda: run_closed_loop(PARAMS, compiled_mpc, xs, **batch_common),
    }
    batch_s = {
        **_interleaved_best(kernels, nb, 10 if args.quick else 60),
        "policy_loop_capture_point": loop_batch,
        "policy_loop_mpc": mpc_batch,
    }
    # one alone lasts milliseconds on the kernel: many tries, the best (the OS's scheduling is noise)
    alone_s = {
        "kernel_lqr": _per_trajectory(
            lambda: run_batch(PARAMS, lqr, xs[:1], period=settings.period, **one_common), 1, 30
        ),
        "kernel_capture_point": _per_trajectory(lambda: run_closed_loop(PARAMS, momentum, xs[:1], **one_common), 1, 30),
        "kernel_mpc": _per_trajectory(lambda: run_closed_loop(PARAMS, compiled_mpc, xs[:1], **one_common), 1, 30),
        "policy_loop_mpc": mpc_alone,
    }
    loop_s, kernel_s = batch_s["policy_loop_mpc"], batch_s["kernel_lqr"]

    results = {
        "machine": {
            "python": sys.version.split()[0],
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            # a shared machine: the load during the run inflates every time (an upper bound)
            "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
        },
        "settings": {
            "horizon": settings.horizon,
            "period_s": settings.period,
            "variables": mpc.u_max.size,
            "rows": int(mpc.G.shape[0]),
            "impulses_Ns": impulses,
            "duration_s": duration,
        },
        "mpc_step": _stats(policy.step_times),
        "mpc_step_cpu": _stats(policy.step_cpu),
        "mpc_step_with_qp": _stats(policy.qp_steps) if policy.qp_steps else None,
        "qp_fraction": len(policy.qp_steps) / max(len(policy.step_times), 1),
        "daqp": _stats(daqp_times) if daqp_times else None,
        "osqp": osqp_stats,
        "osqp_max_first_move_difference_Nm": osqp_diff,
        "dual_qp": dual_stats,
        "dual_qp_max_difference_Nm": dual_diff,
        "dual_qp_not_optimal": dual_missed,
        "per_trajectory_s": {**batch_s, "ratio": loop_s / kernel_s},
        "one_trajectory_alone_s": alone_s,
        "ratio_to_kernel_lqr": {
            "batch": {name: t / kernel_s for name, t in batch_s.items()},
            "alone": {name: t / alone_s["kernel_lqr"] for name, t in alone_s.items()},
        },
    }
    period_ms = settings.period * 1e3
    print(f"MPC: horizon {settings.horizon} x {period_ms:.0f} ms, {mpc.u_max.size} variables, {mpc.G.shape[0]} rows")
    print(f"{'row':<28}{'n':>7}{'median (ms)':>13}{'p99 (ms)':>10}{'worst (ms)':>12}{'worst / period':>16}")
    for name, key in (
        ("mpc step (all)", "mpc_step"),
        ("mpc step, CPU time", "mpc_step_cpu"),
        ("mpc step (with a QP)", "mpc_step_with_qp"),
        ("daqp solve", "daqp"),
        ("osqp solve (same QPs)", "osqp"),
        ("dual qp (numba, warm)", "dual_qp"),
    ):
        row = results[key]
        if row:
            print(
                f"{name:<28}{row['n']:>7}{row['median_s'] * 1e3:>13.3f}{row['p99_s'] * 1e3:>10.3f}"
                f"{row['worst_s'] * 1e3:>12.3f}"
                f"{row['worst_s'] / settings.period:>16.2f}"
            )
    if osqp_diff is not None:
        print(f"osqp first move differs from daqp by at most {osqp_diff:.2e} N·m")
    print(f"dual qp differs from daqp by at most {dual_diff:.2e} N·m; not optimal on {dual_missed} of daqp's")
    print(
        f"per {duration:g} s trajectory{'':<17}{f'batch of {nb} (ms)':>20}{'/ kernel LQR':>14}"
        f"{'alone (ms)':>12}{'/ kernel LQR':>14}"
    )
    for name in batch_s:
        a = alone_s.get(name)
        cells = f"{a * 1e3:>12.3f}{a / alone_s['kernel_lqr']:>14.1f}" if a is not None else f"{'-':>12}{'-':>14}"
        print(f"{name:<44}{batch_s[name] * 1e3:>20.3f}{batch_s[name] / kernel_s:>14.1f}{cells}")
    print(f"load average (1 min) before / after: {load_before:.1f} / {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    write_json(args.out, results)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

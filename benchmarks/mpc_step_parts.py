"""Where the compiled MPC step's time goes: the benchmark's states replayed through the step, by kind of step.

    python benchmarks/mpc_step_parts.py    # the 32 pushes of benchmarks/mpc.py's batch, 4 s each

The kernel MPC (:mod:`biped_balance.control.mpc_kernel`) is run once on the pushes of
``benchmarks/mpc.py``'s batch of 32 (impulses -1.4 ... 2.8 N·s at the trunk's CoM); each member's
states at the control periods are then replayed through ``mpc_step_terms`` in one compiled loop
(the memory kept along each member, as in the kernel), so the step's cost is measured without the
simulation around it.  Rows:

* ``all steps``: the replay's CPU time per step and per trajectory;
* ``without a QP``: the same for pushes small enough that no step needs a QP (0.05 ... 0.3 N·s);
* ``contact shift``: the contact rows' bound correction alone (prediction and 20 wrenches), per step;
* by kind, timed one call at a time from Python (each includes the call's overhead, about the
  ``no QP`` median less its compiled cost): steps without a QP, a trajectory's first QP (its
  active set built from nothing) and the later, warm-started QPs; count, median, mean and their
  sum per trajectory.

Prints a table and writes ``benchmarks/mpc_step_parts.json``.  One numba thread is enough (the
replay is serial); the kernel LQR's CPU time per trajectory on the same batch is given to compare.
The replay is compiled as the kernel's parallel body compiles the step (``fastmath={"contract"}``,
``error_model="numpy"``: numba's parfors lower with the numpy error model and the step inherits it;
with Python's, every division's zero check keeps the contact rows' wrench loop from vectorising).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np

import biped_balance as bb
from biped_balance.control import mpc_kernel as mk
from biped_balance.control.mpc import build_mpc
from biped_balance.control.mpc_policy import MPCPolicy
from biped_balance.control.mpc_settings import MPCSettings
from biped_balance.control.strategies import StrategySettings, strategy_controller
from biped_balance.io.files import write_json
from biped_balance.model.dynamics import param_vector
from biped_balance.model.pushes import Push
from biped_balance.sim.kernel import compiled, run_batch
from biped_balance.sim.policy_loop import run_closed_loop

PARAMS = bb.preset("nao")
TRUNK = PARAMS.l1 + PARAMS.lc2


def _cpu(fn, repeat: int = 5) -> float:  # type: ignore[no-untyped-def]
    best = np.inf
    for _ in range(repeat):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def _states(policy: MPCPolicy, impulses: np.ndarray, s: StrategySettings, period: float):  # type: ignore[no-untyped-def]
    pushes = [Push("impulse", m, TRUNK) for m in impulses]
    run = run_closed_loop(
        PARAMS,
        policy,
        np.zeros((len(pushes), 4)),
        duration=4.0,
        dt=s.dt,
        pushes=pushes,
        criteria=s.criteria,
        band=s.band,
        record=True,
    )
    k = round(period / s.dt)
    xs = [run.member(i).x[::k][:-1] for i in range(len(pushes))]
    starts = np.concatenate([np.arange(len(x)) == 0 for x in xs])
    return np.ascontiguousarray(np.vstack(xs)), starts


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).with_name("mpc_step_parts.json")))
    args = ap.parse_args()
    load_before = os.getloadavg()[0]
    s, settings = StrategySettings(), MPCSettings()
    mpc = build_mpc(PARAMS, settings)
    policy = MPCPolicy(mpc)
    compiled()
    M, p = mk.mpc_kernel_data(mpc), param_vector(PARAMS)
    size, n, nu = mk.memory_size(M), int(M[mk._N_U]), int(M[mk._NU])
    step, shift = mk.mpc_step_terms, mk._contact_shift

    @numba.njit(fastmath={"contract"}, error_model="numpy")
    def replay(M, p, X, starts, mem, status):  # type: ignore[no-untyped-def]
        for t in range(X.shape[0]):
            if starts[t]:
                mem[:] = 0.0
            status[t] = step(M, p, X[t, 0], X[t, 1], X[t, 2], X[t, 3], mem)[2]

    @numba.njit(fastmath={"contract"}, error_model="numpy")
    def shifts(M, p, X):  # type: ignore[no-untyped-def]
        sc, inputs = mk._block(M, mk._O_CONST, mk._N_SCALARS), mk._block(M, mk._O_INPUTS, nu)
        ncon = int(M[mk._N_CONTACT])
        umax = mk._block(M, mk._O_UMAX, n)
        acc = 0.0
        for t in range(X.shape[0]):
            x_0, x_1, x_2, x_3 = X[t, 0], X[t, 1], X[t, 2], X[t, 3]
            U = mk._times_state(mk._block(M, mk._O_UNC, n * 4), x_0, x_1, x_2, x_3, n)
            for i in range(n):
                U[i] = min(max(U[i], -umax[i]), umax[i])
            acc += shift(M, p, x_0, x_1, x_2, x_3, U, ncon, n, nu, sc, inputs)[0][0]
        return acc

    @numba.njit(fastmath={"contract"}, error_model="numpy")
    def one(M, p, X, t, mem):  # type: ignore[no-untyped-def]
        return step(M, p, X[t, 0], X[t, 1], X[t, 2], X[t, 3], mem)[2]

    batch = np.linspace(-1.4, 2.8, 32)
    X, starts = _states(policy, batch, s, settings.period)
    Xs, starts_s = _states(policy, np.linspace(0.05, 0.3, 32), s, settings.period)
    mem, status = np.zeros(size), np.zeros(len(X), dtype=np.int64)
    replay(M, p, X[:5], starts[:5], mem, status[:5])
    shifts(M, p, X[:5])
    all_s = _cpu(lambda: replay(M, p, X, starts, mem, status))
    small_status = np.zeros(len(Xs), dtype=np.int64)
    small_s = _cpu(lambda: replay(M, p, Xs, starts_s, mem, small_status))
    shift_s = _cpu(lambda: shifts(M, p, X))
    lqr = strategy_controller("combined", PARAMS, s)
    pushes = [Push("impulse", m, TRUNK) for m in batch]
    common = dict(duration=4.0, dt=s.dt, pushes=pushes, criteria=s.criteria, band=s.band)
    run_batch(PARAMS, lqr, np.zeros((32, 4)), period=settings.period, **common)
    lqr_s = _cpu(lambda: run_batch(PARAMS, lqr, np.zeros((32, 4)), period=settings.period, **common))

    # one call at a time, by kind
    one(M, p, X, 0, mem)
    times, kinds = np.empty(len(X)), np.empty(len(X), dtype=np.int64)  # 0 no QP, 1 first QP, 2 later QP
    had_qp = False
    for t in range(len(X)):
        if starts[t]:
            mem[:] = 0.0
            had_qp = False
        t0 = time.perf_counter_ns()
        st = one(M, p, X, t, mem)
        times[t] = (time.perf_counter_ns() - t0) * 1e-9
        kinds[t] = 0 if st == 0 else (2 if had_qp else 1)
        had_qp = had_qp or st != 0
    members = 32
    by_kind = {}
    for code, name in enumerate(("no QP", "first QP of a trajectory", "later QPs (warm)")):
        sel = times[kinds == code]
        by_kind[name] = {
            "n": int(sel.size),
            "median_s": float(np.median(sel)) if sel.size else None,
            "mean_s": float(sel.mean()) if sel.size else None,
            "per_trajectory_s": float(sel.sum() / members),
        }
    steps, steps_small = len(X), len(Xs)
    result = {
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "numba_threads": numba.get_num_threads(),
            "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
        },
        "steps": steps,
        "qp_fraction": float(np.mean(status != 0)),
        "replay_all": {"per_step_s": all_s / steps, "per_trajectory_s": all_s / members},
        "replay_without_qp": {
            "per_step_s": small_s / steps_small,
            "per_trajectory_s": small_s / members,
            "qp_steps": int(np.sum(small_status != 0)),
        },
        "contact_shift_per_step_s": shift_s / steps,
        "kernel_lqr_cpu_per_trajectory_s": lqr_s / members,
        "by_kind_one_call_at_a_time": by_kind,
    }
    write_json(Path(args.out), result)
    print(f"MPC step, {steps} steps of 32 trajectories ({100 * result['qp_fraction']:.1f} % with a QP), CPU time")
    print(f"{'row':<34}{'per step (us)':>14}{'per trajectory (ms)':>21}")
    print(f"{'all steps (replay)':<34}{1e6 * all_s / steps:>14.2f}{1e3 * all_s / members:>21.3f}")
    print(f"{'pushes needing no QP (replay)':<34}{1e6 * small_s / steps_small:>14.2f}{1e3 * small_s / members:>21.3f}")
    print(f"{'contact shift alone':<34}{1e6 * shift_s / steps:>14.2f}{1e3 * shift_s / members:>21.3f}")
    print(f"{'kernel LQR, whole closed loop':<34}{'':>14}{1e3 * lqr_s / members:>21.3f}")
    print(f"\n{'one call at a time (wall)':<34}{'n':>6}{'median (us)':>13}{'mean (us)':>11}{'sum / traj (ms)':>17}")
    for name, row in by_kind.items():
        med = f"{1e6 * row['median_s']:.1f}" if row["n"] else "-"
        mean = f"{1e6 * row['mean_s']:.1f}" if row["n"] else "-"
        print(f"{name:<34}{row['n']:>6}{med:>13}{mean:>11}{1e3 * row['per_trajectory_s']:>17.3f}")
    print(f"load average (1 min) before / after: {load_before:.1f} / {os.getloadavg()[0]:.1f}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Speed and accuracy benchmarks of the closed-loop simulators, side by side in one run.

    python benchmarks/run.py            # full suite (several minutes on 2 cores)
    python benchmarks/run.py --quick    # smaller batches, for a smoke test

Every row simulates the same model (NAO preset), the same controller (the
combined LQR, Q = I, R = 1, NAO torque limits), the same horizon (10 s) and
step (1 ms) from small recoverable initial leans, and reports pendulum-steps
per second (members x steps / wall time) and the ratio to our batch kernel.
Prints a table and writes ``benchmarks/results.json``.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import numba
import numba.extending
import numpy as np
import scipy
import scipy.integrate
import scipy.linalg

import biped_balance as bb
from biped_balance.control.lqr import lqr_batch
from biped_balance.control.strategies import strategy_controller
from biped_balance.io.files import write_json
from biped_balance.model.dynamics import accel_terms, bias_terms, mass_terms, param_vector, smooth_sign
from biped_balance.sim import kernel

# The naive baseline compiles the library's elementwise dynamics as they are (libm calls).
for _fn in (smooth_sign, mass_terms, bias_terms, accel_terms):
    numba.extending.register_jitable(_fn)

HORIZON = 10.0
DT = 1e-3
STEPS = round(HORIZON / DT)
PARAMS = bb.preset("nao")
CONTROLLER = strategy_controller("combined", PARAMS)
PV = param_vector(PARAMS)
K = CONTROLLER.K.ravel().copy()
LIM = CONTROLLER.limit_vector()


def x0_batch(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x0 = np.zeros((n, 4))
    x0[:, 0] = rng.uniform(-0.02, 0.02, n)
    x0[:, 1] = rng.uniform(-0.02, 0.02, n)
    return x0


def timed(fn, repeat: int = 1) -> float:  # type: ignore[no-untyped-def]
    return timed_cpu(fn, repeat)[0]


def timed_cpu(fn, repeat: int = 1) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """Best wall time and the process CPU time (all threads) of that run, s.

    On a shared machine the CPU time shows how much of the cores the run got.
    """
    best, cpu = math.inf, math.inf
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall = time.perf_counter() - start
        if wall < best:
            best, cpu = wall, time.process_time() - start_cpu
    return best, cpu


@numba.njit(parallel=True, cache=True)
def naive_numba(x0, p, k, lim, dt, n_steps, out):  # type: ignore[no-untyped-def]
    """The straightforward compiled baseline: array-valued RK4 stages per trajectory."""
    for b in numba.prange(x0.shape[0]):
        x = x0[b].copy()
        for _ in range(n_steps):
            u = np.empty(2)
            u[0] = min(max(-(k[0] * x[0] + k[1] * x[1] + k[2] * x[2] + k[3] * x[3]), -lim[0]), lim[0])
            u[1] = min(max(-(k[4] * x[0] + k[5] * x[1] + k[6] * x[2] + k[7] * x[3]), -lim[1]), lim[1])
            ks = np.empty((4, 4))
            for s in range(4):
                if s == 0:
                    z = x.copy()
                elif s < 3:
                    z = x + 0.5 * dt * ks[s - 1]
                else:
                    z = x + dt * ks[s - 1]
                a1, a2 = accel_terms(z[0], z[1], z[2], z[3], u[0], u[1], p)
                ks[s, 0], ks[s, 1], ks[s, 2], ks[s, 3] = z[2], z[3], a1, a2
            x = x + dt / 6.0 * (ks[0] + 2.0 * ks[1] + 2.0 * ks[2] + ks[3])
        out[b] = x


@numba.njit(cache=True)
def _sin_rate(x):  # type: ignore[no-untyped-def]
    acc = 0.0
    for v in x:
        acc += math.sin(v)
    return acc


@numba.njit(cache=True)
def _exp_rate(x):  # type: ignore[no-untyped-def]
    acc = 0.0
    for v in x:
        acc += math.exp(v)
    return acc


@numba.njit(cache=True)
def _fma_rate(x):  # type: ignore[no-untyped-def]
    # 8 independent multiply-add chains per element: throughput, not latency (16 flops).
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
    for v in x:
        a0 = a0 * 0.999999 + v
        a1 = a1 * 0.999998 + v
        a2 = a2 * 0.999997 + v
        a3 = a3 * 0.999996 + v
        a4 = a4 * 0.999995 + v
        a5 = a5 * 0.999994 + v
        a6 = a6 * 0.999993 + v
        a7 = a7 * 0.999992 + v
    return a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7


@numba.njit(cache=True, fastmath={"contract"})
def _vector_fma_rate(x, reps):  # type: ignore[no-untyped-def]
    # Two chains of 16 multiply-adds per element of an L1-resident array, vectorised across
    # elements like the kernel across members (and allowed 512-bit vectors like it): 64 flops each.
    kernel._prefer_wide_vectors()
    for _ in range(reps):
        for i in range(x.size):
            a = x[i]
            b = a + 0.5
            for _k in range(16):
                a = a * 0.9999 + 1e-4
                b = b * 0.9998 + 2e-4
            x[i] = a + b
    return x


@numba.njit(cache=True)
def _vector_div_rate(x, reps):  # type: ignore[no-untyped-def]
    # 4 divisions per element, vectorised across elements
    kernel._prefer_wide_vectors()
    for _ in range(reps):
        for i in range(x.size):
            x[i] = 1.0 / (1.0 / (1.0 / (1.0 / (x[i] + 1.5) + 1.5) + 1.5) + 1.5)
    return x


def bench_kernel(sizes: list[int]) -> list[dict]:
    rows = []
    kernel.run_batch(PARAMS, CONTROLLER, x0_batch(2), duration=0.01, dt=DT)  # load the cached code
    for n in sizes:
        x0 = x0_batch(n)
        wall, cpu = timed_cpu(
            lambda x0=x0: kernel.run_batch(PARAMS, CONTROLLER, x0, duration=HORIZON, dt=DT), repeat=3 if n <= 100 else 1
        )
        rows.append(
            {
                "name": f"batch kernel, metrics only, batch {n}",
                "members": n,
                "wall_s": wall,
                "cpu_s": cpu,
                "steps_per_s": n * STEPS / wall,
                "steps_per_cpu_s": n * STEPS / cpu,
            }
        )
    return rows


def bench_naive(n: int) -> dict:
    x0 = x0_batch(n)
    out = np.empty_like(x0)
    naive_numba(x0[:2], PV, K, LIM, DT, 10, out[:2])
    wall, cpu = timed_cpu(lambda: naive_numba(x0, PV, K, LIM, DT, STEPS, out))
    return {
        "name": f"naive numba loop (prange), batch {n}",
        "members": n,
        "wall_s": wall,
        "cpu_s": cpu,
        "steps_per_s": n * STEPS / wall,
        "steps_per_cpu_s": n * STEPS / cpu,
    }


def _mujoco_model():  # type: ignore[no-untyped-def]
    import mujoco

    p = PARAMS
    xml = f"""<mujoco><option gravity="0 0 -{p.g!r}" timestep="{DT!r}" integrator="RK4"/>
      <worldbody><body name="leg"><joint name="ankle" type="hinge" axis="0 1 0" damping="{p.v1!r}"/>
        <inertial pos="0 0 {p.lc1!r}" mass="{p.m1!r}" diaginertia="{p.J1!r} {p.J1!r} {p.J1!r}"/>
        <body name="trunk" pos="0 0 {p.l1!r}"><joint name="hip" type="hinge" axis="0 1 0" damping="{p.v2!r}"/>
          <inertial pos="0 0 {p.lc2!r}" mass="{p.m2!r}" diaginertia="{p.J2!r} {p.J2!r} {p.J2!r}"/></body></body>
      </worldbody>
      <actuator><motor joint="ankle" ctrlrange="-{float(LIM[0])!r} {float(LIM[0])!r}"/>
        <motor joint="hip" ctrlrange="-{float(LIM[1])!r} {float(LIM[1])!r}"/></actuator></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def bench_mujoco(n: int) -> dict:
    import mujoco

    model = _mujoco_model()
    data = mujoco.MjData(model)
    Kmat = CONTROLLER.K
    x0 = x0_batch(n)

    def run() -> None:
        for i in range(n):
            mujoco.mj_resetData(model, data)
            data.qpos[:], data.qvel[:] = x0[i, :2], x0[i, 2:]
            for _ in range(STEPS):
                data.ctrl[:] = -Kmat @ np.concatenate([data.qpos, data.qvel])
                mujoco.mj_step(model, data)

    wall = timed(run)
    return {
        "name": f"MuJoCo mj_step, Python control loop, {n} trajectories",
        "members": n,
        "wall_s": wall,
        "steps_per_s": n * STEPS / wall,
        "note": "viscous friction only (no tanh Coulomb term)",
    }


def _field_offsets(data) -> tuple[int, int, int]:  # type: ignore[no-untyped-def]
    # Byte offsets of the qpos, qvel, ctrl pointers inside mjData, found by their values (the
    # callback gets a bare mjData*; the layout is the same for every MjData of a build).
    import ctypes

    words = np.ctypeslib.as_array((ctypes.c_uint64 * 40_000).from_address(data._address))
    found = [np.flatnonzero(words == arr.ctypes.data) for arr in (data.qpos, data.qvel, data.ctrl)]
    if any(f.size == 0 for f in found):
        raise RuntimeError("mjData layout not recognised")
    return int(found[0][0]) * 8, int(found[1][0]) * 8, int(found[2][0]) * 8


def _lqr_callback(offsets: tuple[int, int, int]):  # type: ignore[no-untyped-def]
    """The same saturated LQR as a native ``mjcb_control`` (numba cfunc, no Python per step)."""
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def address(typingctx, ptr):  # type: ignore[no-untyped-def]
        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            return builder.ptrtoint(args[0], ir.IntType(64))

        return types.intp(types.voidptr), codegen

    @intrinsic
    def field(typingctx, addr):  # type: ignore[no-untyped-def]
        # the double* stored at byte address addr
        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            slot = builder.inttoptr(args[0], ir.IntType(64).as_pointer())
            return builder.inttoptr(builder.load(slot), context.get_value_type(signature.return_type))

        return types.CPointer(types.float64)(types.intp), codegen

    k, (oq, ov, oc), l0, l1 = CONTROLLER.K.copy(), offsets, float(LIM[0]), float(LIM[1])

    @numba.cfunc(types.void(types.voidptr, types.voidptr))
    def callback(m, d):  # type: ignore[no-untyped-def]
        a = address(d)
        q = numba.carray(field(a + oq), 2)
        v = numba.carray(field(a + ov), 2)
        c = numba.carray(field(a + oc), 2)
        u1 = -(k[0, 0] * q[0] + k[0, 1] * q[1] + k[0, 2] * v[0] + k[0, 3] * v[1])
        u2 = -(k[1, 0] * q[0] + k[1, 1] * q[1] + k[1, 2] * v[0] + k[1, 3] * v[1])
        c[0] = min(max(u1, -l0), l0)
        c[1] = min(max(u2, -l1), l1)

    return callback


def bench_mujoco_rollout(n: int, threads: int) -> dict:
    """MuJoCo's fastest batch route: ``mujoco.rollout`` on a thread pool, control by a native callback."""
    import mujoco.rollout

    import mujoco

    model = _mujoco_model()
    datas = [mujoco.MjData(model) for _ in range(threads)]
    callback = _lqr_callback(_field_offsets(datas[0]))
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    init = np.zeros((n, mujoco.mj_stateSize(model, spec)))
    x0 = x0_batch(n)
    for i in range(n):
        mujoco.mj_resetData(model, datas[0])
        datas[0].qpos[:], datas[0].qvel[:] = x0[i, :2], x0[i, 2:]
        mujoco.mj_getState(model, datas[0], init[i], spec)
    ctrl = np.zeros((1, 1, model.nu))  # overwritten by the callback inside every mj_step
    mujoco.set_mjcb_control(callback.ctypes)
    try:
        mujoco.rollout.rollout(model, datas, init[:threads], ctrl, nstep=10)
        start = time.perf_counter()
        state, _ = mujoco.rollout.rollout(model, datas, init, ctrl, nstep=STEPS)
        wall = time.perf_counter() - start
    finally:
        mujoco.set_mjcb_control(None)
    drift = float(np.abs(state[:, -1, 1:3]).max())  # the closed loop holds (open loop falls)
    return {
        "name": f"MuJoCo rollout, {threads} threads, native (cfunc) LQR callback, {n} trajectories",
        "members": n,
        "wall_s": wall,
        "steps_per_s": n * STEPS / wall,
        "final_max_angle_rad": drift,
        "note": "control recomputed at each RK4 stage (mjcb_control); viscous friction only",
    }


def bench_solve_ivp(method: str) -> dict:
    x0 = x0_batch(1)[0]
    wall = timed(
        lambda: bb.simulate(
            PARAMS, CONTROLLER, x0, duration=HORIZON, dt=DT, method="solve_ivp", ivp_method=method, rtol=1e-6, atol=1e-9
        )
    )
    return {
        "name": f"solve_ivp {method}, rtol 1e-6, one trajectory",
        "members": 1,
        "wall_s": wall,
        "steps_per_s": STEPS / wall,
    }


def bench_control() -> dict:
    import control

    def update(t, x, u, params):  # type: ignore[no-untyped-def]
        return bb.forward_dynamics(x, CONTROLLER.torque(x), PARAMS)

    sys_nl = control.nlsys(update, None, states=4, inputs=0, outputs=4, name="biped")
    t = np.linspace(0.0, HORIZON, STEPS + 1)
    wall = timed(lambda: control.input_output_response(sys_nl, t, 0, X0=x0_batch(1)[0]))
    return {
        "name": "control.input_output_response, one trajectory",
        "members": 1,
        "wall_s": wall,
        "steps_per_s": STEPS / wall,
    }


def bench_lqr(n: int) -> list[dict]:
    rng = np.random.default_rng(2)
    p = PARAMS
    import dataclasses

    variants = [
        dataclasses.replace(
            p, m1=p.m1 * rng.uniform(0.8, 1.2), m2=p.m2 * rng.uniform(0.8, 1.2), lc2=p.lc2 * rng.uniform(0.8, 1.2)
        )
        for _ in range(n)
    ]
    models = [bb.linearize(v, actuation="ankle+hip") for v in variants]
    wall = timed(lambda: lqr_batch(models, R=1.0), repeat=2)
    sample = models[:200]

    def loop() -> None:
        for m in sample:
            scipy.linalg.solve_continuous_are(m.A, m.B, np.eye(4), np.eye(2))

    per = timed(loop) / len(sample)
    return [
        {"name": f"batched LQR, {n} designs", "members": n, "wall_s": wall, "per_design_s": wall / n},
        {
            "name": f"scipy solve_continuous_are loop, {n} designs (from 200)",
            "members": n,
            "wall_s": per * n,
            "per_design_s": per,
        },
    ]


def ceiling() -> dict:
    """Ceilings for one RK4 step: the old scalar libm route and the vector route of the kernel."""
    x = np.linspace(-1.0, 1.0, 2_000_000)
    _sin_rate(x[:10]), _exp_rate(x[:10]), _fma_rate(x[:10])
    t_sin = timed(lambda: _sin_rate(x), repeat=3) / x.size
    t_exp = timed(lambda: _exp_rate(x), repeat=3) / x.size
    t_fma = timed(lambda: _fma_rate(x), repeat=3) / (16 * x.size)
    # Scalar: 4 stages x (sin q1, sin q2, cos q2, sin(q1+q2), 2 exp for the friction's tanh) and
    # ~90 flops per stage, ~60 for the control law and the update.
    trig, exps, flops = 4 * 4, 4 * 2, 4 * 90 + 60
    per_step = trig * t_sin + exps * t_exp + flops * t_fma
    # Vector (the kernel): sin/cos/exp are polynomials, so the step is flops and divisions only.
    # Counted from kernel.py, per stage: 2 sincos x ~30 (reduction, two degree-6 polynomials,
    # quadrant selects), 2 exp x ~22 (reduction, degree 13, 2**k), dynamics and tanh ~50;
    # per step 4 stages + event test ~35 + RK4 update ~30 + control and bookkeeping ~25
    # = ~750 operations, and 5 divisions (one per stage, one for the CoP).
    y = np.linspace(0.1, 1.0, 2048)
    _vector_fma_rate(y.copy(), 1), _vector_div_rate(y.copy(), 1)
    reps = 2000
    t_vflop = timed(lambda: _vector_fma_rate(y.copy(), reps), repeat=3) / (64 * y.size * reps)
    t_vdiv = timed(lambda: _vector_div_rate(y.copy(), reps), repeat=3) / (4 * y.size * reps)
    vflops, vdivs = 750, 5
    cores = os.cpu_count() or 1
    return {
        "t_sin_ns": t_sin * 1e9,
        "t_exp_ns": t_exp * 1e9,
        "t_flop_ns": t_fma * 1e9,
        "transcendentals_per_step": trig + exps,
        "flops_per_step": flops,
        "cores": cores,
        "scalar_ceiling_steps_per_s": cores / per_step,
        "vector_flop_ns": t_vflop * 1e9,
        "vector_div_ns": t_vdiv * 1e9,
        "vector_ops_per_step": vflops,
        "vector_divs_per_step": vdivs,
        "vector_ceiling_steps_per_s": cores / (vflops * t_vflop + vdivs * t_vdiv),
        "note": "scalar: libm calls (the previous kernel); vector: per-element cost of vectorised "
        "multiply-adds and divisions at the kernel's vector width, all operations counted as one",
    }


def accuracy(n: int = 3) -> dict:
    """Kernel RK4 at 1 ms (control held per step) against solve_ivp rtol 1e-10 of the same held control."""
    x0s = x0_batch(n, seed=5) * 5
    got = kernel.run_batch(PARAMS, CONTROLLER, x0s, duration=HORIZON, dt=DT, record=True)
    errors = []
    for i in range(n):
        x = x0s[i].copy()
        ref = [x[:2].copy()]
        for _ in range(STEPS):
            u = CONTROLLER.torque(x)
            sol = scipy.integrate.solve_ivp(
                lambda _t, z, u=u: bb.forward_dynamics(z, u, PARAMS),
                (0.0, DT),
                x,
                method="DOP853",
                rtol=1e-10,
                atol=1e-12,
            )
            x = sol.y[:, -1]
            ref.append(x[:2].copy())
        errors.append(float(np.abs(np.array(ref) - got.x[i, :, :2]).max()))
    return {"trajectories": n, "max_angle_error_rad": max(errors), "per_trajectory": errors}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small batches (smoke test)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results.json")))
    args = ap.parse_args()
    sizes = [1, 100, 1000] if args.quick else [1, 100, 10_000, 100_000]
    rows = bench_kernel(sizes)
    ref = rows[-2 if not args.quick else -1]  # the 10^4 (quick: 10^3) batch is the reference
    rows.append(bench_naive(1000 if args.quick else 10_000))
    rows.append(bench_mujoco(2 if args.quick else 5))
    rows.append(bench_mujoco_rollout(8 if args.quick else 64, os.cpu_count() or 1))
    rows.append(bench_solve_ivp("RK45"))
    rows.append(bench_solve_ivp("LSODA"))
    rows.append(bench_control())
    lqr_rows = bench_lqr(1000 if args.quick else 10_000)
    roof = ceiling()
    acc = accuracy(1 if args.quick else 3)
    print(f"{'row':62s} {'wall (s)':>10s} {'M steps/s':>10s} {'kernel / row':>12s} {'M steps/CPU-s':>14s}")
    for r in rows:
        ratio = ref["steps_per_s"] / r["steps_per_s"]
        r["kernel_over_row"] = ratio
        per_cpu = f"{r['steps_per_cpu_s'] / 1e6:14.2f}" if "steps_per_cpu_s" in r else ""
        print(f"{r['name'][:62]:62s} {r['wall_s']:10.3f} {r['steps_per_s'] / 1e6:10.3f} {ratio:12.2f} {per_cpu}")
    for r in lqr_rows:
        print(f"{r['name']:62s} {r['wall_s']:10.3f} {'':>10s} {r['per_design_s'] * 1e6:9.1f} µs/design")
    frac = ref["steps_per_s"] / roof["vector_ceiling_steps_per_s"]
    print(
        f"scalar libm ceiling {roof['scalar_ceiling_steps_per_s'] / 1e6:.1f} M steps/s on {roof['cores']} cores "
        f"(sin {roof['t_sin_ns']:.1f} ns, exp {roof['t_exp_ns']:.1f} ns, flop {roof['t_flop_ns']:.2f} ns); "
        f"vector ceiling {roof['vector_ceiling_steps_per_s'] / 1e6:.1f} M steps/s "
        f"({roof['vector_flop_ns']:.3f} ns/op, {roof['vector_div_ns']:.2f} ns/div per element); "
        f"kernel at {100 * frac:.0f} % of the vector ceiling"
    )
    print(f"accuracy: max angle error {acc['max_angle_error_rad']:.2e} rad over {acc['trajectories']} trajectories")
    results = {
        "machine": {
            "python": sys.version.split()[0],
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "numba": numba.__version__,
            "platform": platform.platform(),
            "cores": os.cpu_count(),
        },
        "settings": {"horizon_s": HORIZON, "dt_s": DT, "controller": "combined LQR, Q=I, R=1, NAO limits"},
        "rows": rows,
        "lqr": lqr_rows,
        "ceiling": roof,
        "kernel_fraction_of_ceiling": frac,
        "accuracy": acc,
    }
    write_json(args.out, results)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

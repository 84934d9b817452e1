"""The batch kernel against a hand-written C SIMD probe of the same closed loop, in one run.

    python benchmarks/c_probe.py            # batch 10 000, 10 s at 1 ms (about a minute on 2 cores)
    python benchmarks/c_probe.py --quick    # batch 1 000, for a smoke test

The row "batch kernel, metrics only, batch 10000" of ``benchmarks/run.py``
(NAO preset, combined LQR, 10 s horizon, 1 ms RK4 step, small random leans)
is run by :func:`biped_balance.sim.kernel.run_batch` and by a small C file
written here: the same RK4 with the control held over each step, the same
accelerations (mass matrix, bias, gravity, tanh-smoothed Coulomb and viscous
friction, force-push terms), the same saturation, ankle bounds and velocity
limits, the same event test (divergence at pi/2, non-finite state), metrics
(event, event time, return time, peak torques) and early exit per block,
members in blocks of 16 lanes (structure of arrays), the lane loop a
``#pragma omp simd`` loop, blocks spread over OpenMP threads.  sin, cos and
exp are the kernel's own polynomials (:mod:`biped_balance.model.vector_math`),
not libm.  The C reads the kernel's own per-member constant table
(``kernel._member_table``), so both start from the same numbers.

Both run on the same initial states in interleaved rounds; the table gives
the best wall time of each and the ratio kernel / C (best against best), and
the script checks that both give the same recovered/failed verdict on every
member.  Final states: the kernel's metrics-only run keeps none, so they come
from a recorded kernel run (in chunks; bit-identical to the metrics run by the
kernel's design) against the C's.  Writes ``benchmarks/c_probe.json``.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from run import CONTROLLER, DT, HORIZON, PARAMS, STEPS, x0_batch  # the row timed: benchmarks/run.py's

from biped_balance.io.files import write_json
from biped_balance.model import vector_math as vm
from biped_balance.model.events import Event, FailureCriteria
from biped_balance.sim import kernel

CRITERIA = FailureCriteria(foot=None, joint_range=None)  # run_batch's default: divergence only
BAND = 0.01  # run_batch's default return band, rad
THREADS = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
# -fno-trapping-math lets gcc if-convert the lane loop (its selects and comparisons) and so vectorise it;
# it changes no result (no floating-point exception is ever inspected).
FLAGS = ["-O3", "-march=native", "-fno-trapping-math", "-fopenmp", "-shared", "-fPIC"]


def _c_source() -> str:
    """The C probe; the row indices of the constant table and the polynomial coefficients come from the kernel."""
    k = kernel
    rows = {
        name: getattr(k, "_" + name)
        for name in (
            "A11 B M22 M12 G1 G2 CF1 CF2 V1 V2 ALPHA LEAD TRUNK K U0 LIM ISF MAG START STOP X0 NCONST LANES"
        ).split()
    }
    defines = "\n".join(f"#define R_{name} {value}" for name, value in rows.items())
    poly = {
        name: repr(float(getattr(vm, "_" + name)))
        for name in "TWO_OVER_PI PIO2_1 PIO2_2 PIO2_3 S1 S2 S3 S4 S5 S6 C1 C2 C3 C4 C5 C6 INV_LN2 LN2_HI LN2_LO".split()
    }
    consts = "\n".join(f"static const double {name} = {value};" for name, value in poly.items())
    taylor = "\n".join(f"static const double E{i} = {float(e)!r};" for i, e in enumerate(vm._E))
    return rf"""
#include <math.h>
#include <stdint.h>
#include <string.h>
{defines}
{consts}
{taylor}
#define L R_LANES
#define INL static inline __attribute__((always_inline))

/* sin and cos as model/vector_math.sincos_terms: Cody-Waite reduction, fdlibm kernel polynomials */
INL void sincos_p(double x, double *sn, double *cs) {{
    double k = rint(x * TWO_OVER_PI);
    double r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    double z = r * r;
    double s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    double c = 1.0 - 0.5 * z + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    double n = k - 4.0 * floor(0.25 * k);
    *sn = n == 0.0 ? s : (n == 1.0 ? c : (n == 2.0 ? -s : -c));
    *cs = n == 0.0 ? c : (n == 1.0 ? -s : (n == 2.0 ? -c : s));
}}

/* exp(x), x <= 0, as model/vector_math.exp_neg_terms; 2**k from its bits (k + 1023 + 2**52, shifted) */
INL double exp_neg(double x) {{
    x = x > -40.0 ? x : -40.0;
    double k = rint(x * INV_LN2);
    double r = (x - k * LN2_HI) - k * LN2_LO;
    double p = E12 + r * E13;
    p = E11 + r * p; p = E10 + r * p; p = E9 + r * p; p = E8 + r * p; p = E7 + r * p;
    p = E6 + r * p; p = E5 + r * p; p = E4 + r * p; p = E3 + r * p; p = E2 + r * p;
    p = 1.0 + r * p;
    p = 1.0 + r * p;
    double t = k + 4503599627371519.0;
    uint64_t b;
    memcpy(&b, &t, 8);
    b <<= 52;
    double two_k;
    memcpy(&two_k, &b, 8);
    return p * two_k;
}}

/* accelerations as kernel._accel_source (one division for the two tanh and the determinant) */
INL void accel(double C[][L], int j, double q1, double q2, double w1, double w2, double u1, double u2,
               double f, double *a1, double *a2) {{
    double s1, c1, s2, c2;
    sincos_p(q1, &s1, &c1);
    sincos_p(q2, &s2, &c2);
    double s12 = s1 * c2 + c1 * s2;
    double c12 = c1 * c2 - s1 * s2;
    double bc = C[R_B][j] * c2;
    double m11 = C[R_A11][j] + 2.0 * bc;
    double m22 = C[R_M22][j];
    double m12 = C[R_M12][j] + bc;
    double h = C[R_B][j] * s2;
    double trunk = C[R_G2][j] * s12;
    double b1 = -h * (2.0 * w1 * w2 + w2 * w2) - C[R_G1][j] * s1 - trunk;
    double b2 = h * w1 * w1 - trunk;
    double z1 = C[R_ALPHA][j] * w1;
    double z2 = C[R_ALPHA][j] * w2;
    double e1 = exp_neg(-2.0 * fabs(z1));
    double e2 = exp_neg(-2.0 * fabs(z2));
    double d1 = 1.0 + e1;
    double d2 = 1.0 + e2;
    double det = m11 * m22 - m12 * m12;
    double inv = 1.0 / (det * d1 * d2);
    double t1 = copysign((1.0 - e1) * (d2 * det) * inv, z1);
    double t2 = copysign((1.0 - e2) * (d1 * det) * inv, z2);
    double ptrunk = C[R_TRUNK][j] * c12 * f;
    double r1 = u1 + (C[R_LEAD][j] * c1 * f + ptrunk) - C[R_CF1][j] * t1 - C[R_V1][j] * w1 - b1;
    double r2 = u2 + ptrunk - C[R_CF2][j] * t2 - C[R_V2][j] * w2 - b2;
    double idet = (d1 * d2) * inv;
    *a1 = (m22 * r1 - m12 * r2) * idet;
    *a2 = (m11 * r2 - m12 * r1) * idet;
}}

INL double push_force(double C[][L], int j, double t) {{
    return (C[R_ISF][j] != 0.0) & (C[R_START][j] <= t) & (t < C[R_STOP][j]) ? C[R_MAG][j] : 0.0;
}}

/* The metrics-only closed loop of kernel._kernel_source without impulses, imperfections, foot and
   joint-range events (none in this benchmark).  out: (nb, 9) rows of event, event time, return time,
   peak torque 1, 2, final q1, q2, w1, w2. */
void probe(int nb, const double *CONST, double dt, int n_steps, double band, double divergence,
           double diverged, int threads, double *out) {{
    const double h2 = 0.5 * dt;
    const int nblocks = (nb + L - 1) / L;
    const double last_step = (double)n_steps;
#pragma omp parallel for schedule(static) num_threads(threads)
    for (int blk = 0; blk < nblocks; blk++) {{
        const int base = blk * L;
        double C[R_NCONST][L];
        double q1[L], q2[L], w1[L], w2[L], u1[L], u2[L], act[L], ev[L], evt[L], last[L], pk1[L], pk2[L];
        for (int j = 0; j < L; j++) {{
            int m = base + j < nb ? base + j : nb - 1;
            for (int r = 0; r < R_NCONST; r++) C[r][j] = CONST[(size_t)m * R_NCONST + r];
            q1[j] = C[R_X0][j]; q2[j] = C[R_X0 + 1][j]; w1[j] = C[R_X0 + 2][j]; w2[j] = C[R_X0 + 3][j];
            u1[j] = u2[j] = 0.0;
            act[j] = base + j < nb ? 1.0 : 0.0;
            ev[j] = 0.0; evt[j] = NAN; last[j] = -1.0; pk1[j] = pk2[j] = 0.0;
        }}
        for (int step = 0; step <= n_steps; step++) {{
            const double t = step * dt;
            const double fstep = (double)step;
#pragma omp simd
            for (int j = 0; j < L; j++) {{
                /* the control, held over the step: u0 - K x, saturation, ankle bounds, velocity limits */
                double x1 = q1[j], x2 = q2[j], y1 = w1[j], y2 = w2[j];
                double v1 = C[R_U0][j]
                    - (C[R_K][j] * x1 + C[R_K + 1][j] * x2 + C[R_K + 2][j] * y1 + C[R_K + 3][j] * y2);
                double v2 = C[R_U0 + 1][j]
                    - (C[R_K + 4][j] * x1 + C[R_K + 5][j] * x2 + C[R_K + 6][j] * y1 + C[R_K + 7][j] * y2);
                double l0 = C[R_LIM][j], l1 = C[R_LIM + 1][j];
                v1 = v1 > -l0 ? v1 : -l0; v1 = v1 < l0 ? v1 : l0;
                v2 = v2 > -l1 ? v2 : -l1; v2 = v2 < l1 ? v2 : l1;
                v1 = v1 > C[R_LIM + 4][j] ? v1 : C[R_LIM + 4][j]; v1 = v1 < C[R_LIM + 5][j] ? v1 : C[R_LIM + 5][j];
                v1 = v1 * (1.0 - (double)((fabs(y1) >= C[R_LIM + 2][j]) & (v1 * y1 > 0.0)));
                v2 = v2 * (1.0 - (double)((fabs(y2) >= C[R_LIM + 3][j]) & (v2 * y2 > 0.0)));
                const int on = act[j] != 0.0;
                double uu1 = on ? v1 : u1[j], uu2 = on ? v2 : u2[j];
                u1[j] = uu1; u2[j] = uu2;
                /* RK4 */
                double f0 = push_force(C, j, t), fm = push_force(C, j, t + h2), fe = push_force(C, j, t + dt);
                double a1, a2, b1, b2, g1, g2, d1, d2;
                accel(C, j, x1, x2, y1, y2, uu1, uu2, f0, &a1, &a2);
                /* the event test at the step start: divergence only (no foot, no joint range) */
                int inside = (fabs(x1) <= divergence) & (fabs(x2) <= divergence);
                double code = inside ? 0.0 : diverged;
                accel(C, j, x1 + h2 * y1, x2 + h2 * y2, y1 + h2 * a1, y2 + h2 * a2, uu1, uu2, fm, &b1, &b2);
                accel(C, j, x1 + h2 * (y1 + h2 * a1), x2 + h2 * (y2 + h2 * a2), y1 + h2 * b1, y2 + h2 * b2, uu1, uu2,
                      fm, &g1, &g2);
                accel(C, j, x1 + dt * (y1 + h2 * b1), x2 + dt * (y2 + h2 * b2), y1 + dt * g1, y2 + dt * g2, uu1, uu2,
                      fe, &d1, &d2);
                double nq1 = x1 + dt / 6.0 * (y1 + 2.0 * (y1 + h2 * a1) + 2.0 * (y1 + h2 * b1) + (y1 + dt * g1));
                double nq2 = x2 + dt / 6.0 * (y2 + 2.0 * (y2 + h2 * a2) + 2.0 * (y2 + h2 * b2) + (y2 + dt * g2));
                double nw1 = y1 + dt / 6.0 * (a1 + 2.0 * b1 + 2.0 * g1 + d1);
                double nw2 = y2 + dt / 6.0 * (a2 + 2.0 * b2 + 2.0 * g2 + d2);
                int finite = ((nq1 - nq1) + (nq2 - nq2) + (nw1 - nw1) + (nw2 - nw2)) == 0.0;
                int ok = on & inside; /* diverged != 0: as code == 0 */
                int move = ok & (fstep < last_step); /* a double comparison: vector masks of one kind */
                int fell = on & !inside;
                int blew = move & !finite;
                ev[j] = fell ? code : (blew ? diverged : ev[j]);
                evt[j] = fell ? t : (blew ? (step + 1) * dt : evt[j]);
                act[j] = (fell | blew) ? 0.0 : act[j];
                pk1[j] = (on & (fabs(uu1) > pk1[j])) ? fabs(uu1) : pk1[j];
                pk2[j] = (on & (fabs(uu2) > pk2[j])) ? fabs(uu2) : pk2[j];
                last[j] = (ok & ((fabs(x1) > band) | (fabs(x2) > band))) ? fstep : last[j];
                int keep = move & finite;
                q1[j] = keep ? nq1 : x1;
                q2[j] = keep ? nq2 : x2;
                w1[j] = keep ? nw1 : y1;
                w2[j] = keep ? nw2 : y2;
            }}
            int alive = 0;
            for (int j = 0; j < L; j++) alive |= act[j] != 0.0;
            if (!alive) break; /* every member of the block has ended */
        }}
        for (int j = 0; j < L && base + j < nb; j++) {{
            double *o = out + (size_t)(base + j) * 9;
            o[0] = ev[j];
            o[1] = evt[j];
            o[2] = (ev[j] != 0.0 || last[j] == n_steps) ? NAN : (last[j] + 1.0) * dt;
            o[3] = pk1[j]; o[4] = pk2[j];
            o[5] = q1[j]; o[6] = q2[j]; o[7] = w1[j]; o[8] = w2[j];
        }}
    }}
}}
"""


def build(workdir: Path, compiler: str = "cc") -> tuple[ctypes.CDLL, dict]:
    """Compile the probe into a shared library; the compiler's vectorisation report tells whether the lane loop
    vectorised.  With clang (LLVM, the compiler family numba uses) the report is ``-Rpass=loop-vectorize``'s
    and, where no OpenMP runtime links, the lanes' ``omp simd`` alone (``-fopenmp-simd``: one thread)."""
    src = workdir / "probe.c"
    lib = workdir / "probe.so"
    src.write_text(_c_source())
    cc = shutil.which(compiler)
    if cc is None:
        print(f"c_probe.py: error: --cc: no compiler named {compiler!r} on PATH", file=sys.stderr)
        sys.exit(2)
    version = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout.splitlines()[0]
    clang = "clang" in version
    flags = list(FLAGS)
    report_flag = "-Rpass=loop-vectorize" if clang else "-fopt-info-vec-optimized"
    cmd = [cc, *flags, report_flag, "-o", str(lib), str(src), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0 and clang:  # no libomp: the lanes' simd pragma only, one thread
        flags[flags.index("-fopenmp")] = "-fopenmp-simd"
        if THREADS != 1:
            sys.exit(f"{compiler}: no OpenMP runtime links, so the C runs one thread: run with NUMBA_NUM_THREADS=1")
        cmd = [cc, *flags, report_flag, "-o", str(lib), str(src), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{compiler} failed: {done.stderr.strip()[-2000:]}")
    lines = (done.stdout + done.stderr).splitlines()
    report = [line.split("/")[-1] for line in lines if "vectorized" in line]
    # the lane loop: gcc names it by its first statement, a few lines below the pragma
    pragma = src.read_text().splitlines().index("#pragma omp simd") + 1
    lane_lines = {f"probe.c:{line}:" for line in range(pragma, pragma + 6)}
    dll = ctypes.CDLL(str(lib))
    dbl = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
    dll.probe.argtypes = [ctypes.c_int, dbl, ctypes.c_double, ctypes.c_int, ctypes.c_double]
    dll.probe.argtypes += [ctypes.c_double, ctypes.c_double, ctypes.c_int, dbl]
    dll.probe.restype = None
    info = {
        "compiler": version,
        "flags": [*flags, "-lm"],
        "vectorised_loops": report,
        "lane_loop_vectorised": any(
            any(w in line for w in ("loop vectorized", "vectorized loop"))
            and ":".join(line.split(":")[:2]) + ":" in lane_lines
            for line in report
        ),
    }
    return dll, info


def run_c(dll: ctypes.CDLL, const: np.ndarray) -> np.ndarray:
    out = np.empty((const.shape[0], 9))
    crit = CRITERIA.vector()
    dll.probe(const.shape[0], const, DT, STEPS, BAND, float(crit[11]), float(Event.DIVERGED), THREADS, out)
    return out


def run_kernel(x0: np.ndarray) -> kernel.BatchMetrics:
    # the call benchmarks/run.py times
    return kernel.run_batch(PARAMS, CONTROLLER, x0, duration=HORIZON, dt=DT)


def kernel_final_states(x0: np.ndarray, chunk: int = 1000) -> np.ndarray:
    """The kernel's final states, from recorded runs in chunks (the metrics-only run keeps none)."""
    out = np.empty_like(x0)
    for lo in range(0, x0.shape[0], chunk):
        rec = kernel.run_batch(PARAMS, CONTROLLER, x0[lo : lo + chunk], duration=HORIZON, dt=DT, record=True)
        assert rec.x is not None
        out[lo : lo + chunk] = rec.x[:, -1]
    return out


def cpu_info() -> dict:
    """CPU model and vector extensions (Linux /proc/cpuinfo; empty elsewhere)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return {}
    fields = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
    fields = {key.strip(): value.strip() for key, value in fields.items()}
    flags = set(fields.get("flags", "").split())
    return {"model": fields.get("model name", ""), "avx2": "avx2" in flags, "avx512f": "avx512f" in flags}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="batch 1000, 2 rounds (smoke test)")
    ap.add_argument("--rounds", type=int, default=None, help="interleaved rounds (default 4; quick 2)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("c_probe.json")))
    ap.add_argument(
        "--cc", default="cc", help="the C compiler (default cc: gcc here; clang: LLVM, the compiler family numba uses)"
    )
    args = ap.parse_args()
    n = 1000 if args.quick else 10_000
    rounds = args.rounds or (2 if args.quick else 4)
    load_before = os.getloadavg()
    x0 = x0_batch(n)
    const, _ = kernel._member_table([PARAMS], [CONTROLLER], x0, CRITERIA.vector())
    const = np.ascontiguousarray(const)
    run_kernel(x0_batch(2))  # load the kernel's cached code
    with tempfile.TemporaryDirectory(prefix="c-probe-") as tmp:
        dll, build_info = build(Path(tmp), args.cc)
        run_c(dll, const[:32])  # start the OpenMP pool
        times: dict[str, list[float]] = {"kernel": [], "c": []}
        for _ in range(rounds):
            start = time.perf_counter()
            got = run_kernel(x0)
            times["kernel"].append(time.perf_counter() - start)
            start = time.perf_counter()
            c_out = run_c(dll, const)
            times["c"].append(time.perf_counter() - start)
    load_after = os.getloadavg()
    k_final = kernel_final_states(x0)

    c_event, c_ret = c_out[:, 0].astype(np.int64), c_out[:, 2]
    c_recovered = np.equal(c_event, 0) & ~np.isnan(c_ret)
    differ = np.flatnonzero(got.recovered != c_recovered)
    same_nan = np.isnan(got.return_time) == np.isnan(c_ret)
    ret_diff = np.abs(np.nan_to_num(got.return_time) - np.nan_to_num(c_ret))
    checks = {
        "members": n,
        "kernel_recovered": int(got.recovered.sum()),
        "c_recovered": int(c_recovered.sum()),
        "verdicts_differ": int(differ.size),
        "differing_members": differ[:50].tolist(),
        "events_differ": int((got.event != c_event).sum()),
        "return_time_nan_differ": int((~same_nan).sum()),
        "return_times_differ": int((ret_diff > 0).sum()),
        "max_return_time_diff_s": float(ret_diff.max()),
        "max_peak_torque_diff_nm": float(np.abs(got.peak_torque - c_out[:, 3:5]).max()),
        "max_final_state_diff": float(np.abs(k_final - c_out[:, 5:9]).max()),
        "max_abs_final_state": float(np.abs(k_final).max()),
        "final_states_bit_identical": int(np.all(k_final == c_out[:, 5:9], axis=1).sum()),
    }
    best = {name: min(ts) for name, ts in times.items()}
    ratio = best["c"] / best["kernel"]  # kernel speed / C speed
    print(f"{'row':44s} {'best wall (s)':>13s} {'all rounds (s)':>30s} {'M steps/s':>10s}")
    compiler = "clang" if "clang" in build_info["compiler"] else "gcc"
    for name, label in (("kernel", "batch kernel (numba), metrics only"), ("c", f"C probe ({compiler}, omp simd)")):
        rounds_s = " ".join(f"{t:.3f}" for t in times[name])
        print(f"{label + f', batch {n}':44s} {best[name]:13.3f} {rounds_s:>30s} {n * STEPS / best[name] / 1e6:10.2f}")
    print(f"kernel / C speed (best against best): {ratio:.3f}  (goal >= 0.9)")
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f}; {THREADS} threads each")
    print(
        f"verdicts: kernel {checks['kernel_recovered']} recovered, C {checks['c_recovered']}, "
        f"{checks['verdicts_differ']} members differ; events differ on {checks['events_differ']}; "
        f"max |final state diff| {checks['max_final_state_diff']:.2e} "
        f"(largest |final state| {checks['max_abs_final_state']:.2e}), "
        f"{checks['final_states_bit_identical']} of {n} final states bit-identical; "
        f"max return-time diff {checks['max_return_time_diff_s']:.3g} s, "
        f"max peak-torque diff {checks['max_peak_torque_diff_nm']:.2e} N·m"
    )
    print(f"C lane loop vectorised: {build_info['lane_loop_vectorised']}")
    results = {
        "machine": {
            "python": sys.version.split()[0],
            "numpy": np.__version__,
            "numba": numba.__version__,
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cores": os.cpu_count(),
            "cpu": cpu_info(),
            "load_before": list(load_before),
            "load_after": list(load_after),
        },
        "settings": {
            "horizon_s": HORIZON,
            "dt_s": DT,
            "members": n,
            "rounds": rounds,
            "threads": THREADS,
            "controller": "combined LQR, Q=I, R=1, NAO limits",
            "criteria": "divergence at pi/2 only (run_batch's default)",
            "c_math": "the kernel's polynomials (model/vector_math.py), not libm",
        },
        "c_build": build_info,
        "times_s": times,
        "best_s": best,
        "steps_per_s": {name: n * STEPS / t for name, t in best.items()},
        "kernel_over_c": ratio,
        "checks": checks,
    }
    write_json(args.out, results)
    print(f"wrote {args.out}")
    return 0 if checks["verdicts_differ"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())

"""The CasADi functions of flexarm.casadi against flexarm's own C++ (docs/casadi.md).

For one arm (default: the benchmark arm 2 links × 2 modes, stiffened, of
bench/bench_arms.hpp) this script measures in one run:

- graph sizes: tape nodes, n_instructions of f(x, u) and of its Jacobian
  ∂ẋ/∂(x, u), and the size of the C source Function.generate writes for both;
- native time per evaluation: the generated C compiled with the system C
  compiler (-O3) and timed in a C loop (median CPU time of 7 repeats),
  against flexarm-bench's (median CPU time of 5 repetitions)
  forward_dynamics and forward_dynamics_derivatives for the same arm
  (Google Benchmark, same machine, same run; needs the bench build, see
  bench/README.md);
- time per call from Python: arm.forward_dynamics and
  arm.forward_dynamics_derivatives against the CasADi VM and the compiled
  function loaded with casadi.external (all of them pay Python's call
  overhead, CasADi's is larger).

Use: python bench/casadi_functions.py [--links 2] [--modes 2] [--linear] [--bench PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sysconfig
import tempfile
import time
import timeit
from pathlib import Path

import casadi as ca
import numpy as np

import flexarm
import flexarm.casadi as fc

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <math.h>
static double now(void) { struct timespec t; clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
#define TIME(NAME, NIN)                                                                         \
  {                                                                                            \
    casadi_int sz_arg, sz_res, sz_iw, sz_w;                                                    \
    NAME##_work(&sz_arg, &sz_res, &sz_iw, &sz_w);                                              \
    const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg + 1));                    \
    casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res + 1));                          \
    casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw + 1));                                 \
    casadi_real* w = malloc(sizeof(casadi_real) * (sz_w + 1));                                 \
    static casadi_real out[4096];                                                              \
    arg[0] = x; arg[1] = u; res[0] = out;                                                      \
    double t[7];                                                                               \
    for (int r = 0; r < 7; ++r) {                                                              \
      double t0 = now();                                                                       \
      for (long k = 0; k < reps; ++k) { x[0] += 1e-12; NAME(arg, res, iw, w, 0); }             \
      t[r] = (now() - t0) / reps;                                                              \
    }                                                                                          \
    for (int i = 1; i < 7; ++i)                                                                \
      for (int j = i; j > 0 && t[j] < t[j - 1]; --j) { double s = t[j]; t[j] = t[j - 1]; t[j - 1] = s; } \
    printf("%s %.6e %.17g\n", #NAME, t[3], out[NIN]);                                          \
  }
int main(int argc, char** argv) {
  long reps = atol(argv[1]);
  static casadi_real x[1024], u[64];
  for (int k = 0; k < NX; ++k) x[k] = 0.3 * sin(1.0 + k);
  for (int k = 0; k < NU; ++k) u[k] = 0.2 * cos(1.0 + k);
  TIME(flexarm_dynamics, 0)
  TIME(flexarm_dynamics_jac, 0)
  return 0;
}
"""


def bench_arm(n: int, m: int, stiffening: bool) -> flexarm.Arm:
    """The arm of bench/bench_arms.hpp (De Luca & Siciliano parameters)."""
    links = [flexarm.Link(length=0.5, mass_per_length=0.2, flexural_rigidity=1.0, modes=m) for _ in range(n)]
    hubs = [flexarm.Hub(mass=0.0 if i == 0 else 1.0, inertia=0.1) for i in range(n)]
    return flexarm.Arm(links, hubs, flexarm.Payload(0.1, 5e-4), geometric_stiffening=stiffening)


def per_call(fn, number: int) -> float:
    """Best of 7 repeats of `number` calls, seconds per call."""
    return min(timeit.repeat(fn, number=number, repeat=7)) / number


def flexarm_native(bench: Path, n: int, m: int, stiff: bool) -> dict[str, float]:
    """flexarm-bench's median CPU time [s] of forward_dynamics(_derivatives) for the arm."""
    name = f"links:{n}/modes:{m}/stiff:{int(stiff)}"
    out = subprocess.run(
        [str(bench), f"--benchmark_filter=^forward_dynamics(_derivatives)?/{name}$", "--benchmark_format=json",
         "--benchmark_repetitions=5", "--benchmark_report_aggregates_only=true"],
        capture_output=True, text=True, check=True).stdout
    res = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3}[b["time_unit"]]
            res[b["run_name"].split("/")[0]] = b["cpu_time"] * scale
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", type=int, default=2)
    ap.add_argument("--modes", type=int, default=2)
    ap.add_argument("--linear", action="store_true", help="the linear model (default: stiffened)")
    ap.add_argument("--bench", type=Path, default=Path("build/dev/bench/flexarm-bench"),
                    help="the flexarm-bench executable (skipped when missing)")
    args = ap.parse_args()
    arm = bench_arm(args.links, args.modes, not args.linear)
    N, n = arm.dof, arm.n_links
    print(f"arm: {n} links x {args.modes} modes, {'linear' if args.linear else 'stiffened'}, N = {N}")

    t0 = time.perf_counter()
    f = fc.dynamics(arm)
    t_build = time.perf_counter() - t0
    x, u = ca.SX.sym("x", 2 * N), ca.SX.sym("u", n)
    jac = ca.Function("flexarm_dynamics_jac", [x, u], [ca.jacobian(f(x, u), ca.vertcat(x, u))])
    tape = flexarm._core._record_tape(arm, "forward_dynamics")
    print(f"tape nodes {len(tape['op'])}; f: {f.n_instructions()} instructions (built in {t_build:.3f} s); "
          f"Jacobian: {jac.n_instructions()} instructions")

    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator("flexarm_casadi_bench.c")
        cg.add(f)
        cg.add(jac)
        src = Path(cg.generate(tmp + "/"))
        size = src.stat().st_size
        cc = (sysconfig.get_config_var("CC") or "gcc").split()[0]
        t0 = time.perf_counter()
        so = Path(tmp) / "gen.so"
        subprocess.run([cc, "-O3", "-shared", "-fPIC", str(src), "-o", str(so), "-lm"], check=True)
        t_cc = time.perf_counter() - t0
        print(f"generated C (f and Jacobian): {size / 1024:.1f} kB, compiled (-O3) in {t_cc:.2f} s")
        harness = Path(tmp) / "harness.c"
        harness.write_text(f'#define NX {2 * N}\n#define NU {n}\n#include "{src}"\n' + HARNESS)
        exe = Path(tmp) / "harness"
        subprocess.run([cc, "-O3", str(harness), "-o", str(exe), "-lm"], check=True)
        lines = subprocess.run([str(exe), "200000"], capture_output=True, text=True, check=True).stdout.split("\n")
        native = {ln.split()[0]: float(ln.split()[1]) for ln in lines if ln.strip()}
        f_c, jac_c = ca.external("flexarm_dynamics", str(so)), ca.external("flexarm_dynamics_jac", str(so))

        rng = np.random.default_rng(0)
        q, qd, tau = 0.1 * rng.standard_normal(N), rng.standard_normal(N), rng.standard_normal(n)
        xv = np.r_[q, qd]
        py = {
            "arm.forward_dynamics": per_call(lambda: arm.forward_dynamics(q, qd, tau), 20000),
            "arm.forward_dynamics_derivatives": per_call(lambda: arm.forward_dynamics_derivatives(q, qd, tau), 5000),
            "f, CasADi VM": per_call(lambda: f(xv, tau), 5000),
            "f, compiled": per_call(lambda: f_c(xv, tau), 5000),
            "Jacobian, CasADi VM": per_call(lambda: jac(xv, tau), 2000),
            "Jacobian, compiled": per_call(lambda: jac_c(xv, tau), 5000),
        }

    print("\nnative time per evaluation (same run)")
    ours = None
    if args.bench.exists():
        ours = flexarm_native(args.bench, args.links, args.modes, not args.linear)
    else:
        print(f"  ({args.bench} not found: build the target flexarm-bench for flexarm's C++ figures)")
    rows = [("f, compiled CasADi C", native["flexarm_dynamics"], "forward_dynamics"),
            ("Jacobian, compiled CasADi C", native["flexarm_dynamics_jac"], "forward_dynamics_derivatives")]
    for label, t, ref in rows:
        if ours and ref in ours:
            print(f"  {label:30s} {t * 1e9:9.0f} ns   flexarm {ref} {ours[ref] * 1e9:7.0f} ns   "
                  f"ratio {t / ours[ref]:.2f}")
        else:
            print(f"  {label:30s} {t * 1e9:9.0f} ns")
    print("\nper call from Python (best of 7)")
    for label, t in py.items():
        print(f"  {label:34s} {t * 1e6:8.2f} us")
    print(f"\n  VM / arm.forward_dynamics {py['f, CasADi VM'] / py['arm.forward_dynamics']:.1f}x; "
          f"compiled Jacobian / arm.forward_dynamics_derivatives "
          f"{py['Jacobian, compiled'] / py['arm.forward_dynamics_derivatives']:.2f}x")
    os.environ.get("CI")  # nothing else to do


if __name__ == "__main__":
    main()

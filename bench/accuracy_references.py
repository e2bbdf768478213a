#!/usr/bin/env python3
"""Converged references for the accuracy tests and benchmarks (docs/theory.md §11.1).

Each reference is DOPRI5 (adaptive Dormand–Prince 5(4), an independent method:
the tolerance mode runs RK4, RK8 or generalized-α) at rtol = 1e-12 (atol 1e-15)
on the 1 ms output grid, every geometric level; its own error is recorded as the difference, per signal, to the same run at rtol ten times looser relative to max(range, floor) — an
upper estimate of the finer run's error (DOPRI5's global error falls about
tenfold per tenfold rtol). A case whose rtol-1e-12 run would be too long (the
12-mode arms) uses converged RK4 halving instead: RK4 at limit/2^k and
limit/2^(k+1), the finer run stored, its error (y_f − y_c)/15.

Written as compressed .npz files (t and the signals of bench/accuracy_cases.py,
the reference's error per signal in `reference_error`, how it was made in
`method`): the short test cases into tests/python/data/accuracy/, the long
benchmark cases into the data folder beside the benchmark scripts (not part of the test command).

Usage: PYTHONPATH=build/dev/python python bench/accuracy_references.py [--cases NAME ...] [--bench]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import accuracy_cases as ac  # noqa: E402

import flexarm  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TEST_DIR = ROOT / "tests" / "python" / "data" / "accuracy"
BENCH_DIR = ROOT / "bench" / "data"

# The short cases of the test suite: (name, t_end); arm B at every geometric level (stiffened,
# the default, linear and exact).
TEST_CASES = [("arm-b-2", 1.5), ("arm-b-6", 1.0), ("deluca-siciliano-1991", 3.0), ("steel-two-link", 0.3),
              ("three-link-aluminium", 1.0), ("arm-b-2-linear", 1.5), ("arm-b-2-exact", 1.5),
              ("arm-b-6-linear", 1.0), ("arm-b-6-exact", 1.0)]
# The benchmark cases (3 s of arm B, 12 modes undamped and damped at every geometric level; the steel
# preset's own 1 s).
BENCH_CASES = [("arm-b-6", 3.0), ("arm-b-12", 3.0), ("arm-b-12-damped", 3.0), ("arm-b-12-linear", 3.0),
               ("arm-b-12-damped-linear", 3.0), ("arm-b-12-exact", 3.0), ("arm-b-12-damped-exact", 3.0),
               ("steel-two-link", 1.0)]


def dopri(arm, torques, t_end, rtol):
    return flexarm.simulate(arm, torques, t_end, ac.OUTPUT_DT, method="dopri5", rtol=rtol, atol=rtol * 1e-3)


def rk4_halving(arm, torques, t_end, divisor):
    limit = flexarm.stable_step(arm, "rk4", torques)
    k = math.ceil(ac.OUTPUT_DT * divisor / limit)
    runs = [flexarm.simulate(arm, torques, t_end, ac.OUTPUT_DT / kk, record_every=kk) for kk in (k, 2 * k)]
    return runs, f"rk4 at output_dt/{k} and output_dt/{2 * k}"


def reference(name: str, t_end: float, method: str, divisor: int = 8):
    arm, torques, t_end = ac.case(name, t_end)
    t0 = time.perf_counter()
    if method == "dopri5":
        coarse, fine = dopri(arm, torques, t_end, 1e-11), dopri(arm, torques, t_end, 1e-12)
        how, factor = "dopri5 rtol 1e-12 (error: difference to rtol 1e-11)", 1.0
    else:
        (coarse, fine), how = rk4_halving(arm, torques, t_end, divisor)
        factor = 1.0 / 15.0
    seconds = time.perf_counter() - t0
    sf, sc = ac.signals(fine), ac.signals(coarse)
    err = {k: factor * v for k, v in ac.relative_errors(sc, sf).items()}
    return fine.t, sf, err, how, seconds


def write(path: Path, t, sig, err, how, seconds, name, t_end):
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, t=t, **{f"signal:{k}": v for k, v in sig.items()},
                        reference_error=np.array(json.dumps(err)), method=np.array(how),
                        case=np.array(json.dumps({"name": name, "t_end": t_end, "seconds": seconds})))


def load(path: Path):
    """(t, signals, reference_error, method) of a stored reference."""
    with np.load(path, allow_pickle=False) as f:
        sig = {k[len("signal:"):]: f[k] for k in f.files if k.startswith("signal:")}
        return f["t"], sig, json.loads(str(f["reference_error"])), str(f["method"])


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", action="store_true", help="the long benchmark cases (the data folder beside the benchmark scripts)")
    p.add_argument("--cases", nargs="*", help="only these case names")
    p.add_argument("--method", choices=["dopri5", "rk4"], default=None,
                   help="reference method (default: dopri5, rk4 halving for 12 modes)")
    p.add_argument("--divisor", type=int, default=8,
                   help="rk4 halving: the coarse run's step is the stable step / this (rounded to the output grid)")
    a = p.parse_args(argv)
    cases = BENCH_CASES if a.bench else TEST_CASES
    for name, t_end in cases:
        if a.cases and name not in a.cases:
            continue
        method = a.method or ("rk4" if "-12" in name else "dopri5")
        t, sig, err, how, seconds = reference(name, t_end, method, a.divisor)
        path = (BENCH_DIR if a.bench else TEST_DIR) / f"{name}-{t_end:g}s.npz"
        write(path, t, sig, err, how, seconds, name, t_end)
        print(f"{path.relative_to(ROOT)}: {how}, {seconds:.1f} s, largest reference error "
              f"{max(err.values()):.2g}", flush=True)


if __name__ == "__main__":
    main()

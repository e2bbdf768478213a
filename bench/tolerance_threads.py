#!/usr/bin/env python3
"""The tolerance mode's first three runs on two threads against one (docs/theory.md §11.1).

For each case of bench/accuracy_cases.py, `simulate(arm, torques, t_end, tolerance=1e-3)` with
threads=1 and with the default (threads=0: two on a machine that has them), alternated in one
process R times; prints the median wall time of each, the median and range of the per-pair ratio
(one thread / default), the CPU times, and whether the two results are the same to the bit.

Usage: PYTHONPATH=build/dev/python python bench/tolerance_threads.py [--repeats R] CASE:T_END ...
  e.g. steel-two-link:0.3 arm-b-6:1 arm-b-12:3
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import accuracy_cases as ac  # noqa: E402

import flexarm  # noqa: E402


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("cases", nargs="+", help="NAME:T_END, e.g. steel-two-link:0.3")
    p.add_argument("--repeats", type=int, default=5, help="runs of each setting, alternated")
    p.add_argument("--tolerance", type=float, default=1e-3)
    a = p.parse_args(argv)
    for spec in a.cases:
        name, _, t = spec.partition(":")
        arm, torques, t_end = ac.case(name, float(t) if t else None)
        wall, cpu, results = {1: [], 0: []}, {1: [], 0: []}, {}
        for _ in range(a.repeats):
            for threads in (1, 0):
                w0, c0 = time.perf_counter(), time.process_time()
                results[threads] = flexarm.simulate(arm, torques, t_end, tolerance=a.tolerance, threads=threads)
                wall[threads].append(time.perf_counter() - w0)
                cpu[threads].append(time.process_time() - c0)
        one, two = results[1], results[0]
        same = (np.array_equal(one.q, two.q) and np.array_equal(one.qd, two.qd)
                and one.error_estimate == two.error_estimate)
        ks = [round(one.metadata["output_dt"] / h) for h in one.metadata["run_steps"]]
        ratios = [w1 / w0 for w1, w0 in zip(wall[1], wall[0])]
        med = statistics.median
        print(f"{name} {t_end:g} s, {one.method}, runs at {ks} steps per output interval: one thread "
              f"{med(wall[1]):.3f} s wall ({med(cpu[1]):.3f} s CPU), default {med(wall[0]):.3f} s wall "
              f"({med(cpu[0]):.3f} s CPU), medians of {a.repeats}; ratio {med(ratios):.2f} "
              f"({min(ratios):.2f}-{max(ratios):.2f}); same result to the bit: {same}", flush=True)


if __name__ == "__main__":
    main()

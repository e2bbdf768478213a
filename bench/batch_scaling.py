#!/usr/bin/env python3
"""Scaling of flexarm.simulate_batch from 1 to 2 threads, in one process.

The batch: `--cases` independent 2 s bang-bang simulations (rk4, dt = 1e-5,
recorded every 100th step) of the two-link, two-mode arm of bench_simulate.cpp
with payloads from 0.05 kg upwards. The same batch runs with threads=1 and
threads=2 alternately, `--repeats` times each (alternating so that a change
in the machine's load hits both alike); the figure is the ratio of the
median wall-clock times. The results of the two runs are checked to be
bit-identical. Also printed: the time of the same cases run one by one with
flexarm.simulate, and the load average before and after (on a shared
machine, other jobs take cores from the pool).

Usage: PYTHONPATH=build/python python3 bench/batch_scaling.py [--cases 8] [--repeats 3] [--t-end 2.0]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import flexarm


def arms(count):
    link = flexarm.Link(0.5, 0.2, 1.0, modes=2)
    hubs = [flexarm.Hub(0.0, 0.1), flexarm.Hub(1.0, 0.1)]
    return [flexarm.Arm([link, link], hubs, flexarm.Payload(0.05 * (k + 1), 0.0005)) for k in range(count)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2.0)
    args = ap.parse_args()

    batch = arms(args.cases)
    torques = [flexarm.BangBang(1.0, 0.5, 1.0), flexarm.BangBang(0.2, 0.5, 1.0)]
    run = dict(t_end=args.t_end, dt=1e-5, record_every=100)
    steps = args.cases * round(args.t_end / 1e-5)
    print(f"{args.cases} cases × {args.t_end:g} s at dt = 1e-5 ({steps:,} RK4 steps); {os.cpu_count()} CPUs; "
          f"load average {os.getloadavg()[0]:.2f} at start")

    flexarm.simulate_batch(batch[:2], torques, 0.01, 1e-5, threads=2)  # warm-up
    times = {1: [], 2: []}
    results = {}
    for _ in range(args.repeats):
        for threads in (1, 2):
            t0 = time.perf_counter()
            results[threads] = flexarm.simulate_batch(batch, torques, threads=threads, **run)
            times[threads].append(time.perf_counter() - t0)
    for a, b in zip(results[1], results[2]):
        assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd), "results depend on the thread count"
    t0 = time.perf_counter()
    for arm in batch:
        flexarm.simulate(arm, torques, **run)
    t_serial = time.perf_counter() - t0

    med = {k: float(np.median(v)) for k, v in times.items()}
    for threads in (1, 2):
        v = times[threads]
        print(f"threads={threads}: median {med[threads]:.3f} s (min {min(v):.3f}, max {max(v):.3f}, "
              f"{args.repeats} runs)  {steps / med[threads]:,.0f} steps/s")
    print(f"one by one with flexarm.simulate: {t_serial:.3f} s (one run)")
    ratio = med[1] / med[2]
    print(f"scaling 1 -> 2 threads: {ratio:.2f}x (goal >= 1.8x on 2 free cores); results bit-identical")
    print(f"load average {os.getloadavg()[0]:.2f} at end")
    return 0


if __name__ == "__main__":
    sys.exit(main())

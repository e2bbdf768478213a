#!/usr/bin/env python3
"""Scaling of flexarm.simulate_batch from 1 to 2 threads, in one process.

The batch: `--cases` independent 2 s bang-bang simulations (rk4, dt = 1e-5,
recorded every 100th step) of the two-link, two-mode arm of bench_simulate.cpp
with payloads from 0.05 kg upwards. The same batch runs with threads=1 and
threads=2 alternately, `--repeats` times each (alternating so that a change
in the machine's load hits both alike); the figure is the ratio of the
median wall-clock times. The results of the two runs are checked to be
bit-identical. Also printed: the CPU time of the process over each run
(CPU / wall = the cores the pool actually got: on a shared machine other
jobs take cores from it, which caps the scaling whatever the code does), the
time of the same cases run one by one with flexarm.simulate, the load
average before and after, and a control: the throughput of two independent
processes against one, which bounds what any thread pool can show here.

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


def _spin(n):
    s = 0
    for i in range(n):
        s += i
    return s


def machine_parallelism(n=10_000_000):
    """Control: throughput of 2 independent processes running a pure-Python loop,
    relative to 1 — what the machine allows right now, whatever flexarm does."""
    import multiprocessing as mp

    with mp.Pool(2) as pool:
        pool.map(_spin, [1000, 1000])  # start-up
        t0 = time.perf_counter()
        pool.map(_spin, [n])
        t1 = time.perf_counter() - t0
        t0 = time.perf_counter()
        pool.map(_spin, [n, n], chunksize=1)
        t2 = time.perf_counter() - t0
    return 2.0 * t1 / t2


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
    times, cpu = {1: [], 2: []}, {1: [], 2: []}
    results = {}
    for _ in range(args.repeats):
        for threads in (1, 2):
            t0, c0 = time.perf_counter(), time.process_time()
            results[threads] = flexarm.simulate_batch(batch, torques, threads=threads, **run)
            times[threads].append(time.perf_counter() - t0)
            cpu[threads].append(time.process_time() - c0)
    for a, b in zip(results[1], results[2]):
        assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd), "results depend on the thread count"
    t0, c0 = time.perf_counter(), time.process_time()
    for arm in batch:
        flexarm.simulate(arm, torques, **run)
    t_serial, c_serial = time.perf_counter() - t0, time.process_time() - c0

    med = {k: float(np.median(v)) for k, v in times.items()}
    for threads in (1, 2):
        v = times[threads]
        c = float(np.median(cpu[threads]))
        print(f"threads={threads}: median {med[threads]:.3f} s wall (min {min(v):.3f}, max {max(v):.3f}, "
              f"{args.repeats} runs)  {steps / med[threads]:,.0f} steps/s; CPU {c:.3f} s = "
              f"{c / med[threads]:.2f} cores busy on average, {steps / c:,.0f} steps per CPU second")
    print(f"one by one with flexarm.simulate: {t_serial:.3f} s wall, {c_serial:.3f} s CPU (one run)")
    ratio = med[1] / med[2]
    control = machine_parallelism()
    print(f"scaling 1 -> 2 threads: {ratio:.2f}x (goal >= 1.8x on 2 free cores); results bit-identical")
    print(f"control, 2 independent processes vs 1 on this machine now: {control:.2f}x "
          f"(a value well below 2 means other jobs hold the cores)")
    print(f"load average {os.getloadavg()[0]:.2f} at end")
    return 0


if __name__ == "__main__":
    sys.exit(main())

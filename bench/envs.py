"""Steps per second of the learning environments (flexarm.envs).

The De Luca & Siciliano preset (2 links × 2 modes), RestToRest, 10 ms control
step, RK4 substeps chosen from the arm's stable step, random actions drawn
before timing. Measured in one run, one after the other:

- one environment from ``gymnasium.make`` (with Gymnasium's wrappers), and the
  raw class (``env.unwrapped``);
- a plain Python loop over 64 single environments (the baseline);
- the vector environment (``gymnasium.make_vec``, vector entry point) with
  64 and 256 copies on 1 thread and on every hardware thread.

Goals (issue): >= 20,000 steps/s for one environment, >= 200,000 copy-steps/s
vectorised. Times are the best of ``--repeats`` repetitions (least disturbed
by other load); the load average is printed with the figures. Each rate is
given per wall-clock second (the figure asked for) and per CPU second of the
process (all its threads), which a busy machine disturbs much less.

    PYTHONPATH=build/dev/python python bench/envs.py [--steps 2000] [--repeats 3] [--json out.json]

Against another build of flexarm (e.g. the previous commit's, built in its own directory), in the
same run: ``--compare OTHER/python --rounds 3`` runs this script's cases alternately under this
build and the other one (a child process each, the other build first), and prints each case's
median rates (per wall and per CPU second) and the ratios this / other. ``--only SUBSTRING`` keeps the cases whose name contains
it (e.g. ``--only "256 copies, 1 thread"`` under callgrind, for instruction counts).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import gymnasium as gym
import numpy as np

import flexarm.envs  # noqa: F401  (registers the environments)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from alternate import alternate  # noqa: E402

ENV_ID = "flexarm/RestToRest-v0"
MODEL = "deluca-siciliano-1991"


def best(fn, repeats: int) -> tuple[float, float]:
    """(wall, CPU) seconds of the fastest of `repeats` runs (CPU: all threads of the process)."""
    fn()  # warm-up
    runs = []
    for _ in range(repeats):
        c0 = time.process_time()
        wall = fn()
        runs.append((wall, time.process_time() - c0))
    return min(runs)


def time_single(env, actions) -> float:
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return time.perf_counter() - t0


def time_loop(envs, actions) -> float:
    for k, e in enumerate(envs):
        e.reset(seed=k)
    t0 = time.perf_counter()
    for a in actions:
        for k, e in enumerate(envs):
            _, _, term, trunc, _ = e.step(a[k])
            if term or trunc:
                e.reset()
    return time.perf_counter() - t0


def time_vector(venv, actions) -> float:
    venv.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        venv.step(a)
    return time.perf_counter() - t0


def compare(args) -> None:
    """Alternate child runs under the other build and this one; median rates and their ratios."""
    child = ["--steps", str(args.steps), "--repeats", str(args.repeats)] + (["--only", args.only] if args.only else [])
    runs, loads = alternate(__file__, child, args.compare, args.rounds)
    rates: dict[str, dict[str, list[tuple[float, float]]]] = {"other": {}, "this": {}}
    for label, datas in runs.items():
        for data in datas:
            for name, (wall, cpu) in data["results"].items():
                rates[label].setdefault(name, []).append((wall, cpu))
    print(f"medians of {args.rounds} alternating rounds (load average {min(loads):.2f} to {max(loads):.2f}, "
          f"{os.cpu_count()} CPUs); other = {args.compare}")
    print(f"{'case':58s} {'other/s':>10s} {'this/s':>10s} {'ratio':>6s}  {'per CPU s:':>10s} {'other':>9s} "
          f"{'this':>9s} {'ratio':>6s}")
    for name in rates["this"]:
        line = f"{name:58s}"
        for i in (0, 1):
            a = statistics.median(x[i] for x in rates["other"].get(name, [(float("nan"),) * 2]))
            b = statistics.median(x[i] for x in rates["this"][name])
            line += (f" {a:10,.0f} {b:10,.0f} {b / a:6.2f}" if i == 0 else f"  {'':10s} {a:9,.0f} {b:9,.0f} {b / a:6.2f}")
        print(line)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=2000, help="steps per timed run (single env)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", help="write the figures to this file")
    p.add_argument("--compare", metavar="PYTHONPATH", help="the other build's python directory (see above)")
    p.add_argument("--rounds", type=int, default=3, help="alternating rounds of --compare")
    p.add_argument("--only", help="only the cases whose name contains this")
    args = p.parse_args()
    if args.compare:
        compare(args)
        return
    keep = (lambda name: args.only in name) if args.only else (lambda name: True)
    rng = np.random.default_rng(0)
    results: dict[str, tuple[float, float]] = {}  # case -> (steps per wall second, per CPU second)

    def rate(count: int, times: tuple[float, float]) -> tuple[float, float]:
        return count / times[0], count / times[1]

    env = gym.make(ENV_ID, model=MODEL)
    lim = env.action_space.high
    env.reset(seed=0)
    m = env.unwrapped.engine.core.substeps(0)
    substep = env.unwrapped.substep
    single_actions = [rng.uniform(-lim, lim).astype(np.float32) for _ in range(args.steps)]
    for name, e in (("single (gymnasium.make)", env), ("single (unwrapped)", env.unwrapped)):
        if keep(name):
            results[name] = rate(args.steps, best(lambda: time_single(e, single_actions), args.repeats))

    C = 64
    name = f"Python loop over {C} single envs"
    if keep(name):
        loop_steps = max(20, args.steps // C)
        envs = [gym.make(ENV_ID, model=MODEL) for _ in range(C)]
        loop_actions = [rng.uniform(-lim, lim, size=(C, len(lim))).astype(np.float32) for _ in range(loop_steps)]
        results[name] = rate(C * loop_steps, best(lambda: time_loop(envs, loop_actions), args.repeats))

    # the last case: the cheaper substep choice (2 substeps of 5 ms instead of 3; docs/environments.md)
    for C, threads, extra in ((64, 1, {}), (64, 0, {}), (256, 1, {}), (256, 0, {}), (256, 0, {"substep_safety": 0.5})):
        label = "1 thread" if threads == 1 else f"{os.cpu_count()} threads"
        name = f"vector env, {C} copies, {label}" + "".join(f", {k}={v}" for k, v in extra.items())
        if not keep(name):
            continue
        vsteps = max(20, (20 * args.steps) // C)
        actions = [rng.uniform(-lim, lim, size=(C, len(lim))).astype(np.float32) for _ in range(vsteps)]
        venv = gym.make_vec(ENV_ID, num_envs=C, vectorization_mode="vector_entry_point", model=MODEL,
                            threads=threads, **extra)
        results[name] = rate(C * vsteps, best(lambda: time_vector(venv, actions), args.repeats))

    load = os.getloadavg()
    print(f"{ENV_ID}, model {MODEL}, control step 10 ms, RK4 {m} substeps of {substep * 1e3:.3f} ms; "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, {os.cpu_count()} CPUs")
    base = results.get("Python loop over 64 single envs", (float("nan"),))[0]
    print(f"{'case':62s} {'(copy-)steps/s':>15s} {'vs loop':>8s} {'per CPU s':>12s}")
    for name, (wall, cpu) in results.items():
        print(f"{name:62s} {wall:15,.0f} {wall / base:8.2f} {cpu:12,.0f}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"results": results, "substeps": m, "substep": substep, "load": [load[0]]}, f, indent=2)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Paired timing of two flexarm-bench executables (a build of an earlier commit against this one).

Both run the same Google Benchmark cases alternately, `--rounds` times each, with repetitions and
random interleaving inside every run; the table gives, per case, the median CPU time [ns] of each
round, after/before per round, and the ratio of the medians over the rounds. On a shared
machine only the ratios mean something: both sides of a round run back to back under the same load.
Either executable may be `flexarm-bench` or a smaller one built from bench_dynamics.cpp alone.

Usage: python3 bench/paired.py BEFORE AFTER [--filter '^forward_dynamics/'] [--rounds 2]
       [--repetitions 7] [--min-time 0.2] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys


def run(exe: str, pattern: str, repetitions: int, min_time: float) -> dict[str, float]:
    """case name → median CPU time [ns] of one run of `exe`."""
    out = subprocess.run([exe, f"--benchmark_filter={pattern}", f"--benchmark_repetitions={repetitions}",
                          f"--benchmark_min_time={min_time}", "--benchmark_enable_random_interleaving=true",
                          "--benchmark_format=json"], check=True, capture_output=True, text=True).stdout
    times: dict[str, list[float]] = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") == "iteration":
            scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}[b.get("time_unit", "ns")]
            times.setdefault(b["run_name"], []).append(b["cpu_time"] * scale)
    return {name: statistics.median(v) for name, v in times.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--filter", default="^forward_dynamics/")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--repetitions", type=int, default=7)
    ap.add_argument("--min-time", type=float, default=0.2)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    rounds = []
    for _ in range(args.rounds):
        before = run(args.before, args.filter, args.repetitions, args.min_time)
        after = run(args.after, args.filter, args.repetitions, args.min_time)
        rounds.append((before, after))
    print("| case | before [ns] | after [ns] | after / before | medians: after / before |\n|---|---|---|---|---|")
    ratios = []
    for name in rounds[0][0]:
        b = [r[0][name] for r in rounds]
        a = [r[1][name] for r in rounds]
        q = [x / y for x, y in zip(a, b)]
        ratios += q
        print(f"| {name} | {', '.join(f'{x:.0f}' for x in b)} | {', '.join(f'{x:.0f}' for x in a)} | "
              f"{', '.join(f'{x:.2f}' for x in q)} | {statistics.median(a) / statistics.median(b):.3f} |")
    print(f"\nratios: median {statistics.median(ratios):.3f}, largest {max(ratios):.3f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rounds": rounds, "filter": args.filter}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

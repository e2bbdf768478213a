"""Python simulate() call against the same simulation timed in C++.

The case of bench/bench_simulate.cpp: the De Luca & Siciliano two-link,
two-mode arm, bang-bang on both joints, 2 s at dt = 1e-5 with RK4
(200,000 steps). The C++ time comes from the Google Benchmark executable
(flexarm-bench) run from this script, so both are measured on the same
machine at the same time. Target (issue 4): the Python call within 10% of C++.

    PYTHONPATH=build-sim/python python3 bench/simulate_python.py [path/to/flexarm-bench]

Times are the best of several repetitions (least disturbed by other load);
CPU times are also shown since they are less sensitive to a busy machine.
"""

from __future__ import annotations

import glob
import json
import subprocess
import sys
import time
from pathlib import Path

import flexarm as fa

REPEATS = 5
CASES = {1: "rk4_record_every_step", 100: "rk4_record_every_100"}


def two_link_arm():
    link = fa.Link(0.5, 0.2, 1.0, modes=2)
    return fa.Arm([link, link], [fa.Hub(0.0, 0.1), fa.Hub(1.0, 0.1)], fa.Payload(0.1, 0.0005))


def python_times(record_every: int) -> tuple[float, float, int]:
    arm = two_link_arm()
    torques = [fa.BangBang(1.0, 0.5, 1.0), fa.BangBang(0.2, 0.5, 1.0)]
    fa.simulate(arm, torques, 0.1, 1e-5)  # warm-up
    wall, cpu = [], []
    for _ in range(REPEATS):
        w0, c0 = time.perf_counter(), time.process_time()
        tr = fa.simulate(arm, torques, 2.0, 1e-5, record_every=record_every)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu), tr.metadata["steps"]


def cpp_times(executable: str) -> dict[str, tuple[float, float]]:
    out = subprocess.run(
        [executable, "--benchmark_filter=simulate_bang_bang/rk4", "--benchmark_format=json",
         f"--benchmark_repetitions={REPEATS}"],
        check=True, capture_output=True, text=True).stdout
    runs: dict[str, list[tuple[float, float]]] = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        scale = {"ms": 1e-3, "us": 1e-6, "ns": 1e-9, "s": 1.0}[b["time_unit"]]
        name = b["run_name"].split("/")[-1]
        runs.setdefault(name, []).append((b["real_time"] * scale, b["cpu_time"] * scale))
    return {name: (min(r[0] for r in v), min(r[1] for r in v)) for name, v in runs.items()}


def find_executable() -> str:
    if len(sys.argv) > 1:
        return sys.argv[1]
    root = Path(__file__).resolve().parent.parent
    found = sorted(glob.glob(str(root / "build*" / "bench" / "flexarm-bench")))
    if not found:
        sys.exit("flexarm-bench not found: build with -DFLEXARM_BUILD_BENCH=ON or pass its path")
    return found[0]


def main() -> None:
    exe = find_executable()
    cpp = cpp_times(exe)
    print(f"C++: {exe}")
    print(f"{'record_every':>12} {'C++ wall':>9} {'Py wall':>9} {'ratio':>6} {'C++ cpu':>9} {'Py cpu':>9} "
          f"{'ratio':>6} {'C++ steps/s':>12} {'Py steps/s':>11}")
    for record_every, name in CASES.items():
        py_wall, py_cpu, steps = python_times(record_every)
        c_wall, c_cpu = cpp[name]
        print(f"{record_every:>12} {c_wall:9.4f} {py_wall:9.4f} {py_wall / c_wall:6.3f} {c_cpu:9.4f} {py_cpu:9.4f} "
              f"{py_cpu / c_cpu:6.3f} {steps / c_cpu:12.0f} {steps / py_cpu:11.0f}")


if __name__ == "__main__":
    main()

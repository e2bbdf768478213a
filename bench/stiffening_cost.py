"""Cost of geometric stiffening (docs/theory.md §8.9): forward dynamics of the 2-link arm of
bench_arms.hpp at 2, 6 and 12 modes per link, stiffened against linear, as instruction counts
under valgrind's callgrind (load-independent) and optionally as CPU times, for this build's
library and optionally a second one (--baseline-lib, e.g. main's) in the same run.

Uses the driver of geometry_instructions.py (geometry_instructions.cpp: the same arm, bent
state and loop); the count per call is the difference of two runs with different iteration
counts. --time also runs each driver natively and reports the best of --repeats CPU times
per call (the loops of the two levels alternate, so both see the same machine).

    python bench/stiffening_cost.py [--build build/dev] [--baseline-lib main/build/libflexarm.a] \
        [--modes 2 6 12] [--time [--time-calls 40000]] [--json bench/data/stiffening_cost.json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import re
import resource
import subprocess
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from geometry_instructions import ROOT, count  # noqa: E402


def compile_driver(build: pathlib.Path, lib: pathlib.Path, include: pathlib.Path, out: pathlib.Path) -> None:
    """geometry_instructions.cpp against `lib`, with the public headers `include` of that library's source."""
    eigen = re.search(r"-isystem (\S*eigen3)", (build / "build.ninja").read_text())
    if eigen is None:
        raise SystemExit(f"no Eigen include directory in {build}/build.ninja; pass --build of a configured build")
    subprocess.run(["c++", "-O3", "-DNDEBUG", "-std=c++17", f"-I{include}", "-isystem", eigen.group(1),
                    str(ROOT / "bench/geometry_instructions.cpp"), str(lib), "-lbenchmark", "-o", str(out)], check=True)


def cpu_time_per_call(driver: pathlib.Path, modes: int, level: int, iterations: tuple[int, int]) -> float:
    """CPU seconds per forward dynamics: the difference of two native runs (children's CPU time)."""
    def run(n: int) -> float:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([str(driver), "fd", str(modes), str(level), str(n)], capture_output=True, check=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        return (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    n1, n2 = iterations
    return (run(n2) - run(n1)) / (n2 - n1)


def measure(driver: pathlib.Path, modes: list[int], args, tmp: pathlib.Path) -> list[dict]:
    n1, n2 = args.iterations
    rows = []
    for m in modes:
        per = [(count(driver, "fd", m, g, n2, tmp) - count(driver, "fd", m, g, n1, tmp)) / (n2 - n1) for g in (0, 1)]
        row = {"modes": m, "linear": per[0], "stiffened": per[1], "ratio": per[1] / per[0]}
        if args.time:
            reps = (args.time_calls if args.time_calls else 200000 // (m * m) * 4) // 4
            best = [min(cpu_time_per_call(driver, m, g, (reps, 5 * reps)) for _ in range(args.repeats)) for g in (0, 1)]
            row.update({"linear_s": best[0], "stiffened_s": best[1], "time_ratio": best[1] / best[0]})
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=str(ROOT / "build/dev"), help="a configured, built dev build")
    ap.add_argument("--baseline-lib", default=None, help="a second libflexarm.a to measure in the same run")
    ap.add_argument("--baseline-source", default=None,
                    help="the source tree of --baseline-lib (its cpp/include; default: two levels above the library)")
    ap.add_argument("--modes", type=int, nargs="+", default=[2, 6, 12])
    ap.add_argument("--iterations", type=int, nargs=2, default=[20, 120])
    ap.add_argument("--time", action="store_true", help="also CPU times of native runs")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--time-calls", type=int, default=None,
                    help="calls timed per repeat with --time (default 800000 / modes²; more: less noise)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    build = pathlib.Path(args.build)
    libs = {"this build": (build / "libflexarm.a", ROOT / "cpp/include")}
    if args.baseline_lib:
        lib = pathlib.Path(args.baseline_lib).resolve()
        source = pathlib.Path(args.baseline_source) if args.baseline_source else lib.parent.parent
        libs["baseline"] = (lib, source / "cpp/include")
    result = {"unit": "instructions per forward dynamics (CPU seconds with --time)", "libraries": {}}
    with tempfile.TemporaryDirectory() as d:
        tmp = pathlib.Path(d)
        for name, (lib, include) in libs.items():
            driver = tmp / f"driver_{len(result['libraries'])}"
            compile_driver(build, lib, include, driver)
            result["libraries"][name] = {"lib": str(lib), "rows": measure(driver, args.modes, args, tmp)}
    head = "| modes per link | " + " | ".join(f"{n}: linear | {n}: stiffened | {n}: ratio" for n in libs) + " |"
    print(head)
    print("|---" * (1 + 3 * len(libs)) + "|")
    for k, m in enumerate(args.modes):
        cells = []
        for name in libs:
            r = result["libraries"][name]["rows"][k]
            cells += [f"{r['linear']:,.0f}", f"{r['stiffened']:,.0f}", f"**{r['ratio']:.2f}**"]
        print(f"| 2 x {m} | " + " | ".join(cells) + " |")
    if args.time:
        print("\nCPU time per call (best of repeats):")
        for k, m in enumerate(args.modes):
            cells = []
            for name in libs:
                r = result["libraries"][name]["rows"][k]
                cells.append(f"{name}: {r['linear_s'] * 1e6:.2f} us / {r['stiffened_s'] * 1e6:.2f} us "
                             f"= {r['time_ratio']:.2f}")
            print(f"2 x {m}: " + "; ".join(cells))
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

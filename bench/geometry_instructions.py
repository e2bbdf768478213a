"""Instruction counts of the three geometric levels (docs/theory.md §19): forward
dynamics and one RK4 step of the 2-link arm of bench_arms.hpp at 2, 5 and 12 modes
per link, linear / stiffened / exact, counted by valgrind's callgrind (the count
does not depend on the machine's load, unlike a timing).

Compiles geometry_instructions.cpp against a build's libflexarm.a with that
build's flags, runs every case at two iteration counts under callgrind and
reports the difference per iteration, with the ratios exact/stiffened and
exact/linear.

    python bench/geometry_instructions.py [--build build/dev] [--modes 2 5 12] \
        [--lib other/libflexarm.a] [--iterations 20 120] [--json bench/data/geometry_instructions.json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import re
import subprocess
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
LEVELS = ("linear", "stiffened", "exact")


def compile_driver(build: pathlib.Path, lib: pathlib.Path, out: pathlib.Path) -> None:
    eigen = re.search(r"-isystem (\S*eigen3)", (build / "build.ninja").read_text())
    if eigen is None:
        raise SystemExit(f"no Eigen include directory in {build}/build.ninja; pass --build of a configured build")
    subprocess.run(["c++", "-O3", "-DNDEBUG", "-std=c++17", f"-I{ROOT / 'cpp/include'}", "-isystem", eigen.group(1),
                    str(ROOT / "bench/geometry_instructions.cpp"), str(lib), "-lbenchmark",
                    "-o", str(out)], check=True)


def count(driver: pathlib.Path, kind: str, modes: int, level: int, iterations: int, tmp: pathlib.Path) -> int:
    out = tmp / f"cg.{kind}.{modes}.{level}.{iterations}"
    r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(driver), kind,
                        str(modes), str(level), str(iterations)], capture_output=True, text=True, check=True)
    m = re.search(r"Collected : (\d+)", r.stderr)
    if m is None:
        raise RuntimeError(r.stderr[-2000:])
    return int(m.group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=str(ROOT / "build/dev"), help="a configured, built dev build")
    ap.add_argument("--lib", default=None, help="libflexarm.a to link (default: the build's)")
    ap.add_argument("--modes", type=int, nargs="+", default=[2, 5, 12])
    ap.add_argument("--iterations", type=int, nargs=2, default=[20, 120])
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    n1, n2 = args.iterations
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = pathlib.Path(d)
        driver = tmp / "geometry_instructions"
        build = pathlib.Path(args.build)
        compile_driver(build, pathlib.Path(args.lib) if args.lib else build / "libflexarm.a", driver)
        print("| case | linear | stiffened | exact | exact / stiffened | exact / linear |")
        print("|---|---|---|---|---|---|")
        for kind, label in (("fd", "forward dynamics"), ("rk4", "RK4 step")):
            for m in args.modes:
                per = [(count(driver, kind, m, g, n2, tmp) - count(driver, kind, m, g, n1, tmp)) / (n2 - n1)
                       for g in range(3)]
                rows.append({"case": kind, "modes": m, **dict(zip(LEVELS, per))})
                print(f"| {label}, {m} modes | {per[0]:,.0f} | {per[1]:,.0f} | {per[2]:,.0f} | "
                      f"{per[2] / per[1]:.3f} | {per[2] / per[0]:.2f} |", flush=True)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({"unit": "instructions per call", "rows": rows}, indent=1))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""generalized-α's Newton stop (docs/theory.md §10): accuracy and cost, against baseline builds.

Two measurements, each in a fresh process per build, the builds alternating and repeated:

1. convergence of fixed-step generalized-α on a stiff, heavy arm (the steel links of
   docs/theory.md §10, 5 % modal damping, gravity, smooth torques, 0.5 s) against DOPRI5 at
   rtol 1e-12: the hub-angle error and the Newton iterations per step at dt = 500 … 31 µs
   (the increment test against ‖q‖∞ made the error rise as the step fell);
2. the tolerance mode's default for damped arms (generalized-α, ρ∞ = 1) on arm B with 12
   modes and 2 % damping over 3 s at every geometric level: wall time (best of --repeats),
   the error against the stored reference (bench/data), the estimate and the Newton iterations.

A baseline is another build's extension module (``_core*.so``), e.g. of the commit before a
change (``git worktree add /tmp/old <commit>`` and build it, or keep the .so of an earlier build):
it runs with this tree's Python package. Usage::

    python bench/newton_stop.py [--baseline OLD_CORE.so ...] [--repeats 3] [--rounds 2]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = ["arm-b-12-damped", "arm-b-12-damped-linear", "arm-b-12-damped-exact"]


def measure(repeats: int) -> dict:
    """Both measurements with the flexarm this process imports."""
    import time

    import numpy as np

    import flexarm

    sys.path.insert(0, str(ROOT / "bench"))
    import accuracy_cases as ac
    import accuracy_references as refs

    out: dict = {"flexarm": flexarm.__file__, "core": flexarm._core.__file__, "convergence": [], "cases": {}}
    link = lambda length: flexarm.Link.rectangular(length, 0.04, 0.02, 200e9, 7800.0, modes=2,  # noqa: E731
                                                   damping_ratio=0.05)
    arm = flexarm.Arm([link(0.3), link(0.4)], [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.5, 0.005)],
                      flexarm.Payload(1.0, 0.0), (0.0, -9.81))
    torques = [flexarm.Sine(30.0, 1.0, -np.pi / 2, 30.0), flexarm.Sine(10.0, 1.5, -np.pi / 2, 10.0)]
    ref = flexarm.simulate(arm, torques, 0.5, 1e-3, method="dopri5", rtol=1e-12, atol=1e-15)
    for dt in (5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5):
        tr = flexarm.simulate(arm, torques, 0.5, dt, method="generalized_alpha", record_every=round(1e-3 / dt))
        out["convergence"].append({"dt": dt, "hub_angle_error": float(np.abs(tr.hub_angles - ref.hub_angles).max()),
                                   "iterations_per_step": tr.metadata["newton_iterations"] / round(0.5 / dt)})
    for name in CASES:
        case_arm, case_torques, t_end = ac.case(name, 3.0)
        _, reference, _, _ = refs.load(ROOT / "bench" / "data" / f"{name}-3s.npz")
        seconds = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            tr = flexarm.simulate(case_arm, case_torques, t_end)
            seconds.append(time.perf_counter() - t0)
        err = ac.relative_errors(ac.signals(tr), reference)
        out["cases"][name] = {"method": tr.method, "seconds": min(seconds), "error": max(err.values()),
                              "estimate": tr.max_error_estimate, "newton_iterations": tr.metadata["newton_iterations"],
                              "run_steps": tr.metadata["run_steps"]}
    return out


def run_build(core: str | None, repeats: int) -> dict:
    """measure() in a child process; with `core`, this tree's package next to that extension module."""
    code = ("import json, sys; sys.path.insert(0, {bench!r}); import newton_stop; "
            "print(json.dumps(newton_stop.measure({repeats})))")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    tmp = None
    prelude = ""
    if core is not None:
        tmp = tempfile.mkdtemp()
        shutil.copytree(ROOT / "python" / "flexarm", Path(tmp) / "flexarm", ignore=shutil.ignore_patterns("*.so"))
        shutil.copy(core, Path(tmp) / "flexarm" / ("_core" + sysconfig.get_config_var("EXT_SUFFIX")))
        # ahead of an editable install's import hook, which would otherwise supply this tree's build
        prelude = (f"import sys; sys.meta_path = [f for f in sys.meta_path if 'editable' not in "
                   f"type(f).__module__.lower()]; sys.path.insert(0, {tmp!r}); ")
    try:
        out = subprocess.run([sys.executable, "-c", prelude + code.format(bench=str(ROOT / "bench"), repeats=repeats)],
                             capture_output=True, text=True, env=env, check=True)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--baseline", nargs="*", default=[], help="extension modules (_core*.so) of baseline builds")
    a.add_argument("--repeats", type=int, default=3, help="timed calls per case (the best is kept)")
    a.add_argument("--rounds", type=int, default=2, help="times each build is measured, alternating")
    args = a.parse_args(argv)
    builds = [None] + list(args.baseline)
    results: dict = {b: [] for b in builds}
    for _ in range(args.rounds):
        for b in builds:
            results[b].append(run_build(b, args.repeats))
    for b in builds:
        label = "this tree" if b is None else b
        first = results[b][0]
        print(f"== {label}: {first['core']}")
        for row in first["convergence"]:
            print(f"   GA dt = {row['dt']:.4g} s: hub-angle error {row['hub_angle_error']:.3g} rad, "
                  f"{row['iterations_per_step']:.2f} Newton iterations per step")
        for name in CASES:
            best = min(r["cases"][name]["seconds"] for r in results[b])
            c = first["cases"][name]
            ratio = ""
            if b is not None:
                ours = min(r["cases"][name]["seconds"] for r in results[None])
                ratio = f", this tree / it = {ours / best:.2f}"
            print(f"   {name}: {c['method']} {best:.3f} s, error {c['error']:.3g}, estimate {c['estimate']:.3g}, "
                  f"Newton iterations {c['newton_iterations']}{ratio}")


if __name__ == "__main__":
    main()

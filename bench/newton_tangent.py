#!/usr/bin/env python3
"""generalized_alpha's Newton matrix: the exact tangent against the modified one (docs/theory.md §10),
and the accuracy of generalized-α against DOPRI5 for the accuracy mode.

1. Cost per step (same process, one after the other): the De Luca preset (2 links × 2 modes,
   stiffened, its own torques and t_end, dt = 1 ms) and arm B with 6 modes (bench/accuracy_cases.py,
   3 s, dt = 1 ms), ρ∞ = 0.8, with the matrix kept over steps (the default) and rebuilt every
   step (which isolates the matrix's cost): wall time per step, Newton iterations per step,
   matrices built; tangent="exact" against tangent="modified".
2. Accuracy: arm B with 6 and 12 modes (stiffened, 3 s): a DOPRI5 reference at rtol 1e-10
   (atol 1e-12), then generalized-α ρ∞ = 1 at dt = 1, 0.5, 0.25 ms (both matrices) and RK4 at
   its stable step (flexarm.stable_step); error = max over hub angles and tip deflections of
   max |s − r| / range(r) at the 1 ms output times; wall times of one run each.

Usage: PYTHONPATH=build/dev/python python3 bench/newton_tangent.py [--modes 6 12] [--repeats 3]
       [--references refs.npz]  (reuse / store the references there)
       [--rk4-reference-above 6 --rk4-fraction 8]  (RK4 references for the larger arms)
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import flexarm
from flexarm import _core

sys.path.insert(0, str(Path(__file__).resolve().parent))
import accuracy_cases as ac  # noqa: E402

T_END = 3.0
OUTPUT = 1e-3


def raw_run(arm, torques, t_end, dt, rho_inf, tangent, update="when_slow", every=1):
    t0 = time.perf_counter()
    raw = _core.simulate(arm, torques, t_end, dt, method="generalized_alpha", record_every=every, rho_inf=rho_inf,
                         jacobian_update=update, tangent=tangent)
    return raw, time.perf_counter() - t0


def cost_table(repeats: int) -> None:
    deluca = flexarm.load_model("deluca-siciliano-1991")
    cases = [("De Luca 2×2", deluca.arm, deluca.make_torques(), float(deluca.simulation["t_end"])),
             ("arm B, 6 modes", ac.arm_b(6), ac.arm_b_torques(), T_END)]
    print("| arm | N | matrix policy | tangent | wall per step [µs] | iterations / step | matrices built | "
          "exact / modified |")
    print("|---|---|---|---|---|---|---|---|")
    for name, arm, torques, t_end in cases:
        for update in ("when_slow", "every_step"):
            per = {}
            for tangent in ("modified", "exact"):
                walls = []
                for _ in range(repeats):
                    raw, w = raw_run(arm, torques, t_end, 1e-3, 0.8, tangent, update)
                    walls.append(w)
                per[tangent] = (statistics.median(walls) / raw["steps"] * 1e6, raw["newton_iterations"] / raw["steps"],
                                raw["factorizations"])
            for tangent in ("modified", "exact"):
                us, its, fac = per[tangent]
                ratio = f"{per['exact'][0] / per['modified'][0]:.2f}" if tangent == "exact" else ""
                print(f"| {name} | {arm.dof} | {update} | {tangent} | {us:.1f} | {its:.2f} | {fac} | {ratio} |",
                      flush=True)


def hub_tip_error(q, tip, ref) -> float:
    e = 0.0
    for i in range(2):
        e = max(e, np.max(np.abs(q[:, i] - ref["q"][:, i])) / np.ptp(ref["q"][:, i]))
        e = max(e, np.max(np.abs(tip[:, i] - ref["tip"][:, i])) / np.ptp(ref["tip"][:, i]))
    return float(e)


def reference(modes: int, store: Path | None, rk4_fraction: int = 0):
    key = f"m{modes}" + (f"_rk4_{rk4_fraction}" if rk4_fraction else "")
    if store is not None and store.exists():
        with np.load(store) as f:
            if key + "_q" in f.files:
                return {"q": f[key + "_q"], "tip": f[key + "_tip"], "wall": float(f[key + "_wall"]), "cached": True}
    t0 = time.perf_counter()
    arm, torques = ac.arm_b(modes), ac.arm_b_torques()
    if rk4_fraction:  # RK4 at stable_step / rk4_fraction on a grid landing on the outputs
        k = int(np.ceil(OUTPUT * rk4_fraction / float(flexarm.stable_step(arm, "rk4", torques))))
        tr = flexarm.simulate(arm, torques, T_END, OUTPUT / k, method="rk4", record_every=k)
    else:
        tr = flexarm.simulate(arm, torques, T_END, OUTPUT, method="dopri5", rtol=1e-10, atol=1e-12)
    ref = {"q": tr.q, "tip": tr.tip_deflections, "wall": time.perf_counter() - t0, "cached": False}
    if store is not None:
        old = dict(np.load(store)) if store.exists() else {}
        old.update({key + "_q": ref["q"], key + "_tip": ref["tip"], key + "_wall": ref["wall"]})
        np.savez(store, **old)
    return ref


def accuracy_table(modes_list, store: Path | None, rk4_above: int, rk4_fraction: int, dopri_up_to: int = 6) -> None:
    print("\n| arm B | run | wall [s] | error (hub angles, tip deflections) | iterations / step |")
    print("|---|---|---|---|---|")
    for modes in modes_list:
        arm, torques = ac.arm_b(modes), ac.arm_b_torques()
        fraction = rk4_fraction if modes > rk4_above else 0
        ref = reference(modes, store, fraction)
        label = f"{modes} modes (N = {arm.dof})"
        name = f"RK4 at stable step/{fraction}" if fraction else "DOPRI5 rtol 1e-10"
        print(f"| {label} | {name} (reference) | {ref['wall']:.1f}{' (cached)' if ref['cached'] else ''} "
              f"| — | |", flush=True)
        h = float(flexarm.stable_step(arm, "rk4", torques))
        if modes <= dopri_up_to:  # stiff for DOPRI5 beyond: 12 modes ran over 4 min
            t0 = time.perf_counter()
            tr = flexarm.simulate(arm, torques, T_END, OUTPUT, method="dopri5", rtol=1e-4, atol=1e-8)
            w = time.perf_counter() - t0
            print(f"| {label} | DOPRI5 rtol 1e-4 | {w:.2f} | {hub_tip_error(tr.q, tr.tip_deflections, ref):.1e} | |",
                  flush=True)
        # RK4 on a grid that lands on the 1 ms outputs: the largest h_k = 1 ms / k below the stable step.
        k = int(np.ceil(OUTPUT / h))
        t0 = time.perf_counter()
        tr = flexarm.simulate(arm, torques, T_END, OUTPUT / k, method="rk4", record_every=k)
        w = time.perf_counter() - t0
        print(f"| {label} | RK4 at its stable step ({h:.3g} s; run at 1 ms/{k}) | {w:.2f} | "
              f"{hub_tip_error(tr.q, tr.tip_deflections, ref):.1e} | |", flush=True)
        for dt in (1e-3, 5e-4, 2.5e-4):
            for tangent in ("exact", "modified"):
                every = int(round(OUTPUT / dt))
                try:
                    raw, w = raw_run(arm, torques, T_END, dt, 1.0, tangent, every=every)
                except ValueError as e:
                    msg = str(e)
                    at = msg[msg.find("t = "):msg.find(" s to")] if "t = " in msg else msg[:60]
                    print(f"| {label} | gen-α ρ∞ = 1, dt = {dt * 1e3:g} ms, {tangent} | — | Newton fails ({at} s) | |",
                          flush=True)
                    continue
                err = hub_tip_error(raw["q"], raw["tip_deflections"], ref)
                print(f"| {label} | gen-α ρ∞ = 1, dt = {dt * 1e3:g} ms, {tangent} | {w:.2f} | {err:.1e} | "
                      f"{raw['newton_iterations'] / raw['steps']:.2f} |", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--modes", type=int, nargs="+", default=[6, 12])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--references", type=Path, default=None)
    p.add_argument("--skip-cost", action="store_true")
    p.add_argument("--rk4-reference-above", type=int, default=99,
                   help="arms with more modes than this take RK4 at stable_step/--rk4-fraction as the reference "
                        "(DOPRI5 rtol 1e-10 took over 15 min for 12 modes on a loaded machine)")
    p.add_argument("--rk4-fraction", type=int, default=8)
    a = p.parse_args()
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average {os.getloadavg()[0]:.1f}")
    if not a.skip_cost:
        cost_table(a.repeats)
    accuracy_table(a.modes, a.references, a.rk4_reference_above, a.rk4_fraction)
    print(f"# load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""generalized_alpha (implicit, docs/theory.md §10) against RK4 at its stability limit.

The light two-link arm of issue 14: links 0.5 m, 0.2 kg/m, EI = 1 N m²; hubs
J = 0.01 kg m² (hub 2 mass 0.1 kg); payload 0.05 kg, 1e-5 kg m²; bang-bang
0.1 / 0.05 N m switching at 0.5 s, off at 1 s; 3 s of motion.

1. Accuracy on the 12-mode arm: a converged reference (RK4 at 1/8 of its
   stability limit), then the error of every run on the joint angles θ1, θ2,
   the tip deflections w1, w2 (max |x − x_ref| / range(x_ref), at the 1 ms
   output times) and the end-effector position (relative to the range of its
   coordinates), for RK4 at its limit and generalized-α on a ladder of steps;
   as specified (undamped links) and with 2 % modal damping in every mode.
2. Cost: wall time (median of --repeats runs) of each, and the speed-up of
   generalized-α over RK4 at its limit at equal accuracy.
3. Cost against the modes per link (2, 4, 6, 8, 12): RK4 at its limit against
   generalized-α at dt = 1 ms, and the iteration-matrix policies
   (rebuilt every step, or only when the iterations slow down).

Usage: PYTHONPATH=build/python python3 bench/implicit_vs_rk4.py [--repeats 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import flexarm
from flexarm import _core

T_END = 3.0
TORQUES = [flexarm.BangBang(0.1, 0.5, 1.0), flexarm.BangBang(0.05, 0.5, 1.0)]
OUTPUT = 1e-3  # spacing of the compared samples [s]


def light_arm(modes: int, damping: float = 0.0) -> flexarm.Arm:
    link = flexarm.Link(0.5, 0.2, 1.0, modes=modes, damping_ratio=damping)
    return flexarm.Arm([link, link], [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)], flexarm.Payload(0.05, 1e-5))


def run(arm, method: str, dt: float, rho_inf: float = 0.8, jacobian_update: str = "when_slow"):
    """One simulation recorded every OUTPUT seconds; returns (trajectory, seconds)."""
    every = max(1, round(OUTPUT / dt))
    t0 = time.perf_counter()
    if method == "generalized_alpha":
        raw = _core.simulate(arm, TORQUES, T_END, dt, None, None, method, every, 1e-8, 1e-10, True, rho_inf,
                             jacobian_update)
        elapsed = time.perf_counter() - t0
        tr = flexarm.Trajectory(raw["t"], raw["q"], raw["qd"], raw["tau"], raw["energy"], raw["end_effector"],
                                raw["tip_deflections"], {k: raw[k] for k in ("steps", "evaluations", "newton_iterations",
                                                                            "factorizations")})
        return tr, elapsed
    tr = flexarm.simulate(arm, TORQUES, T_END, dt, method=method, record_every=every)
    return tr, time.perf_counter() - t0


def timed(arm, method, dt, repeats, **kw):
    times, tr = [], None
    for _ in range(repeats):
        tr, s = run(arm, method, dt, **kw)
        times.append(s)
    return tr, float(np.median(times))


def rk4_grid_step(limit: float, divisor: int = 1) -> float:
    """The largest step <= limit/divisor that divides the output spacing."""
    return OUTPUT / math.ceil(OUTPUT / (limit / divisor))


def errors(tr, ref) -> dict[str, float]:
    idx = np.searchsorted(ref.t, tr.t - 1e-9)
    assert np.allclose(ref.t[idx], tr.t, atol=1e-9)
    out = {}
    for name, a, b in (("theta1", tr.hub_angles[:, 0], ref.hub_angles[idx, 0]),
                       ("theta2", tr.hub_angles[:, 1], ref.hub_angles[idx, 1]),
                       ("w1", tr.tip_deflections[:, 0], ref.tip_deflections[idx, 0]),
                       ("w2", tr.tip_deflections[:, 1], ref.tip_deflections[idx, 1])):
        out[name] = float(np.max(np.abs(a - b)) / np.ptp(ref.hub_angles[:, int(name[-1]) - 1]
                                                          if name.startswith("theta") else
                                                          ref.tip_deflections[:, int(name[-1]) - 1]))
    ee = np.max(np.abs(tr.end_effector - ref.end_effector[idx]), axis=0) / np.ptp(ref.end_effector, axis=0)
    out["end_effector"] = float(np.max(ee))
    out["all4"] = max(out["theta1"], out["theta2"], out["w1"], out["w2"])
    out["without_theta2"] = max(out["theta1"], out["w1"], out["w2"])
    return out


def fmt(e: dict) -> str:
    return " ".join(f"{e[k]:9.2e}" for k in ("theta1", "theta2", "w1", "w2", "end_effector"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", help="write the numbers to this file")
    args = ap.parse_args()
    result: dict = {}
    for damping in (0.0, 0.02):
        result[f"damping_{damping}"] = accuracy_section(damping, args.repeats)
    result["scaling"] = scaling_section(args.repeats)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)


def accuracy_section(damping: float, repeats: int) -> dict:
    result: dict = {}
    arm = light_arm(12, damping)
    limit = flexarm.stable_step(arm, "rk4")
    print(f"\n12 modes per link, modal damping ratio {damping}: dof {arm.dof}, RK4 stability limit {limit:.4g} s")
    ref, ref_s = run(arm, "rk4", rk4_grid_step(limit, 8))
    print(f"reference: RK4 at limit/8 ({rk4_grid_step(limit, 8):.3g} s), {ref_s:.2f} s")
    print(f"{'run':34s} {'seconds':>9s} {'theta1':>9s} {'theta2':>9s} {'w1':>9s} {'w2':>9s} {'tip xy':>9s}")
    rows = []
    for div in (1, 2, 4):
        dt = rk4_grid_step(limit, div)
        tr, s = timed(arm, "rk4", dt, repeats)
        e = errors(tr, ref)
        rows.append({"method": "rk4", "dt": dt, "seconds": s, **e})
        print(f"{'rk4 dt=%.3g (limit/%d)' % (dt, div):34s} {s:9.4f} {fmt(e)}")
    for rho in (0.8, 1.0):
        for dt in (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4):
            tr, s = timed(arm, "generalized_alpha", dt, repeats, rho_inf=rho)
            e = errors(tr, ref)
            iters = tr.metadata["newton_iterations"] / tr.metadata["steps"]
            rows.append({"method": "generalized_alpha", "rho_inf": rho, "dt": dt, "seconds": s,
                         "iterations_per_step": iters, "factorizations": tr.metadata["factorizations"], **e})
            print(f"{'genalpha rho=%.1f dt=%.3g' % (rho, dt):34s} {s:9.4f} {fmt(e)}  ({iters:.2f} it/step)")
    result["accuracy"] = rows
    rk4_limit = rows[0]

    print("\nequal accuracy (largest generalized-α step whose error is at most the target):")
    speedups = {}
    for key, target, label in (("all4", 1e-3, "theta1, theta2, w1, w2 within 1e-3 of range"),
                               ("without_theta2", 1e-3, "theta1, w1, w2 within 1e-3 of range"),
                               ("end_effector", 1e-3, "end effector within 1e-3 of range"),
                               ("all4", rk4_limit["all4"], "all four at RK4-at-its-limit's own error")):
        ok = [r for r in rows if r["method"] == "generalized_alpha" and r[key] <= target]
        rk4_ok = rk4_limit[key] <= target
        if not ok:
            print(f"  {label}: no generalized-α step of the ladder reaches it (RK4 at its limit: "
                  f"{rk4_limit[key]:.2e})")
            speedups[label] = None
            continue
        best = min(ok, key=lambda r: r["seconds"])
        ratio = rk4_limit["seconds"] / best["seconds"]
        speedups[label] = {"dt": best["dt"], "rho_inf": best["rho_inf"], "seconds": best["seconds"],
                           "rk4_seconds": rk4_limit["seconds"], "speedup": ratio, "rk4_meets_target": rk4_ok}
        print(f"  {label}: dt = {best['dt']:.3g} s (rho_inf {best['rho_inf']}), {best['seconds']:.4f} s vs RK4 at "
              f"its limit {rk4_limit['seconds']:.4f} s ({'meets' if rk4_ok else 'misses'} it: "
              f"{rk4_limit[key]:.2e}) -> {ratio:.1f}x")
    result["speedups"] = speedups
    return result


def scaling_section(repeats: int) -> list:
    print("\ncost against modes per link (3 s):")
    print(f"{'modes':>5s} {'dof':>4s} {'rk4 limit':>10s} {'rk4 [s]':>9s} {'ga 1ms [s]':>10s} {'ga every-step [s]':>17s}"
          f" {'it/step':>7s} {'fact.':>6s} {'ratio':>6s}")
    scaling = []
    for m in (2, 4, 6, 8, 12):
        a = light_arm(m)
        lim = flexarm.stable_step(a, "rk4")
        _, rk = timed(a, "rk4", lim, repeats)
        tr, ga = timed(a, "generalized_alpha", 1e-3, repeats)
        _, ga_every = timed(a, "generalized_alpha", 1e-3, repeats, jacobian_update="every_step")
        it = tr.metadata["newton_iterations"] / tr.metadata["steps"]
        scaling.append({"modes": m, "dof": a.dof, "rk4_limit": lim, "rk4_seconds": rk, "ga_seconds": ga,
                        "ga_every_step_seconds": ga_every, "iterations_per_step": it,
                        "factorizations": tr.metadata["factorizations"]})
        print(f"{m:5d} {a.dof:4d} {lim:10.3g} {rk:9.4f} {ga:10.4f} {ga_every:17.4f} {it:7.2f} "
              f"{tr.metadata['factorizations']:6d} {rk / ga:6.1f}")
    return scaling


if __name__ == "__main__":
    main()

"""The geometric levels on the light two-link arm (docs/theory.md §19.5):
convergence with the mode count and with the integration tolerance, and the
hub-angle drift after the torques end.

Arm (the "light arm B" of the comparison in docs/theory.md §19): links 0.5 m,
ρ = 0.2 kg/m, EI = 1 N m², hubs J = 0.01 kg m², hub 2 mass 0.1 kg, payload
0.05 kg / 1e-5 kg m²; bang-bang torques 0.1 and 0.05 N m switching at 0.5 s,
off at 1 s; 3 s; output every 1 ms; DOPRI5.

Mode study: every level and mode count at --rtol (atol = rtol·1e-3); each level's
reference is its own run with the largest mode count of --modes at the same
tolerance (the tolerance study shows that the tolerance error is far below the
mode-truncation error). Tolerance study: the exact level with --tol-modes modes at
each of --tol-rtols against --ref-rtol.

Errors: the largest |s − r| over the run divided by the range of r, per signal, in
per cent: unfiltered (the project's accuracy measure) and after a zero-phase
4th-order Butterworth low-pass at 10 Hz (the measure of the FE comparison).
θ1 drift: θ1(3 s) − θ1(1 s), and the least-squares slope of θ1 over 1–3 s; after
1 s the torques are zero, so is the angular momentum about joint 1, and any net
rotation comes from the vibration itself.

    PYTHONPATH=build/dev/python python bench/exact_geometry_convergence.py \
        [--modes 2 4 6 8 10 12] [--stiffened-modes 2 4 6 8] [--rtol 1e-8] \
        [--tol-modes 6] [--tol-rtols 1e-5 1e-6 1e-7 1e-8 1e-9] [--ref-rtol 1e-10] \
        [--jobs 2] [--json bench/data/exact_geometry_convergence.json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import time

import numpy as np
from scipy.signal import butter, filtfilt

import flexarm

SIGNALS = ("theta1", "theta2", "w1", "w2", "x_e", "y_e")
T_OFF, T_END, DT_OUT = 1.0, 3.0, 1e-3


def light_arm(modes: int, geometry: str) -> flexarm.Arm:
    return flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=modes)] * 2,
                       [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)], flexarm.Payload(0.05, 1e-5),
                       geometry=geometry)


def run(case):
    """One run; case = (geometry, modes, rtol). Returns (case, t, signals, wall, cpu)."""
    geometry, modes, rtol = case
    arm = light_arm(modes, geometry)
    torques = [flexarm.BangBang(0.1, 0.5, T_OFF), flexarm.BangBang(0.05, 0.5, T_OFF)]
    t0, c0 = time.perf_counter(), time.process_time()
    r = flexarm.simulate(arm, torques, t_end=T_END, dt=DT_OUT, method="dopri5", rtol=rtol, atol=rtol * 1e-3)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    sig = np.column_stack([r.q[:, 0], r.q[:, 1], r.tip_deflections[:, 0], r.tip_deflections[:, 1],
                           r.end_effector[:, 0], r.end_effector[:, 1]])
    return case, np.asarray(r.t), sig, wall, cpu


def errors(sig, ref, lowpass: bool = False):
    if lowpass:
        b, a = butter(4, 10.0, fs=1.0 / DT_OUT)
        sig, ref = filtfilt(b, a, sig, axis=0), filtfilt(b, a, ref, axis=0)
    return 100 * np.abs(sig - ref).max(axis=0) / (ref.max(axis=0) - ref.min(axis=0))


def drift(t, theta1):
    late = t >= T_OFF - 1e-12
    slope = np.polyfit(t[late], theta1[late], 1)[0]
    return theta1[late][-1] - theta1[late][0], slope


def fmt_row(lead, values, digits):
    return f"| {lead} | " + " | ".join(f"{v:.{digits}f}" for v in values) + " |"


def mode_table(geometry, mode_list, results, rtol, out):
    ref_m = max(mode_list)
    t, ref = results[(geometry, ref_m, rtol)][:2]
    print(f"\n## {geometry}: against {ref_m} modes (same level, rtol {rtol:g}), % of range")
    print("| modes | " + " | ".join(SIGNALS) + " | low-pass 10 Hz: " + " | ".join(SIGNALS)
          + " | θ1(3 s) − θ1(1 s) [mrad] | θ1 slope 1–3 s [mrad/s] | CPU [s] |")
    print("|---" * (2 * len(SIGNALS) + 4) + "|")
    rows = []
    for m in sorted(mode_list):
        _, sig, wall, cpu = results[(geometry, m, rtol)]
        e, el = errors(sig, ref), errors(sig, ref, lowpass=True)
        d, s = drift(t, sig[:, 0])
        print(f"| {m} | " + " | ".join(f"{v:.3f}" for v in e) + " | " + " | ".join(f"{v:.3f}" for v in el)
              + f" | {1e3 * d:+.3f} | {1e3 * s:+.3f} | {cpu:.1f} |")
        rows.append({"modes": m, "error_pct": dict(zip(SIGNALS, e.tolist())),
                     "error_lowpass10_pct": dict(zip(SIGNALS, el.tolist())),
                     "theta1_drift_1_3_mrad": 1e3 * d, "theta1_slope_mrad_per_s": 1e3 * s,
                     "theta1_end_mrad": 1e3 * sig[-1, 0], "cpu_s": cpu, "wall_s": wall,
                     "theta1_every_50ms_rad": sig[::50, 0].tolist()})
    out[f"modes_{geometry}"] = {"reference_modes": ref_m, "rtol": rtol, "rows": rows}


def tolerance_table(modes, rtols, ref_rtol, results, out):
    t, ref = results[("exact", modes, ref_rtol)][:2]
    print(f"\n## exact, {modes} modes: integration tolerance against rtol {ref_rtol:g}, % of range")
    print("| rtol | " + " | ".join(SIGNALS) + " | θ1(3 s) − ref [mrad] | θ1(3 s) − θ1(1 s) [mrad] | CPU [s] |")
    print("|---" * (len(SIGNALS) + 4) + "|")
    rows = []
    for rtol in sorted(rtols, reverse=True):
        _, sig, wall, cpu = results[("exact", modes, rtol)]
        e = errors(sig, ref)
        d, _ = drift(t, sig[:, 0])
        print(f"| {rtol:g} | " + " | ".join(f"{v:.2e}" for v in e)
              + f" | {1e3 * (sig[-1, 0] - ref[-1, 0]):+.2e} | {1e3 * d:+.4f} | {cpu:.1f} |")
        rows.append({"rtol": rtol, "error_pct": dict(zip(SIGNALS, e.tolist())),
                     "theta1_end_minus_ref_mrad": 1e3 * (sig[-1, 0] - ref[-1, 0]),
                     "theta1_drift_1_3_mrad": 1e3 * d, "cpu_s": cpu, "wall_s": wall})
    d_ref, _ = drift(t, ref[:, 0])
    out["tolerance_exact"] = {"modes": modes, "reference_rtol": ref_rtol, "rows": rows,
                              "reference_theta1_drift_1_3_mrad": 1e3 * d_ref}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--modes", type=int, nargs="+", default=[2, 4, 6, 8, 10, 12], help="exact level")
    ap.add_argument("--stiffened-modes", type=int, nargs="*", default=[2, 4, 6, 8],
                    help="stiffened level (empty: none)")
    ap.add_argument("--rtol", type=float, default=1e-8, help="tolerance of the mode study")
    ap.add_argument("--tol-modes", type=int, default=6)
    ap.add_argument("--tol-rtols", type=float, nargs="*", default=[1e-5, 1e-6, 1e-7, 1e-8, 1e-9])
    ap.add_argument("--ref-rtol", type=float, default=1e-10)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None, help="write the tables as JSON here")
    args = ap.parse_args()

    cases = {("exact", m, args.rtol) for m in args.modes}
    cases |= {("stiffened", m, args.rtol) for m in args.stiffened_modes}
    if args.tol_rtols:
        cases |= {("exact", args.tol_modes, r) for r in [*args.tol_rtols, args.ref_rtol]}
    # Longest first (cost grows with the modes and the tolerance), so the pool ends together.
    order = sorted(cases, key=lambda c: (c[1] ** 3) * (c[2] ** -0.2), reverse=True)
    t0 = time.perf_counter()
    results = {}
    with mp.get_context("fork").Pool(args.jobs) as pool:
        for case, t, sig, wall, cpu in pool.imap_unordered(run, order):
            results[case] = (t, sig, wall, cpu)
            print(f"# done {case}: wall {wall:.1f} s, CPU {cpu:.1f} s", flush=True)
    out = {"arm": "light arm B (docs/theory.md §19)", "t_end": T_END, "torques_off": T_OFF,
           "output_dt": DT_OUT, "method": "dopri5, atol = rtol*1e-3", "load_average": os.getloadavg()[0]}
    mode_table("exact", args.modes, results, args.rtol, out)
    if args.stiffened_modes:
        mode_table("stiffened", args.stiffened_modes, results, args.rtol, out)
        common = sorted(set(args.modes) & set(args.stiffened_modes))
        print("\n## exact − stiffened at the same mode count, % of range")
        print("| modes | " + " | ".join(SIGNALS) + " |")
        print("|---" * (len(SIGNALS) + 1) + "|")
        for m in common:
            e = errors(results[("stiffened", m, args.rtol)][1], results[("exact", m, args.rtol)][1])
            print(fmt_row(m, e, 3))
    if args.tol_rtols:
        tolerance_table(args.tol_modes, args.tol_rtols, args.ref_rtol, results, out)
    print(f"\n# total wall {time.perf_counter() - t0:.0f} s, CPU {sum(r[3] for r in results.values()):.0f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()

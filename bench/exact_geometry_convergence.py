"""The three geometric levels on the light two-link arm (docs/theory.md §19):
convergence with the mode count (2–12) and with the integration tolerance, the
hub-angle drift after the torques end, and the cost of each level.

Arm (the "light arm B" of the comparison in docs/theory.md §19): links 0.5 m,
ρ = 0.2 kg/m, EI = 1 N m², hubs J = 0.01 kg m², hub 2 mass 0.1 kg, payload
0.05 kg / 1e-5 kg m²; bang-bang torques 0.1 and 0.05 N m switching at 0.5 s,
off at 1 s; 3 s. Reference: the same level with 12 modes, DOPRI5 at rtol 1e-11.
Errors: the largest |s − r| over the run divided by the range of r, per signal,
unfiltered (the project's accuracy measure), in per cent.

    PYTHONPATH=build/python python bench/exact_geometry_convergence.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flexarm

SIGNALS = ("theta1", "theta2", "w1", "w2", "x_e", "y_e")


def light_arm(modes: int, geometry: str) -> flexarm.Arm:
    return flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=modes)] * 2,
                       [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)], flexarm.Payload(0.05, 1e-5),
                       geometry=geometry)


def run(modes: int, geometry: str, rtol: float, t_end: float = 3.0, dt: float = 1e-3):
    arm = light_arm(modes, geometry)
    torques = [flexarm.BangBang(0.1, 0.5, 1.0), flexarm.BangBang(0.05, 0.5, 1.0)]
    t0 = time.perf_counter()
    r = flexarm.simulate(arm, torques, t_end=t_end, dt=dt, method="dopri5", rtol=rtol, atol=rtol * 1e-3)
    wall = time.perf_counter() - t0
    sig = np.column_stack([r.q[:, 0], r.q[:, 1], r.tip_deflections[:, 0], r.tip_deflections[:, 1],
                           r.end_effector[:, 0], r.end_effector[:, 1]])
    return r.t, sig, wall


def errors(sig, ref):
    return 100 * np.abs(sig - ref).max(axis=0) / (ref.max(axis=0) - ref.min(axis=0))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="modes 2, 4, 6 only")
    ap.add_argument("--ref-modes", type=int, default=12, help="modes of the reference runs (default 12)")
    args = ap.parse_args()
    mode_list = (2, 4, 6) if args.quick else (2, 4, 6, 8, 10, 12)
    R = args.ref_modes
    refs = {g: run(R, g, 1e-11) for g in ("stiffened", "exact")}
    t = refs["exact"][0]
    late = t >= 1.0
    print(f"## The levels against each other ({R} modes, rtol 1e-11), % of range")
    print("| signal | exact − stiffened | exact − linear |")
    print("|---|---|---|")
    lin = run(R, "linear", 1e-11)[1]
    d_s = errors(refs["stiffened"][1], refs["exact"][1])
    d_l = errors(lin, refs["exact"][1])
    for k, name in enumerate(SIGNALS):
        print(f"| {name} | {d_s[k]:.3f} | {d_l[k]:.3f} |")
    for g in ("stiffened", "exact"):
        print(f"\n## {g}: error against {R} modes (rtol 1e-11), % of range; θ1 drift after 1 s [mrad]")
        print("| modes | " + " | ".join(SIGNALS) + " | θ1(3 s) − ref [mrad] | θ1 drift 1→3 s [mrad] | wall [s] |")
        print("|---" * (len(SIGNALS) + 4) + "|")
        ref = refs[g][1]
        for m in mode_list:
            _, sig, wall = run(m, g, 1e-10)
            e = errors(sig, ref)
            drift = sig[late, 0][-1] - sig[late, 0][0]
            print(f"| {m} | " + " | ".join(f"{v:.3f}" for v in e)
                  + f" | {1e3 * (sig[-1, 0] - ref[-1, 0]):+.3f} | {1e3 * drift:+.3f} | {wall:.2f} |")
    print("\n## exact, 6 modes: integration tolerance (against rtol 1e-11), % of range")
    print("| rtol | " + " | ".join(SIGNALS) + " | θ1(3 s) − ref [mrad] |")
    print("|---" * (len(SIGNALS) + 2) + "|")
    ref6 = run(6, "exact", 1e-11)[1]
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        sig = run(6, "exact", rtol)[1]
        e = errors(sig, ref6)
        print(f"| {rtol:g} | " + " | ".join(f"{v:.4f}" for v in e) + f" | {1e3 * (sig[-1, 0] - ref6[-1, 0]):+.4f} |")


if __name__ == "__main__":
    main()

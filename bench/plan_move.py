"""plan_move on the De Luca–Siciliano arm (docs/optimal_control.md): the minimum-time move to
(0.5, −0.3) rad under the preset's torque limits, for several RK4 substep lengths, each re-simulated
with DOPRI5 (rtol 1e-11, atol 1e-13): duration, IPOPT iterations and wall time, residual vibration.

    python bench/plan_move.py [fraction ...]   # max_step as fractions of RK4's stable step (default 0.1 0.05)
"""

from __future__ import annotations

import sys
import time

import numpy as np

import flexarm as fa
from flexarm.optimal_control._common import rk4_stable_step


def main(fractions):
    arm = fa.Arm.from_toml("deluca-siciliano-1991")
    stable = rk4_stable_step(arm)
    print(f"torque limits {arm.torque_limits.tolist()} N m, RK4 stable step {1e3 * stable:.2f} ms")
    print("| max_step / stable step | substeps | T [s] | IPOPT iterations | wall [s] | residual vibration [m] | peak |tau| [N m] |")
    print("|---|---|---|---|---|---|---|")
    for frac in fractions:
        t0 = time.perf_counter()
        r = fa.plan_move(arm, [0.5, -0.3], intervals=30, max_step=frac * stable)
        wall = time.perf_counter() - t0
        tr = r.simulate(arm, dt=1e-3)
        print(f"| {frac:g} | {r.substeps} | {r.duration:.4f} | {r.stats['iterations']} | {wall:.0f} | "
              f"{r.residual_vibration(tr):.2e} | {np.abs(tr.tau).max(0).round(6).tolist()} |")


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [0.1, 0.05])

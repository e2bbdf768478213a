"""The tip-deflection limit of plan_move between the nodes (docs/optimal_control.md): the one-link
arm of tests/python/test_optimal_control.py, minimum time under |u| ≤ 1 N m, a torque-rate limit
and a deflection limit of 0.6 × the unconstrained plan's peak; the re-simulated (DOPRI5, 1 ms grid)
largest |tip deflection| over the limit, with the limit at the nodes only (the previous code) and
with the check points inside the intervals and the refinement (now), in the same run.

    python bench/plan_deflection.py
"""

from __future__ import annotations

import time

import numpy as np

import flexarm as fa
from flexarm.optimal_control._common import rk4_stable_step


def main():
    link = fa.Link(length=1.0, mass_per_length=0.5, flexural_rigidity=5.0, modes=1)
    arm = fa.Arm([link], [fa.Hub(0.0, 0.1)], fa.Payload(0.1, 1e-3))
    step = 0.025 * rk4_stable_step(arm)
    rmin = fa.plan_move(arm, [1.0], torque_limit=1.0, intervals=20, max_step=step)
    defl = 0.6 * np.max(np.abs(rmin.simulate(arm, dt=1e-3).tip_deflections))
    print(f"limit {defl:.6f} m; minimum time without it {rmin.duration:.4f} s")
    print("| case | T [s] | re-simulated max |w| - limit [m] | refinements | wall [s] |")
    print("|---|---|---|---|---|")
    for label, kw in (("nodes only (previous)", dict(deflection_checks=1, deflection_refinements=0)),
                      ("every RK4 substep, no refinement", dict(deflection_refinements=0)),
                      ("every RK4 substep + refinement (default)", dict())):
        t0 = time.perf_counter()
        r = fa.plan_move(arm, [1.0], torque_limit=1.0, rate_limit=10.0, deflection_limit=defl, intervals=20,
                         max_step=step, **kw)
        wall = time.perf_counter() - t0
        over = np.max(np.abs(r.simulate(arm, dt=1e-3).tip_deflections)) - defl
        print(f"| {label} | {r.duration:.4f} | {over:+.2e} | {r.stats.get('deflection_refinements', 0)} | {wall:.1f} |")


if __name__ == "__main__":
    main()

"""tip_inverse_dynamics against track (docs/optimal_control.md): the torques for which the deflected
tip follows the path, re-simulated open loop with flexarm.simulate (DOPRI5, rtol 1e-12), beside
track()'s rigid-inverse-kinematics joints, on the steel arm's line of docs/study.md; and the
De Luca arm (EI = 1 N m²): the exact inversion refused (decoupling matrix), the regularised one
(docs/theory.md §20.1) on a short line in 1 s and in 2 s (compiled=True: needs a C compiler); and
through elastic joints (docs/theory.md §21.8, nonic paths): the steel arm on joint springs (exact) and
the deluca-siciliano-elastic-joints preset (regularised), re-simulated on the elastic arms (track()
takes no task path through elastic joints: "-").

    python bench/tip_inverse.py [--only SUBSTRING]
"""

from __future__ import annotations

import time

import numpy as np

import flexarm as fa


ONLY = None  # --only: run the cases whose label contains this


def case(label, arm, path, **kw):
    if ONLY and ONLY not in label:
        return
    t0 = time.perf_counter()
    try:
        res = fa.tip_inverse_dynamics(arm, path, **kw)
    except fa.PlanningError as exc:
        print(f"| {label} | not solved: {str(exc)[:160]} ({time.perf_counter() - t0:.0f} s) | | | | | |")
        return
    wall = time.perf_counter() - t0
    tr = res.simulate(arm, dt=1e-4, t_extra=0.2)  # 0.2 s past the end, the torques holding res.hold
    dev = res.tip_deviation(tr)
    after = tr.t >= res.t_end - res.t_start - 1e-12
    hub_rate = float(np.max(np.abs(tr.qd[after, :arm.n_links])))  # with elastic joints: links and motors
    hub_rate = max(hub_rate, *(float(np.max(np.abs(tr.qd[after, arm.motor_index(i)]))) for i in arm.elastic_joints))
    tip_speed = float(np.max(np.abs(np.diff(tr.end_effector[after], axis=0) / np.diff(tr.t[after])[:, None])))
    tracked = "-"
    if not arm.n_elastic:
        tk = fa.track(arm, fa.joint_trajectory_from_path(path, arm, 2e-4), 2e-4)
        tracked = f"{np.max(tk.deviation_norm):.2e}"
    print(f"| {label} | {1e3 * res.pre_actuation:.2f} / {1e3 * res.post_actuation:.2f} | {dev:.2e} | "
          f"{tracked} | {hub_rate:.1e} / {tip_speed:.1e} | "
          f"{np.abs(res.u).max(0).round(3).tolist()} | {res.stats['nodes']} nodes, {wall:.0f} s |")


def main():
    import argparse

    global ONLY
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="run only the cases whose label contains this text (e.g. 'nonic')")
    ONLY = ap.parse_args().only
    print("| case | pre / post-actuation [ms] | tip deviation, re-simulated [m] | track() deviation [m] | "
          "largest hub rate / tip speed from the end on (0.2 s) [rad/s, m/s] | peak |u| [N m] | solve |")
    print("|---|---|---|---|---|---|---|")
    steel = fa.Arm.from_toml("steel-two-link")
    case("steel, study line (0.5, 0) - (0.699, 0) - back, 2 s, tol 1e-6", steel,
         fa.out_and_back([0.5, 0.0], [0.699, 0.0], 2.0), tol=1e-6)
    deluca = fa.Arm.from_toml("deluca-siciliano-1991")
    case("De Luca, line (0.8, 0.1) - (0.7, 0.3), 3 s, exact", deluca, fa.line([0.8, 0.1], [0.7, 0.3], 3.0),
         tol=1e-6, method="exact")
    for T, sy in ((1.0, 2.5e-5), (2.0, 3.125e-6)):
        case(f"De Luca, line (0.75, 0.2) - (0.73, 0.22), {T:g} s, regularised, tip scale {sy:g} m, tol 1e-6, compiled",
             deluca, fa.line([0.75, 0.2], [0.73, 0.22], T), tol=1e-6, tip_scale=sy, pre_actuation=0.3,
             post_actuation=0.3, compiled=True)
    joints = [fa.ElasticJoint(3000.0, 5e-6, 100.0), fa.ElasticJoint(1700.0, 2e-6, 100.0)]
    steel_ej = fa.Arm(steel.links, [fa.Hub(h.mass, h.inertia, h.friction, h.torque_limit, j)
                                    for h, j in zip(steel.hubs, joints)], steel.payload, tuple(steel.gravity))
    case("steel on joint springs 3000 / 1700 N m/rad (J_m r² 0.05 / 0.02 kg m²), study line, nonic, exact",
         steel_ej, fa.out_and_back([0.5, 0.0], [0.699, 0.0], 2.0, time_scaling="nonic"), tol=1e-6)
    case("deluca-siciliano-elastic-joints, line (0.75, 0.2) - (0.73, 0.22), nonic, 2 s, regularised, tip scale "
         "6.25e-06 m, compiled", fa.Arm.from_toml("deluca-siciliano-elastic-joints"),
         fa.line([0.75, 0.2], [0.73, 0.22], 2.0, time_scaling="nonic"), tol=1e-6, tip_scale=6.25e-6,
         pre_actuation=0.3, post_actuation=0.3, compiled=True)


if __name__ == "__main__":
    main()

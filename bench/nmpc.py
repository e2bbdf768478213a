"""NMPC on the De Luca–Siciliano arm (docs/optimal_control.md): the closed-loop check of the move
(0.5, −0.3) rad against a plant with +20 % payload, torque limits equal to the ZVD case's peak
torques, compared with the ZVD-shaped joint PD of docs/control.md on the same plant, and the
per-step solve time (median, max) of the real-time iteration, 50 intervals of 20 ms.

    python bench/nmpc.py
"""

from __future__ import annotations

import time

import numpy as np

import flexarm as fa
from flexarm.control import compare_moves


def main():
    arm = fa.Arm.from_toml("deluca-siciliano-1991")
    p = arm.payload
    plant = fa.Arm(arm.links, arm.hubs, fa.Payload(1.2 * p.mass, 1.2 * p.inertia), tuple(arm.gravity))
    move = np.array([0.5, -0.3])
    kp, kd = np.array([2.0, 0.5]), np.array([0.8, 0.1])
    table, _, shaper = compare_moves(arm, move, "zvd", kp, kd)
    zvd = table[table["case"] == "zvd"].iloc[0]
    limits = np.array([zvd["peak |tau[0]| [N m]"], zvd["peak |tau[1]| [N m]"]])
    move_time_zvd = float(zvd["move time [s]"])
    # the nominal ZVD-shaped PD run on the +20 % plant
    torques = [fa.JointPD(float(kp[i]), float(kd[i]), target=shaper.shape(fa.Step(float(move[i])))) for i in range(2)]
    tr = fa.simulate(plant, torques, 20.0, 0.5 * fa.stable_step(plant))
    zvd_res = np.abs(tr.tip_deflections[tr.t >= 15.0]).max(0)
    N = arm.dof
    Q = np.r_[[10.0] * 2, [3000.0] * (N - 2), [10.0] * 2, [30.0] * (N - 2)]
    print(f"torque limits (ZVD peaks) [N m]: {limits.round(4).tolist()}, ZVD move time {move_time_zvd:.2f} s")
    print("| case (plant +20 % payload) | move time [s] | peak |tau| [N m] | residual |tip| 15-20 s [mm] | "
          "within 2 % from ZVD time | solve median [ms] | max [ms] |")
    print("|---|---|---|---|---|---|---|")
    print(f"| ZVD-shaped joint PD | {move_time_zvd:.2f} (nominal) | {np.abs(tr.tau).max(0).round(3).tolist()} | "
          f"{(1e3 * zvd_res).round(5).tolist()} | | | |")
    # the previous code's settings (qrqp, every sensitivity every sample) first: the baseline of this run
    cases = [("NMPC RTI, qrqp, exact sensitivities (previous)", dict(qp_solver="qrqp")),
             ("NMPC RTI, active-set box QP, exact sensitivities", dict(qp_solver="box")),
             ("NMPC RTI, active-set box QP, refresh 5", dict(qp_solver="box", refresh=5)),
             ("NMPC RTI, box QP, refresh 5, one-sample delay (compensated)", dict(qp_solver="box", refresh=5,
                                                                                  delay=True)),
             ("NMPC RTI, box QP, refresh 5, EKF from hub angles + root strains", dict(qp_solver="box", refresh=5))]
    medians = []
    for label, kw in cases:
        ctl = fa.NMPC(arm, horizon=1.0, dt=0.02, Q=Q, R=[10.0, 10.0], goal=move, torque_limit=limits, **kw)
        t0 = time.perf_counter()
        extra = {}
        if kw.get("delay"):
            extra = dict(delay=True)
        if "EKF" in label:
            C = np.vstack([fa.sensor_matrix(arm, "hub_angles")] +
                          [fa.sensor_matrix(arm, "strain", link=i, x=0.0, depth=0.01) for i in range(2)])
            sd = np.array([1e-5, 1e-5, 1e-6, 1e-6])  # encoder [rad] and strain noise
            extra = dict(estimator=fa.EKF(arm, 0.02, C, 1e-12, sd**2), measurement_noise=sd, seed=1)
        cl = fa.closed_loop(ctl, plant, 20.0, **extra)
        wall = time.perf_counter() - t0
        err = np.abs(cl.hub_angles - move)
        outside = np.nonzero(np.any(err > 0.02 * np.abs(move).max(), axis=1))[0]
        move_time = float(cl.t[min(outside[-1] + 1, len(cl.t) - 1)]) if outside.size else 0.0
        within = bool(np.all(err[cl.t >= move_time_zvd] <= 0.02 * np.abs(move)[None, :]))
        res = np.abs(cl.tip[cl.t >= 15.0]).max(0)
        st = np.array(ctl.solve_times)
        medians.append(np.median(st))
        print(f"| {label} | {move_time:.2f} | {np.abs(cl.u).max(0).round(3).tolist()} | "
              f"{(1e3 * res).round(5).tolist()} | {within} (residual below ZVD's: {bool(np.all(res < zvd_res))}) | "
              f"{1e3 * np.median(st):.2f} | {1e3 * st.max():.2f} |")
    print(f"({ctl.K} intervals, {ctl.m} RK4 substeps each; last closed loop {wall:.1f} s wall)")
    print("median ratio to the previous code (separate runs): " + ", ".join(f"{m / medians[0]:.3f}" for m in medians[1:]))
    # timing in lockstep: the first three cases' closed loops advanced together, sample by sample, so
    # that every controller is timed under the same machine load (the ratios above drift with it)
    ctls = [fa.NMPC(arm, horizon=1.0, dt=0.02, Q=Q, R=[10.0, 10.0], goal=move, torque_limit=limits, **kw)
            for _, kw in cases[:3]]
    xs = [np.zeros(2 * N) for _ in ctls]
    h = 0.25 * fa.stable_step(plant)
    msub = int(np.ceil(0.02 / h))
    times = [[] for _ in ctls]
    for k in range(500):  # the first 10 s: the move and the settling
        for i, c in enumerate(ctls):
            t1 = time.perf_counter()
            u = c.control(k * 0.02, xs[i])
            times[i].append(time.perf_counter() - t1)
            xs[i] = plant.rollout(xs[i], u[None, :], 0.02, "rk4", msub, False, True)[-1]
    med = [np.median(t) for t in times]
    for (label, _), t in zip(cases[:3], times):
        print(f"lockstep | {label} | median {1e3 * np.median(t):.2f} ms | max {1e3 * np.max(t):.2f} ms | "
              f"ratio to the previous {np.median(t) / med[0]:.3f}")
    # the linearisation alone (K rollouts with sensitivities on the horizon), same run
    lin = []
    for _ in range(20):
        t1 = time.perf_counter()
        for k in range(ctl.K):
            arm.rollout(cl.x[0], limits[None, :] * 0.5, ctl.dt, "rk4", ctl.m, True, False)
        lin.append(time.perf_counter() - t1)
    print(f"linearisation alone ({ctl.K} rollouts with sensitivities): median {1e3 * np.median(lin):.2f} ms")


if __name__ == "__main__":
    main()

"""NMPC on the De Luca–Siciliano arm (docs/optimal_control.md): the closed-loop check of the move
(0.5, −0.3) rad against a plant with +20 % payload, torque limits equal to the ZVD case's peak
torques, compared with the ZVD-shaped joint PD of docs/control.md on the same plant, and the
per-step solve time (median, max) of the real-time iteration, 50 intervals of 20 ms.

    python bench/nmpc.py [--samples 500] [--no-check]

Wall and CPU time (time.process_time: every thread of the process) per call are both reported: on a
loaded machine a call longer than a scheduler slice is pre-empted, so its wall time grows with the
load while its CPU time does not; OpenBLAS's worker threads (the previous step's dense products)
keep spinning after a call and count towards whatever runs next, hence also the "alone" timing.

The timing compares, sample by sample in one process (lockstep, so every controller sees the same
machine load), the previous NMPC step — one C++ rollout per interval called from Python and the
dense condensing product, kept below as `Previous` — with the current one (one C++ call for the
horizon's linearisation, the O(K²) condensing). Run against a build without
``Arm.linearize_horizon`` (an older build) it times what that build has.

Against another build of flexarm (e.g. main's, built in its own directory), in the same run:

    PYTHONPATH=build/dev/python python bench/nmpc.py --compare OTHER/python [--rounds 3] [--samples 250]

alternates child runs under the other build and this one (the other first); each child times the
current controllers alone (default, threads=2, refresh=5: closed loop against the plant, as in
``alone``) and one ``linearize_horizon`` call; the parent prints the medians over the rounds of the
per-step medians (wall and CPU) and the ratios this / other, and how far apart the two builds'
final closed-loop states are (round-off of the Jacobians only).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

import flexarm as fa
from flexarm.control import compare_moves
from flexarm.optimal_control._nmpc import box_qp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from alternate import alternate  # noqa: E402

HORIZON_CALL = hasattr(fa.Arm, "linearize_horizon")


class Previous(fa.NMPC):
    """The NMPC step before the horizon call (exact sensitivities every sample, box QP): one C++
    rollout with sensitivities per interval from Python, the dense condensing G ᵀ W G."""

    def _sqp_step(self, x):
        K, n, nx = self.K, self.n, 2 * self.N
        if self.X is None:
            self.X = np.vstack([x] + [self._step(x, self.U[0])[0]] * K)
        G, c = np.zeros((K, nx, K * n)), np.zeros((K, nx))
        dx, P = x - self.X[0], np.zeros((nx, K * n))
        for k in range(K):
            xn, A, B = self._step(self.X[k], self.U[k])
            dx = A @ dx + (xn - self.X[k + 1])
            P = A @ P
            P[:, k * n:(k + 1) * n] += B
            G[k], c[k] = P, dx
        W = np.stack([self.Q] * (K - 1) + [self.P])
        H = np.kron(np.eye(K), self.R)
        g = H @ (self.U - self.u_ref).ravel()
        WG = np.einsum("kij,kjl->kil", W, G)
        H += G.reshape(K * nx, -1).T @ WG.reshape(K * nx, -1)
        g += WG.reshape(K * nx, -1).T @ (self.X[1:] + c - self.x_ref).ravel()
        lb, ub = (-self.tau - self.U).ravel(), (self.tau - self.U).ravel()
        du, _, self._active = box_qp(0.5 * (H + H.T), g, lb, ub, self._active)
        self.U = np.clip(self.U + du.reshape(K, n), -self.tau, self.tau)
        self.X = np.vstack([x] + [self.X[k + 1] + c[k] + G[k] @ du for k in range(K)])
        return float(np.max(np.abs(du)))


def setup():
    arm = fa.Arm.from_toml("deluca-siciliano-1991")
    p = arm.payload
    plant = fa.Arm(arm.links, arm.hubs, fa.Payload(1.2 * p.mass, 1.2 * p.inertia), tuple(arm.gravity))
    move = np.array([0.5, -0.3])
    kp, kd = np.array([2.0, 0.5]), np.array([0.8, 0.1])
    table, _, shaper = compare_moves(arm, move, "zvd", kp, kd)
    zvd = table[table["case"] == "zvd"].iloc[0]
    limits = np.array([zvd["peak |tau[0]| [N m]"], zvd["peak |tau[1]| [N m]"]])
    N = arm.dof
    Q = np.r_[[10.0] * 2, [3000.0] * (N - 2), [10.0] * 2, [30.0] * (N - 2)]
    return arm, plant, move, kp, kd, shaper, limits, float(zvd["move time [s]"]), Q


def check(arm, plant, move, kp, kd, shaper, limits, move_time_zvd, Q):
    """The closed-loop check table (20 s runs)."""
    N = arm.dof
    torques = [fa.JointPD(float(kp[i]), float(kd[i]), target=shaper.shape(fa.Step(float(move[i])))) for i in range(2)]
    tr = fa.simulate(plant, torques, 20.0, 0.5 * fa.stable_step(plant))
    zvd_res = np.abs(tr.tip_deflections[tr.t >= 15.0]).max(0)
    print(f"torque limits (ZVD peaks) [N m]: {limits.round(4).tolist()}, ZVD move time {move_time_zvd:.2f} s")
    print("| case (plant +20 % payload) | move time [s] | peak |tau| [N m] | residual |tip| 15-20 s [mm] | "
          "within 2 % from ZVD time | solve median [ms] | max [ms] |")
    print("|---|---|---|---|---|---|---|")
    print(f"| ZVD-shaped joint PD | {move_time_zvd:.2f} (nominal) | {np.abs(tr.tau).max(0).round(3).tolist()} | "
          f"{(1e3 * zvd_res).round(5).tolist()} | | | |")
    cases = [("NMPC RTI, box QP (default)", dict(), {}),
             ("NMPC RTI, box QP, refresh 5", dict(refresh=5), {}),
             ("NMPC RTI, box QP, refresh 5, one-sample delay (compensated)", dict(refresh=5, delay=True),
              dict(delay=True)),
             ("NMPC RTI, box QP, refresh 5, EKF from hub angles + root strains", dict(refresh=5), "ekf")]
    runs = []
    for label, kw, extra in cases:
        ctl = fa.NMPC(arm, horizon=1.0, dt=0.02, Q=Q, R=[10.0, 10.0], goal=move, torque_limit=limits, **kw)
        if extra == "ekf":
            C = np.vstack([fa.sensor_matrix(arm, "hub_angles")] +
                          [fa.sensor_matrix(arm, "strain", link=i, x=0.0, depth=0.01) for i in range(2)])
            sd = np.array([1e-5, 1e-5, 1e-6, 1e-6])  # encoder [rad] and strain noise
            extra = dict(estimator=fa.EKF(arm, 0.02, C, 1e-12, sd**2), measurement_noise=sd, seed=1)
        cl = fa.closed_loop(ctl, plant, 20.0, **extra)
        runs.append(cl)
        err = np.abs(cl.hub_angles - move)
        outside = np.nonzero(np.any(err > 0.02 * np.abs(move).max(), axis=1))[0]
        move_time = float(cl.t[min(outside[-1] + 1, len(cl.t) - 1)]) if outside.size else 0.0
        within = bool(np.all(err[cl.t >= move_time_zvd] <= 0.02 * np.abs(move)[None, :]))
        res = np.abs(cl.tip[cl.t >= 15.0]).max(0)
        st = np.array(ctl.solve_times)
        print(f"| {label} | {move_time:.2f} | {np.abs(cl.u).max(0).round(3).tolist()} | "
              f"{(1e3 * res).round(5).tolist()} | {within} (residual below ZVD's: {bool(np.all(res < zvd_res))}) | "
              f"{1e3 * np.median(st):.2f} | {1e3 * st.max():.2f} |")
    print(f"({ctl.K} intervals, {ctl.m} RK4 substeps each)")
    return runs


def lockstep(arm, plant, move, limits, Q, samples):
    """Per-step solve times of several controllers advanced together, sample by sample."""
    N = arm.dof
    kw = dict(horizon=1.0, dt=0.02, Q=Q, R=[10.0, 10.0], goal=move, torque_limit=limits)
    ctls = [("previous step (per-interval rollouts, dense condensing)", Previous(arm, **kw))]
    if HORIZON_CALL:
        ctls += [("horizon call + O(K^2) condensing (default)", fa.NMPC(arm, **kw)),
                 ("the same, threads=2", fa.NMPC(arm, threads=2, **kw)),
                 ("the same, refresh=5", fa.NMPC(arm, refresh=5, **kw))]
    else:
        ctls += [("this build's NMPC (default)", fa.NMPC(arm, **kw))]
    xs = [np.zeros(2 * N) for _ in ctls]
    msub = int(np.ceil(0.02 / (0.25 * fa.stable_step(plant))))
    wall = [[] for _ in ctls]
    cpu = [[] for _ in ctls]
    for k in range(samples):
        for i, (_, c) in enumerate(ctls):
            t1, c1 = time.perf_counter(), time.process_time()
            u = c.control(k * 0.02, xs[i])
            wall[i].append(time.perf_counter() - t1)
            cpu[i].append(time.process_time() - c1)
            xs[i] = plant.rollout(xs[i], u[None, :], 0.02, "rk4", msub, False, True)[-1]
    med = [np.median(t) for t in wall]
    for i, (label, c) in enumerate(ctls):
        dev = np.max(np.abs(xs[i] - xs[0]))
        print(f"lockstep | {label} | median {1e3 * med[i]:.2f} ms | max {1e3 * np.max(wall[i]):.2f} ms | "
              f"CPU median {1e3 * np.median(cpu[i]):.2f} ms | ratio to the previous {med[i] / med[0]:.3f} | "
              f"final state vs the previous {dev:.1e}")
    return ctls


def alone(arm, plant, move, limits, Q, samples):
    """Each current controller by itself (no other controller's BLAS threads in the process)."""
    N = arm.dof
    kw = dict(horizon=1.0, dt=0.02, Q=Q, R=[10.0, 10.0], goal=move, torque_limit=limits)
    msub = int(np.ceil(0.02 / (0.25 * fa.stable_step(plant))))
    out = {}
    for label, extra in [("default", {}), ("threads=2", dict(threads=2)), ("refresh=5", dict(refresh=5))]:
        c, x, wall, cpu = fa.NMPC(arm, **kw, **extra), np.zeros(2 * N), [], []
        for k in range(samples):
            t1, c1 = time.perf_counter(), time.process_time()
            u = c.control(k * 0.02, x)
            wall.append(time.perf_counter() - t1)
            cpu.append(time.process_time() - c1)
            x = plant.rollout(x, u[None, :], 0.02, "rk4", msub, False, True)[-1]
        print(f"alone | {label} | median {1e3 * np.median(wall):.2f} ms | max {1e3 * np.max(wall):.2f} ms | "
              f"CPU median {1e3 * np.median(cpu):.2f} ms | CPU max {1e3 * np.max(cpu):.2f} ms")
        out[label] = dict(wall=float(np.median(wall)), cpu=float(np.median(cpu)), x=x.tolist())
    return out


def compare(args) -> None:
    """Alternate child runs under the other build and this one; medians of the per-step medians, ratios."""
    runs, loads = alternate(__file__, ["--samples", str(args.samples)], args.compare, args.rounds)
    print(f"medians of {args.rounds} alternating rounds, {args.samples} samples each (load average "
          f"{min(loads):.2f} to {max(loads):.2f}, {os.cpu_count()} CPUs); other = {args.compare}")
    print("| case | other wall [ms] | this wall [ms] | ratio | other CPU [ms] | this CPU [ms] | ratio | "
          "final state this - other |")
    print("|---|---|---|---|---|---|---|---|")
    for name in runs["this"][0]["cases"]:
        a = [statistics.median(d["cases"][name][key] for d in runs[lab]) for lab in ("other", "this")
             for key in ("wall", "cpu")]
        dev = np.max(np.abs(np.subtract(runs["this"][0]["cases"][name].get("x", 0.0),
                                        runs["other"][0]["cases"][name].get("x", 0.0))))
        print(f"| {name} | {1e3 * a[0]:.2f} | {1e3 * a[2]:.2f} | {a[2] / a[0]:.3f} | {1e3 * a[1]:.2f} | "
              f"{1e3 * a[3]:.2f} | {a[3] / a[1]:.3f} | {dev:.1e} |")


def horizon_call(arm, ctl, repeats=30):
    """Wall and CPU medians of one exact linearize_horizon call (threads=1) at the reference."""
    X = np.tile(np.asarray(ctl.x_ref), (ctl.K, 1))
    U = np.tile(ctl.u_ref, (ctl.K, 1))
    wall, cpu = [], []
    for _ in range(repeats):
        t1, c1 = time.perf_counter(), time.process_time()
        arm.linearize_horizon(X, U, ctl.dt, "rk4", ctl.m, True, 1, False)
        wall.append(time.perf_counter() - t1)
        cpu.append(time.process_time() - c1)
    return dict(wall=float(np.median(wall)), cpu=float(np.median(cpu)))


def linearisation_alone(arm, ctl, repeats=30):
    K, m = ctl.K, ctl.m
    X = np.tile(np.asarray(ctl.x_ref), (K + 1, 1))
    U = np.tile(ctl.u_ref, (K, 1))
    per = []
    for _ in range(repeats):
        t1 = time.perf_counter()
        for k in range(K):
            arm.rollout(X[k], U[k][None, :], ctl.dt, "rk4", m, True, False)
        per.append(time.perf_counter() - t1)
    line = f"linearisation alone: {K} rollouts from Python median {1e3 * np.median(per):.2f} ms"
    if HORIZON_CALL:
        for threads in (1, 2):
            one = []
            for _ in range(repeats):
                t1 = time.perf_counter()
                arm.linearize_horizon(X[:-1], U, ctl.dt, "rk4", m, True, threads, False)
                one.append(time.perf_counter() - t1)
            line += (f"; one linearize_horizon call, threads={threads}: median {1e3 * np.median(one):.2f} ms "
                     f"(ratio {np.median(one) / np.median(per):.3f})")
    print(line)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=500, help="lockstep samples (500: the first 10 s)")
    ap.add_argument("--no-check", action="store_true", help="timing only (no 20 s check table)")
    ap.add_argument("--compare", metavar="PYTHONPATH", help="the other build's python directory (see above)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds of --compare")
    ap.add_argument("--json", help="(child of --compare) time the controllers alone, write the figures here")
    args = ap.parse_args()
    if args.compare:
        compare(args)
        return
    if args.json:
        load0 = os.getloadavg()[0]
        arm, plant, move, kp, kd, shaper, limits, move_time_zvd, Q = setup()
        cases = alone(arm, plant, move, limits, Q, args.samples)
        kw = dict(horizon=1.0, dt=0.02, Q=Q, R=[10.0, 10.0], goal=move, torque_limit=limits)
        cases["one linearize_horizon call (K = 50, threads=1)"] = horizon_call(arm, fa.NMPC(arm, **kw))
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(dict(cases=cases, load=[load0, os.getloadavg()[0]]), f)
        return
    print(f"load average at start: {os.getloadavg()[0]:.2f}; horizon call in this build: {HORIZON_CALL}")
    arm, plant, move, kp, kd, shaper, limits, move_time_zvd, Q = setup()
    if not args.no_check and HORIZON_CALL:
        check(arm, plant, move, kp, kd, shaper, limits, move_time_zvd, Q)
    ctls = lockstep(arm, plant, move, limits, Q, args.samples)
    if HORIZON_CALL:
        alone(arm, plant, move, limits, Q, min(args.samples, 250))
    linearisation_alone(arm, ctls[-1][1])
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

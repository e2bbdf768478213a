#!/usr/bin/env python3
"""flexarm against what a user would write without it: the same assumed-mode
model (docs/theory.md) in plain NumPy/SciPy, integrated by scipy.integrate.solve_ivp.

The baseline (class NumpyArm below) is written from docs/theory.md alone, the way a
careful user would: mode shapes from scipy.optimize.brentq on the frequency
equation (§5) with the 2×2 tip system's null space for (A, B); the mass
matrix by Gauss–Legendre quadrature of the kinematic Jacobians (§3, §4); the
Coriolis/centrifugal vector h by the Christoffel formula with ∂M/∂q from
central differences of M; q̈ = M⁻¹(Bτ − h − Kq); solve_ivp (RK45) over each
smooth piece of the bang-bang torques. It does not call flexarm for physics.

One run of this script:
1. checks the baseline against flexarm: M(q), h(q, q̇) and q̈ at random
   states, and the whole 2 s trajectory against a tight flexarm reference
   (dopri5, rtol = 1e-12), to the tolerances printed;
2. times, in the same process, the 2 s two-link bang-bang simulation:
   the baseline solve_ivp (one run: it takes a minute or more) against
   flexarm.simulate at equal accuracy — dopri5 at the baseline's tolerances,
   and rk4 at the largest step of a ladder (2e-3 … 1e-5 s) whose error is at
   most the baseline's — and rk4 at dt = 1e-5 (the benchmark case, far more
   accurate than needed), medians of repeats; prints each one's error
   against the reference and the speed ratios;
3. measures the per-call cost of arm.forward_dynamics from Python (timeit,
   median of repeats) against the C++ figure (flexarm-bench's
   forward_dynamics/2/2 when the executable is found, else simulate's time
   per right-hand-side evaluation).

Usage: PYTHONPATH=build/python python3 bench/compare.py [--bench build/bench/flexarm-bench]
       [--rtol 1e-8] [--repeats 5] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np
import scipy
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import flexarm

# The arm of bench_simulate.cpp (De Luca & Siciliano 1991 parameters), 2 modes per link.
LENGTH, RHO, EI, MODES = 0.5, 0.2, 1.0, 2
HUBS = [(0.0, 0.1), (1.0, 0.1)]  # (mass, inertia)
PAYLOAD = (0.1, 0.0005)
AMPLITUDES = (1.0, 0.2)  # bang-bang: +a on [0, 0.5), −a on [0.5, 1), 0 after
T_END, DT = 2.0, 1e-5


def flexarm_arm() -> flexarm.Arm:
    link = flexarm.Link(LENGTH, RHO, EI, modes=MODES)
    return flexarm.Arm([link, link], [flexarm.Hub(m, j) for m, j in HUBS], flexarm.Payload(*PAYLOAD))


def flexarm_torques():
    return [flexarm.BangBang(a, 0.5, 1.0) for a in AMPLITUDES]


# ---------------------------------------------------------------------------
# The baseline: plain NumPy/SciPy from docs/theory.md
# ---------------------------------------------------------------------------


class BeamModes:
    """Modes of a clamped beam with tip mass ML and tip inertia JL (docs/theory.md §5)."""

    def __init__(self, l, rho, EI, count, ML, JL, quad_points=24):
        self.l, self.rho, self.EI, self.ML, self.JL = l, rho, EI, ML, JL
        mu, eta = ML / (rho * l), JL / (rho * l ** 3)

        def f(lam):  # frequency equation divided by cosh(λ)
            c, s, ch, sh = np.cos(lam), np.sin(lam), np.cosh(lam), np.sinh(lam)
            return (1.0 / ch + c - mu * lam * (s - c * np.tanh(lam)) - eta * lam ** 3 * (s + c * np.tanh(lam))
                    + mu * eta * lam ** 4 * (1.0 / ch - c))

        roots, grid = [], np.linspace(1e-3, 4.0 * (count + 2), 4000 * (count + 2))
        vals = f(grid)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
            if fa * fb < 0.0:
                roots.append(brentq(f, a, b, xtol=1e-15, rtol=1e-15))
                if len(roots) == count:
                    break
        self.lam = np.array(roots)
        self.beta = self.lam / l
        self.omega = self.lam ** 2 * np.sqrt(EI / (rho * l ** 4))
        # Coefficients (A, B) from the null space of the 2×2 tip system.
        self.coef = []
        for b, w in zip(self.beta, self.omega):
            kJ, kM = w ** 2 * JL / EI, w ** 2 * ML / EI
            basis = self._basis(b, np.array([l]))  # (4 derivatives, 2 functions, 1)
            rows = np.array([basis[2, :, 0] - kJ * basis[1, :, 0], basis[3, :, 0] + kM * basis[0, :, 0]])
            A, B = np.linalg.svd(rows)[2][-1]
            self.coef.append(np.array([A, B]))
        # Unit modal mass with respect to beam plus tip body; φ(l) > 0.
        xg, wg = np.polynomial.legendre.leggauss(quad_points)
        self.xq, self.wq = 0.5 * l * (xg + 1.0), 0.5 * l * wg
        for j in range(count):
            phi, dphi = self.shape(j, self.xq), self.shape(j, np.array([l]), 1)[0]
            tip = self.shape(j, np.array([l]))[0]
            m = rho * np.sum(self.wq * phi ** 2) + ML * tip ** 2 + JL * dphi ** 2
            self.coef[j] = self.coef[j] / np.sqrt(m) * np.sign(tip)
        self.phi_q = np.array([self.shape(j, self.xq) for j in range(count)])  # (m, G)
        self.tip = np.array([self.shape(j, np.array([l]))[0] for j in range(count)])
        self.tip_slope = np.array([self.shape(j, np.array([l]), 1)[0] for j in range(count)])

    @staticmethod
    def _basis(b, x):
        """Derivatives 0..3 of (cos βx − cosh βx, sin βx − sinh βx): (4, 2, len(x))."""
        c, s, ch, sh = np.cos(b * x), np.sin(b * x), np.cosh(b * x), np.sinh(b * x)
        return np.array([
            [c - ch, s - sh],
            [b * (-s - sh), b * (c - ch)],
            [b ** 2 * (-c - ch), b ** 2 * (-s - sh)],
            [b ** 3 * (s - sh), b ** 3 * (-c - ch)],
        ])

    def shape(self, j, x, derivative=0):
        return self.coef[j] @ self._basis(self.beta[j], x)[derivative]


class NumpyArm:
    """The two-link arm: M(q) by quadrature, h by the Christoffel formula."""

    def __init__(self):
        n = 2
        self.n, self.m = n, MODES
        self.N = n + n * MODES
        mp, Jp = PAYLOAD
        # Tip bodies (docs/theory.md §5 defaults): link 0 sees hub 1, link 1 and the payload.
        ML0 = HUBS[1][0] + RHO * LENGTH + mp
        JL0 = HUBS[1][1] + RHO * LENGTH ** 3 / 3.0 + mp * LENGTH ** 2 + Jp
        self.modes = [BeamModes(LENGTH, RHO, EI, MODES, ML0, JL0), BeamModes(LENGTH, RHO, EI, MODES, mp, Jp)]
        self.K = np.diag(np.concatenate([np.zeros(n), *[md.omega ** 2 for md in self.modes]]))

    def _idx(self, i):
        return slice(self.n + i * self.m, self.n + (i + 1) * self.m)

    def mass_matrix(self, q):
        N = self.N
        M = np.zeros((N, N))
        r, Jr = np.zeros(2), np.zeros((2, N))
        alpha, Ja = 0.0, np.zeros(N)
        for i, md in enumerate(self.modes):
            alpha += q[i]
            Ja = Ja.copy()
            Ja[i] += 1.0
            hub_m, hub_J = HUBS[i]
            if i > 0:
                M += hub_m * Jr.T @ Jr
            M += hub_J * np.outer(Ja, Ja)
            d = q[self._idx(i)]
            R = np.array([[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]])
            # Quadrature points of the link: p = r + R [x, w(x)].
            local = np.stack([md.xq, d @ md.phi_q], axis=1)  # (G, 2)
            off = local @ R.T
            perp = np.stack([-off[:, 1], off[:, 0]], axis=1)  # ∂(R v)/∂α
            Jp = Jr[None] + perp[:, :, None] * Ja[None, None, :]
            Jp[:, :, self._idx(i)] += R[:, 1][None, :, None] * md.phi_q.T[:, None, :]
            Jw = (Jp * np.sqrt(RHO * md.wq)[:, None, None]).reshape(-1, N)
            M += Jw.T @ Jw  # ∫ ρ Jpᵀ Jp dx by quadrature
            # Tip of the link: the next joint.
            tip_local = np.array([LENGTH, d @ md.tip])
            tip_off = R @ tip_local
            Jr_next = Jr + np.outer([-tip_off[1], tip_off[0]], Ja)
            Jr_next[:, self._idx(i)] += np.outer(R[:, 1], md.tip)
            r, Jr = r + tip_off, Jr_next
            # The next frame turns with the tip slope.
            alpha += d @ md.tip_slope
            Ja = Ja.copy()
            Ja[self._idx(i)] += md.tip_slope
        mp, Jp_ = PAYLOAD
        M += mp * Jr.T @ Jr + Jp_ * np.outer(Ja, Ja)
        return M

    def coriolis(self, q, qd, eps=1e-6):
        N = self.N
        dM = np.empty((N, N, N))  # dM[b] = ∂M/∂q_b
        for b in range(N):
            e = np.zeros(N)
            e[b] = eps
            dM[b] = (self.mass_matrix(q + e) - self.mass_matrix(q - e)) / (2.0 * eps)
        return np.einsum("bka,a,b->k", dM, qd, qd) - 0.5 * np.einsum("kab,a,b->k", dM, qd, qd)

    def forward_dynamics(self, q, qd, tau):
        f = -self.coriolis(q, qd) - self.K @ q
        f[: self.n] += tau
        return np.linalg.solve(self.mass_matrix(q), f)

    def simulate(self, t_end, t_eval, rtol, atol):
        """solve_ivp (RK45) over each smooth piece of the bang-bang torques."""
        N = self.N
        pieces = [(0.0, 0.5, np.array(AMPLITUDES)), (0.5, 1.0, -np.array(AMPLITUDES)), (1.0, t_end, np.zeros(2))]
        y = np.zeros(2 * N)
        ts, ys, evals = [], [], 0
        for a, b, tau in pieces:
            rhs = lambda t, x, tau=tau: np.concatenate([x[N:], self.forward_dynamics(x[:N], x[N:], tau)])
            last = b >= t_end
            te = t_eval[(t_eval >= a) & ((t_eval <= b) if last else (t_eval < b))]
            te = np.append(te, b) if not last else te  # the state at b starts the next piece
            sol = solve_ivp(rhs, (a, b), y, method="RK45", t_eval=te, rtol=rtol, atol=atol)
            if not sol.success:
                raise RuntimeError(sol.message)
            keep = slice(None) if last else slice(0, -1)
            ts.append(sol.t[keep])
            ys.append(sol.y.T[keep])
            evals += sol.nfev
            y = sol.y[:, -1]
        return np.concatenate(ts), np.concatenate(ys), evals


# ---------------------------------------------------------------------------


WALL = {}  # median wall-clock time of each timed run, by label


def median_time(fn, repeats, label=None):
    """Median, min and max CPU time of the process (the runs are single-threaded; CPU time
    is what a shared machine disturbs least) over `repeats` runs, and the last result."""
    times, walls = [], []
    for _ in range(repeats):
        w0, t0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
        walls.append(time.perf_counter() - w0)
    if label:
        WALL[label] = float(np.median(walls))
    return float(np.median(times)), float(np.min(times)), float(np.max(times)), out


def cpp_forward_dynamics_ns(bench: str | None):
    if not bench or not Path(bench).exists():
        return None
    try:
        out = subprocess.run([bench, "--benchmark_filter=^forward_dynamics/2/2$", "--benchmark_repetitions=5",
                              "--benchmark_report_aggregates_only=true", "--benchmark_format=json"],
                             capture_output=True, text=True, check=True, timeout=300).stdout
        for b in json.loads(out)["benchmarks"]:
            if b.get("aggregate_name") == "median":
                scale = {"ns": 1.0, "us": 1e3, "ms": 1e6}[b["time_unit"]]
                return b["cpu_time"] * scale
    except (subprocess.SubprocessError, OSError, ValueError, KeyError):
        return None
    return None


# Long by design: the script's three steps of the module docstring in order, each timing in the
# same process and printing its part of the report.
def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    default_bench = next((str(p) for p in (Path("build-bench/bench/flexarm-bench"), Path("build/cpp/bench/flexarm-bench"))
                          if p.exists()), shutil.which("flexarm-bench"))
    ap.add_argument("--bench", default=default_bench, help="flexarm-bench executable for the C++ per-call figure")
    ap.add_argument("--rtol", type=float, default=1e-8, help="solve_ivp rtol of the timed baseline run")
    ap.add_argument("--atol", type=float, default=1e-10, help="solve_ivp atol of the timed baseline run")
    ap.add_argument("--repeats", type=int, default=5, help="repetitions of the flexarm timings (median)")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args()

    print(f"flexarm {flexarm.__version__}, NumPy {np.__version__}, SciPy {scipy.__version__}, "
          f"Python {platform.python_version()}")
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start")
    arm, base = flexarm_arm(), NumpyArm()
    rng = np.random.default_rng(7)

    # 1. Same model?
    errs = {"modes": 0.0, "M": 0.0, "h": 0.0, "qdd": 0.0}
    for i in range(2):
        errs["modes"] = max(errs["modes"], np.max(np.abs(base.modes[i].omega - arm.modes(i).omega) / arm.modes(i).omega))
    for _ in range(5):
        q, qd, tau = rng.normal(0, 0.3, 6), rng.normal(0, 1.0, 6), rng.normal(0, 0.5, 2)
        q[2:] *= 0.02
        M = arm.mass_matrix(q)
        errs["M"] = max(errs["M"], np.max(np.abs(base.mass_matrix(q) - M)) / np.max(np.abs(M)))
        h = arm.coriolis_centrifugal(q, qd)
        errs["h"] = max(errs["h"], np.max(np.abs(base.coriolis(q, qd) - h)) / np.max(np.abs(h)))
        a = arm.forward_dynamics(q, qd, tau)
        errs["qdd"] = max(errs["qdd"], np.max(np.abs(base.forward_dynamics(q, qd, tau) - a)) / np.max(np.abs(a)))
    print("\n1. baseline vs flexarm at random states (max relative difference):")
    print("   " + ", ".join(f"{k} {v:.1e}" for k, v in errs.items()))
    assert errs["modes"] < 1e-10 and errs["M"] < 1e-10, errs
    assert errs["h"] < 1e-6 and errs["qdd"] < 1e-6, errs  # h: central differences of M

    t_out = np.round(np.arange(0.0, T_END + 1e-9, 0.01), 12)
    every = int(round(0.01 / DT))
    ref = flexarm.simulate(arm, flexarm_torques(), T_END, 0.01, method="dopri5", rtol=1e-12, atol=1e-14)
    scale = np.max(np.abs(ref.q), axis=0)

    def q_error(q):  # max over time of the error, relative to each coordinate's range, max over coordinates
        return float(np.max(np.max(np.abs(q - ref.q), axis=0) / scale))

    # 2. Timing, same process.
    load0 = os.getloadavg()[0]
    tf, tf_min, tf_max, tr = median_time(
        lambda: flexarm.simulate(arm, flexarm_torques(), T_END, DT, record_every=every), args.repeats, "rk4")
    td, td_min, td_max, trd = median_time(
        lambda: flexarm.simulate(arm, flexarm_torques(), T_END, 0.01, method="dopri5", rtol=args.rtol,
                                 atol=args.atol), args.repeats, "dopri5")
    tb, _, _, (tb_t, tb_y, tb_evals) = median_time(lambda: base.simulate(T_END, t_out, args.rtol, args.atol), 1,
                                                   "baseline")
    load1 = os.getloadavg()[0]
    assert np.allclose(tb_t, ref.t, atol=1e-12, rtol=0)
    e_rk4, e_dp, e_base = q_error(tr.q), q_error(trd.q), q_error(tb_y[:, :6])
    print(f"\n2. 2 s two-link bang-bang simulation, CPU time (errors in q vs flexarm dopri5 rtol 1e-12, "
          f"relative to each coordinate's range):")
    print(f"   flexarm rk4 dt=1e-5     {tf * 1e3:9.1f} ms (median of {args.repeats}; {tf_min * 1e3:.1f}..{tf_max * 1e3:.1f})"
          f"  {tr.metadata['steps'] / tf:,.0f} steps/s   error {e_rk4:.1e}")
    print(f"   flexarm dopri5 rtol={args.rtol:g} {td * 1e3:9.1f} ms (median of {args.repeats})"
          f"  {trd.metadata['evaluations']} evaluations   error {e_dp:.1e}")
    print(f"   baseline solve_ivp RK45 rtol={args.rtol:g} {tb:9.2f} s (one run)  {tb_evals} evaluations"
          f"  ({tb / tb_evals * 1e6:.0f} µs each)   error {e_base:.1e}")
    print(f"   baseline agrees with the flexarm reference to {e_base:.1e} (stated tolerance 1e-5)")
    assert e_base < 1e-5, e_base
    # flexarm rk4 at the largest step of a ladder that is at least as accurate as the baseline.
    for dt_eq in (2e-3, 1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 2e-5, 1e-5):
        probe = flexarm.simulate(arm, flexarm_torques(), T_END, dt_eq, record_every=int(round(0.01 / dt_eq)))
        if q_error(probe.q) <= e_base:
            break
    te, te_min, te_max, tre = median_time(
        lambda: flexarm.simulate(arm, flexarm_torques(), T_END, dt_eq, record_every=int(round(0.01 / dt_eq))),
        args.repeats, "rk4_equal")
    e_eq = q_error(tre.q)
    print(f"   flexarm rk4 dt={dt_eq:g} (largest step of the ladder at least as accurate as the baseline) "
          f"{te * 1e3:9.2f} ms (median of {args.repeats})   error {e_eq:.1e}")
    print(f"   ratio baseline / flexarm, equal accuracy, dopri5 at the same tolerances: {tb / td:,.0f}x")
    print(f"   ratio baseline / flexarm, equal accuracy, rk4 at dt={dt_eq:g}: {tb / te:,.0f}x")
    print(f"   ratio baseline / flexarm rk4 dt=1e-5 (the benchmark case: {tr.metadata['evaluations'] / tb_evals:.0f}x "
          f"the evaluations, error {e_rk4:.0e} vs {e_base:.0e}): {tb / tf:,.0f}x")
    print(f"   (CPU times of the process; wall-clock medians: " +
          ", ".join(f"{k} {v:.3g} s" for k, v in WALL.items()) + f"; wall-clock ratio baseline / rk4 dt=1e-5 "
          f"{WALL['baseline'] / WALL['rk4']:,.0f}x)")
    print(f"   load average {load0:.2f} -> {load1:.2f} during the timings")

    # 3. Per-call overhead from Python.
    q, qd, tau = np.full(6, 0.01), np.full(6, 0.1), np.full(2, 0.5)
    number = 20000
    per_call = [t / number for t in timeit.repeat(lambda: arm.forward_dynamics(q, qd, tau), number=number, repeat=7)]
    py_ns = float(np.median(per_call)) * 1e9
    cpp_ns = cpp_forward_dynamics_ns(args.bench)
    source = "flexarm-bench forward_dynamics/2/2, median of 5"
    if cpp_ns is None:
        cpp_ns = tf / tr.metadata["evaluations"] * 1e9
        source = "simulate time / evaluations (flexarm-bench not found)"
    base_call = timeit.repeat(lambda: base.forward_dynamics(q, qd, tau), number=200, repeat=5)
    base_ns = float(np.median(base_call)) / 200 * 1e9
    print("\n3. forward dynamics, one call (two-link, N = 6):")
    print(f"   from Python arm.forward_dynamics: {py_ns:8.0f} ns (median of 7 × {number})")
    print(f"   C++ ({source}): {cpp_ns:8.0f} ns -> Python overhead {py_ns - cpp_ns:.0f} ns, ratio {py_ns / cpp_ns:.1f}x")
    print(f"   baseline NumPy forward_dynamics: {base_ns / 1e3:8.0f} µs")

    figures = dict(date=time.strftime("%Y-%m-%d %H:%M"), load_start=load0, load_end=load1, cpus=os.cpu_count(),
                   model_errors=errs, flexarm_rk4_s=tf, flexarm_rk4_steps_per_s=tr.metadata["steps"] / tf,
                   flexarm_dopri5_s=td, baseline_s=tb, baseline_evaluations=tb_evals,
                   error_rk4=e_rk4, error_dopri5=e_dp, error_baseline=e_base,
                   ratio_rk4=tb / tf, ratio_dopri5=tb / td, rk4_equal_dt=dt_eq, rk4_equal_s=te, error_rk4_equal=e_eq,
                   ratio_rk4_equal=tb / te, python_forward_dynamics_ns=py_ns,
                   cpp_forward_dynamics_ns=cpp_ns, cpp_source=source, baseline_forward_dynamics_ns=base_ns, wall_s=WALL)
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    goal = 300
    best = min(td, te)
    print(f"\ngoal: flexarm >= {goal}x faster than the baseline on the 2 s simulation at equal accuracy: "
          f"{'met' if tb / best >= goal else 'NOT met'} ({tb / best:,.0f}x; rk4 at dt = 1e-5: {tb / tf:,.0f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

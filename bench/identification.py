"""Identification benchmark and studies (docs/identification.md).

    PYTHONPATH=build/dev/python python bench/identification.py [--seeds 20] [--quick]

1. Regressor cost: Arm.regressor against one Arm.inverse_dynamics, same arm, same states, same
   process (both through the Python binding; the C++ ratio is BM_Regressor against
   BM_RegressorBaselineInverseDynamics in flexarm-bench).
2. Speed: five parameters (both EI scales, payload mass, hub 1's inertia, the first modal damping
   of link 0) from 10 s of data at 1 kHz (De Luca–Siciliano arm, multisine torques, encoders 1e-4
   rad, tip sensors 1 % of range), wall time of flexarm.identify.
3. Seed study: the same experiment (4 s at 500 Hz) over --seeds noise seeds: per parameter the
   empirical spread against the mean reported σ (criterion: within a factor 1.5) and the share of
   seeds whose 3σ interval covers the truth (criterion: at least 90 %).
4. Model mismatch: data simulated with 8 modes per link, fitted with the 2-mode model: what the
   fitted parameters absorb.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))

import flexarm  # noqa: E402
from flexarm import Arm, Link  # noqa: E402
from flexarm.identification import IdentifiabilityWarning, identify, multisine, simulate_measurements  # noqa: E402

NAMES = ["links[0].rigidity_scale", "links[1].rigidity_scale", "payload.mass", "hubs[1].inertia",
         "links[0].modal_damping[0]"]


def truth_arm(modes: int = 2) -> Arm:
    arm = flexarm.Arm.from_toml("deluca-siciliano-1991")
    links = [Link(l.length, l.mass_per_length, l.flexural_rigidity, modes, [0.02] + [0.01] * (modes - 1))
             for l in arm.links]
    return Arm(links, arm.hubs, arm.payload, tuple(arm.gravity))


def experiment(arm, seed, duration, rate, substeps=None):
    t, tau = multisine(duration, rate, (0.3, 12.0), [0.01, 0.002])
    signals = ["theta[0]", "theta[1]", "tip[0]", "tip[1]"]
    clean = simulate_measurements(arm, t, tau, signals, {s: 0.0 for s in signals}, substeps=substeps)
    noise = {s: (1e-4 if s.startswith("theta") else 0.01 * float(np.ptp(clean.signals[s]))) for s in signals}
    return simulate_measurements(arm, t, tau, signals, noise, seed=seed, substeps=substeps)


def start_values(arm):
    pi = dict(zip(arm.parameter_names(), arm.parameters()))
    return [0.85, 1.15, 0.12, 0.09, 1.5 * pi[NAMES[4]]]


def best_time(fn, repeats=5):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def regressor_cost():
    arm = truth_arm()
    rng = np.random.default_rng(0)
    states = [(rng.normal(0, 0.3, arm.dof), rng.normal(0, 1, arm.dof), rng.normal(0, 1, arm.dof)) for _ in range(2000)]
    t_id = best_time(lambda: [arm.inverse_dynamics(*s) for s in states])
    t_y = best_time(lambda: [arm.regressor(*s) for s in states])
    print(f"1. regressor cost (2000 states, Python calls): inverse dynamics {t_id / 2000 * 1e6:.2f} µs, "
          f"regressor {t_y / 2000 * 1e6:.2f} µs, ratio {t_y / t_id:.2f} (P = {len(arm.parameters())})")


def speed():
    arm = truth_arm()
    data = experiment(arm, 1, 10.0, 1000.0)
    t0 = time.perf_counter()
    res = identify(arm, data, NAMES, start=start_values(arm))
    wall = time.perf_counter() - t0
    print(f"2. five parameters from 10 s at 1 kHz ({data.times.size} samples, 4 signals): {wall:.1f} s wall, "
          f"{res.stages[-1]['simulations']} simulations of {res.stages[-1]['substeps']} RK4 substeps per sample")
    print("   " + res.summary().replace("\n", "\n   "))


def seed_study(seeds: int):
    arm = truth_arm()
    truth = np.array([1.0, 1.0, 0.1, 0.1, dict(zip(arm.parameter_names(), arm.parameters()))[NAMES[4]]])
    est, sig = [], []
    t0 = time.perf_counter()
    for seed in range(seeds):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentifiabilityWarning)
            res = identify(arm, experiment(arm, 100 + seed, 4.0, 500.0), NAMES, start=start_values(arm))
        est.append(res.values)
        sig.append(res.std)
    est, sig = np.array(est), np.array(sig)
    print(f"3. seed study: {seeds} seeds, 4 s at 500 Hz each ({time.perf_counter() - t0:.0f} s)")
    print(f"   {'parameter':<28s} {'truth':>10s} {'mean est':>10s} {'spread':>10s} {'mean σ':>10s} "
          f"{'spread/σ':>9s} {'3σ cover':>9s}")
    ok = True
    for k, name in enumerate(NAMES):
        spread = np.std(est[:, k], ddof=1)
        ratio = spread / sig[:, k].mean()
        cover = np.mean(np.abs(est[:, k] - truth[k]) <= 3 * sig[:, k])
        ok &= (1 / 1.5 <= ratio <= 1.5) and cover >= 0.9
        print(f"   {name:<28s} {truth[k]:10.5g} {est[:, k].mean():10.5g} {spread:10.3g} {sig[:, k].mean():10.3g} "
              f"{ratio:9.2f} {cover:9.0%}")
    print(f"   criteria (spread within 1.5x of σ, 3σ coverage >= 90 %): {'met' if ok else 'NOT met'}")


def mismatch():
    fine = truth_arm(8)
    data = experiment(fine, 7, 4.0, 500.0, substeps=None)
    model = truth_arm(2)
    names = NAMES + ["links[1].modal_damping[0]", "links[0].density_scale", "links[1].density_scale"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentifiabilityWarning)
        res = identify(model, data, names[:5], start=start_values(model))
    print("4. model mismatch: data with 8 modes per link, fitted with 2")
    print("   " + res.summary().replace("\n", "\n   "))
    f8 = [fine.modes(i).frequency_hz[0] for i in range(2)]
    f2 = [res.arm.modes(i).frequency_hz[0] for i in range(2)]
    print(f"   first mode of links 0, 1 [Hz]: 8-mode truth {f8[0]:.4f}, {f8[1]:.4f}; fitted 2-mode {f2[0]:.4f}, {f2[1]:.4f}")
    fa_true = fine.natural_frequencies(joints="free")[:4]
    fa_fit = res.arm.natural_frequencies(joints="free")[:4]
    print(f"   arm frequencies, joints free [Hz]: truth {np.round(fa_true, 4)}, fitted {np.round(fa_fit, 4)}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--quick", action="store_true", help="skip the seed study")
    a = p.parse_args()
    regressor_cost()
    speed()
    if not a.quick:
        seed_study(a.seeds)
    mismatch()


if __name__ == "__main__":
    main()

"""Tolerance-driven runs of a fixed-step loop driven from Python (docs/theory.md §11.1).

The pair form of the C++ tolerance mode of :func:`flexarm.simulate`
(cpp/src/tolerance.cpp, which climbs with triples and the observed order), for
loops that have no C++ driver (:func:`flexarm.track`): runs at h = H/k (H the output spacing) compared on the output times give
Richardson's estimate of the finer run's global error per signal,
(y_f − y_c)/(r^p − 1) with r = k_f/k_c, relative to max(range, floor); the pair
is refined (predicting the k that meets half the tolerance) until the estimate
meets the tolerance and the coarser run is within 5 % (asymptotic range).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from . import _core

MAX_STEPS = 20_000_000  # the C++ tolerance_max_steps


def check_tolerance(tolerance) -> float:
    try:
        tol = float(tolerance)
    except (TypeError, ValueError):
        tol = float("nan")
    if not (_core.minimum_tolerance <= tol < 1.0):
        raise ValueError(f"tolerance = {tolerance!r} is invalid: expected a relative accuracy in "
                         f"[{_core.minimum_tolerance:g}, 1), e.g. 1e-3 (0.1 % of each signal's range); below "
                         f"{_core.minimum_tolerance:g} the round-off of a long run is as large as the target")
    return tol


def estimate(coarse: dict, fine: dict, kc: int, kf: int, order: int, floors: dict, t: np.ndarray) -> dict:
    """Per signal: (relative estimate, time of the largest difference, scale); and the pair's worst."""
    factor = 1.0 / ((kf / kc) ** order - 1.0)
    out, worst, coarse_rel = {}, ("", 0.0), 0.0
    for name, yf in fine.items():
        diff = np.abs(yf - coarse[name])
        at = int(np.argmax(diff))
        scale = max(float(np.ptp(yf)), floors[name])
        rel = factor * float(diff[at]) / scale
        out[name] = (rel, float(t[at]), scale)
        coarse_rel = max(coarse_rel, float(diff[at]) / scale)
        if not rel <= worst[1]:
            worst = (name, rel)
    return {"signals": out, "worst": worst, "coarse": coarse_rel}


def drive(run: Callable[[int], tuple[object, dict, np.ndarray]], k0: int, intervals: int, tolerance: float,
          order: int, floors: dict, what: str):
    """run(k) -> (result, {signal: samples}, t); returns (result, estimate, the k of every run)."""
    ks: list[int] = []

    def do(k: int):
        if k * intervals > MAX_STEPS:
            raise ValueError(f"tolerance = {tolerance:g} cannot be reached with {what}: " + (
                f"the error estimate of {est['worst'][0]} is {est['worst'][1]:.3g} of its range at t = "
                f"{est['signals'][est['worst'][0]][1]:.4g} s, and " if est else "") +
                f"the step needed would take more than {MAX_STEPS} steps; use a larger tolerance or a fixed dt")
        ks.append(k)
        return run(k)

    est = None
    kc, kf = k0, max(k0 + 1, math.ceil(1.5 * k0))
    c, f = do(kc), do(kf)
    while True:
        est = estimate(c[1], f[1], kc, kf, order, floors, f[2])
        worst = est["worst"][1]
        if est["coarse"] <= 0.05 and worst <= tolerance:
            return f[0], est, ks
        target = 2 * kf
        if math.isfinite(worst) and worst > 0.5 * tolerance:
            target = max(kf + 1, math.ceil(kf * (worst / (0.5 * tolerance)) ** (1.0 / order)))
        if target * intervals > MAX_STEPS:
            do(target)  # raises with the estimate
        if target <= 2.5 * kf:
            c, kc = f, kf
        else:
            kc = max(kf, (target + 1) // 2)
            c = do(kc)
            target = max(target, kc + 1)
        kf = target
        f = do(kf)

"""Tolerance-driven runs of a fixed-step loop driven from Python (docs/theory.md §11.1).

The climb of the C++ tolerance mode of :func:`flexarm.simulate` (triples of runs
at h = H/k, H the output spacing, compared on the output times; the observed
order; Richardson's estimate of the finest run's global error per signal,
relative to max(range, floor)), for loops driven from Python
(:func:`flexarm.track`): the runs are Python's, the climb and the estimate are
flexarm._core.climb_to_tolerance, the same code as simulate's.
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


def drive(run: Callable[[int], tuple[object, dict, np.ndarray]], k0: int, intervals: int, tolerance: float,
          order: int, floors: dict, what: str, output_dt: float):
    """run(k) -> (result, {signal: samples}, t) of a run at output_dt/k; returns (the result whose error
    is estimated, {"signals": {name: (relative estimate, time, scale)}, "worst": (name, estimate)},
    the k of every run). The climb is the C++ tolerance mode's own (flexarm._core.climb_to_tolerance)."""
    names = list(floors)
    kept: dict[int, object] = {}

    def one(k: int):
        result, signals, t = run(int(k))
        kept[int(k)] = result
        while len(kept) > 3:  # the climb returns one of its last two runs
            kept.pop(next(iter(kept)))
        return np.asarray(t, dtype=float), np.column_stack([np.asarray(signals[n], dtype=float) for n in names])

    k, rel, at, scale, ks = _core.climb_to_tolerance(
        one, int(k0), int(order), float(tolerance), np.array([floors[n] for n in names], dtype=float), names,
        float(output_dt), int(intervals), MAX_STEPS, what)
    signals = {n: (float(rel[i]), float(at[i]), float(scale[i])) for i, n in enumerate(names)}
    worst = max(signals, key=lambda n: (math.isnan(signals[n][0]), signals[n][0]))
    return kept[int(k)], {"signals": signals, "worst": (worst, signals[worst][0])}, [int(x) for x in ks]

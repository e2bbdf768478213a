"""The tip paths of tip_inverse_dynamics: a TaskPath or a table of points as a function of time
with its derivatives, held at its end points outside it, and the small C⁴ excursions after the
path that cancel oscillatory zero dynamics (docs/theory.md §20, §21.8)."""

from __future__ import annotations

import numpy as np


def _path_function(path, continuity=2):
    """(t0, t1, f(t, order=2) → (p, ṗ, …, p⁽ᵒʳᵈᵉʳ⁾) each (K, 2)) of a TaskPath or a (times, points)
    table (a quintic spline at rest at both ends; degree 9 with four derivatives zero at the ends for
    continuity 4), held at the end points outside [t0, t1]. A TaskPath below `continuity` is refused."""
    from ..trajectories import TaskPath

    if isinstance(path, TaskPath):
        t0, t1 = path.start_time, path.end_time
        if path.continuity < continuity:
            raise ValueError(f"path is invalid: its time_scaling {path.time_scaling!r} makes it C{path.continuity}, and "
                             f"the motor torques of elastic joints need a C{continuity} path (the link torques' "
                             "second derivatives, docs/theory.md §21.8); use time_scaling='nonic'")

        def f(t, order=2):
            t = np.atleast_1d(np.asarray(t, dtype=float))
            tc = np.clip(t, t0, t1)
            ders = list(path.evaluate(tc)) if order <= 2 else path.derivatives(tc, order)
            out = (t < t0) | (t > t1)
            for d in ders[1:order + 1]:
                d[out] = 0.0
            return tuple(ders[:order + 1])

        return t0, t1, f
    try:
        times, points = path
        times = np.asarray(times, dtype=float)
        points = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"path = {path!r} is invalid: expected a flexarm.TaskPath or a (times, points) table") from None
    if times.ndim != 1 or times.size < 2 or points.shape != (times.size, 2) or not np.all(np.isfinite(points)):
        raise ValueError(f"path is invalid: expected times (K,) and finite points (K, 2), got shapes {times.shape} "
                         f"and {points.shape}")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise ValueError("path times are invalid: expected finite, strictly increasing times [s]")
    from scipy.interpolate import make_interp_spline

    if times.size < 6:
        raise ValueError("path is invalid: a table needs at least 6 points for its quintic (C⁴) spline")
    # rest at both ends up to the second derivative (quintic); through elastic joints up to the fourth
    # (degree 9), so that the path stays C⁴ where it is held at its end points
    k = 5 if continuity <= 2 else 9
    rest = [(j, np.zeros(2)) for j in range(1, (k + 1) // 2)]
    spl = make_interp_spline(times, points, k=k, bc_type=(rest, rest))
    t0, t1 = float(times[0]), float(times[-1])

    def f(t, order=2):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(t, t0, t1)
        ders = [spl(tc)] + [spl(tc, j) for j in range(1, order + 1)]
        out = (t < t0) | (t > t1)
        for d in ders[1:]:
            d[out] = 0.0
        return tuple(ders)

    return t0, t1, f


class _Bump:
    """Small tip excursions after the path that cancel the oscillatory part of the zero dynamics:
    Σ_j c_j b_j(s) d on [t1, t1 + T] (s = (t − t1)/T), b_j = s⁵(1−s)⁵ P_j(2s − 1) / max (P_j the
    Legendre polynomials), along the direction d; zero with four derivatives at both ends (C⁴)."""

    def __init__(self, t1, T, count, direction):
        from numpy.polynomial import Legendre, Polynomial

        self.t1, self.T, self.d = t1, T, np.asarray(direction, dtype=float)
        base = Polynomial([0, 0, 0, 0, 0, 1]) * Polynomial([1, -1]) ** 5
        self.polys = []
        for j in range(count):
            pj = base * Legendre.basis(j, domain=[0, 1]).convert(kind=Polynomial)
            ss = np.linspace(0, 1, 2001)
            self.polys.append(pj / np.max(np.abs(pj(ss))))

    def __call__(self, t, c, order=2):
        """(p, v, a, …) offsets (K, 2) at times t for coefficients c [m], derivatives up to `order`."""
        s = (np.asarray(t, dtype=float) - self.t1) / self.T
        inside = (s > 0) & (s < 1)
        out = []
        for k in range(order + 1):
            val = sum(cj * np.where(inside, pj.deriv(k)(s) if k else pj(s), 0.0) for cj, pj in zip(c, self.polys))
            out.append(np.outer(np.atleast_1d(val) / self.T**k, self.d) if len(c) else np.zeros((np.size(t), 2)))
        return out

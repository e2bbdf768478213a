"""Commanded motions: task-space paths, time scalings and their joint motion.

A task-space path is a polyline of end-effector points visited at given
times; the end effector moves along each straight segment with a
rest-to-rest time scaling s(t) ("cubic", "quintic", "nonic" or "trapezoidal"
velocity), so it stops at every via point. "nonic" (degree 9, its first four
derivatives zero at both ends) makes the path C⁴: what a tip path through
elastic joints needs (docs/theory.md §21.8). :func:`joint_trajectory_from_path`
turns a path into a :class:`JointTrajectory` by the C++ inverse kinematics of
the rigid arm (analytic for two links, damped least squares for n links).

Exactness. ``flexarm.track(arm, trajectory, dt)`` evaluates the joint motion
at the RK4 stage times ``t_k``, ``t_k + dt/2`` and ``t_k + dt``. The path is
therefore sampled on the grid of spacing ``dt/2`` from its start (plus its
end time): at every instant where the flexible inverse dynamics evaluates it,
θ, θ̇, θ̈ are the inverse kinematics of the path itself, θ̇ = J⁻¹ṗ and
θ̈ = J⁻¹(p̈ − J̇θ̇) for two links. Between samples the trajectory is the C²
quintic Hermite interpolant of the samples (used only for evaluations at
other times). For n ≠ 2 links θ comes from damped least squares at each
sample (warm-started from the previous one, solved to round-off) and θ̇, θ̈
from a quintic spline through those samples, which is accurate to O(dt⁴)
rather than exact.

Time scalings with jumps of acceleration (cubic at the ends of a segment,
trapezoidal at the ends of its blends) take the value after the jump at the
jump instant; for two links the joint trajectory repeats the knot there (left
limit, then right), a breakpoint where track() ends its steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ._core import JointTrajectory, dls_ik, rigid_end_effector, rigid_jacobian, two_link_ik, two_link_ik_motion
from ._checks import whole_number

TIME_SCALINGS = ("cubic", "quintic", "nonic", "trapezoidal")

# the polynomial rest-to-rest scalings s(τ) (coefficients of τ⁰ … τ⁹) and their continuity at the ends
_POLYNOMIAL_SCALINGS = {
    "cubic": ((0, 0, 3, -2), 1),
    "quintic": ((0, 0, 0, 10, -15, 6), 2),
    "nonic": ((0, 0, 0, 0, 0, 126, -420, 540, -315, 70), 4),
}


def _positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is invalid: expected a positive number") from None
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} = {value!r} is invalid: expected a positive finite number")
    return v


def _check_scaling(time_scaling: str) -> str:
    if time_scaling not in TIME_SCALINGS:
        raise ValueError(f"time_scaling = {time_scaling!r} is invalid: expected one of {', '.join(TIME_SCALINGS)}")
    return time_scaling


def time_scaling(kind: str, tau, blend: float = 0.25):
    """Rest-to-rest scaling s(τ) on τ ∈ [0, 1] and its derivatives ds/dτ, d²s/dτ².

    kind: "cubic" (3τ² − 2τ³), "quintic" (10τ³ − 15τ⁴ + 6τ⁵), "nonic"
    (τ⁵ (126 − 420τ + 540τ² − 315τ³ + 70τ⁴), C⁴) or "trapezoidal" (constant acceleration for a fraction `blend` ∈ (0, 0.5]
    of the time at each end, constant speed between). τ outside [0, 1] is
    clamped (at rest). Returns three arrays shaped like τ.
    """
    _check_scaling(kind)
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    if kind == "cubic":
        return 3 * tau**2 - 2 * tau**3, 6 * tau - 6 * tau**2, 6 - 12 * tau
    if kind == "quintic":
        return (
            10 * tau**3 - 15 * tau**4 + 6 * tau**5,
            30 * tau**2 - 60 * tau**3 + 30 * tau**4,
            60 * tau - 180 * tau**2 + 120 * tau**3,
        )
    if kind == "nonic":
        return tuple(time_scaling_derivatives(kind, tau, 2))
    b = float(blend)
    if not np.isfinite(b) or not 0.0 < b <= 0.5:
        raise ValueError(f"blend = {blend!r} is invalid: expected a fraction of the segment time in (0, 0.5]")
    v = 1.0 / (1.0 - b)  # cruise speed in ds/dτ
    a = v / b
    rising, falling = tau < b, tau >= 1.0 - b
    s = np.where(rising, 0.5 * a * tau**2, np.where(falling, 1.0 - 0.5 * a * (1.0 - tau) ** 2, v * (tau - 0.5 * b)))
    sd = np.where(rising, a * tau, np.where(falling, a * (1.0 - tau), v))
    sdd = np.where(rising, a, np.where(falling, -a, 0.0))
    return s, sd, sdd


def time_scaling_derivatives(kind: str, tau, order: int) -> list:
    """[s, ds/dτ, …, dᵏs/dτᵏ] (k = order) of a polynomial scaling ("cubic", "quintic", "nonic") at τ
    (clamped to [0, 1]: at rest outside, where the derivatives are 0). A derivative beyond the
    scaling's continuity is the one-sided value inside; "trapezoidal" has none beyond the second."""
    from numpy.polynomial import Polynomial

    _check_scaling(kind)
    if kind not in _POLYNOMIAL_SCALINGS:
        raise ValueError(f"time_scaling = {kind!r} has no derivatives beyond the second: use 'nonic' (C⁴)")
    raw = np.asarray(tau, dtype=float)
    t = np.clip(raw, 0.0, 1.0)
    inside = (raw > 0.0) & (raw < 1.0)
    poly = Polynomial(_POLYNOMIAL_SCALINGS[kind][0])
    out = [poly(t)]
    for k in range(1, int(order) + 1):
        out.append(np.where(inside, poly.deriv(k)(t), 0.0))
    return out


def scaling_continuity(kind: str) -> int:
    """How many times a path with this time scaling is continuously differentiable (trapezoidal: 1)."""
    _check_scaling(kind)
    return _POLYNOMIAL_SCALINGS[kind][1] if kind in _POLYNOMIAL_SCALINGS else 1


@dataclass(frozen=True)
class TaskPath:
    """End-effector polyline: ``points`` (P, 2) [m] reached at ``times`` (P,) [s].

    Each segment is a straight line covered with the rest-to-rest
    ``time_scaling`` (the end effector stops at every point); ``blend`` is
    the acceleration fraction of a trapezoidal segment.
    """

    points: np.ndarray
    times: np.ndarray
    time_scaling: str = "quintic"
    blend: float = 0.25

    def __post_init__(self):
        pts = np.array(self.points, dtype=float)
        ts = np.array(self.times, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(f"points has shape {pts.shape}, expected (P, 2) with P >= 2 end-effector points [m]")
        if ts.shape != (pts.shape[0],):
            raise ValueError(f"times has shape {ts.shape}, expected ({pts.shape[0]},): one arrival time per point")
        if not np.all(np.isfinite(pts)):
            raise ValueError("points is invalid: every coordinate must be finite")
        if not np.all(np.isfinite(ts)):
            raise ValueError("times is invalid: every time must be finite")
        if np.any(np.diff(ts) <= 0.0):
            raise ValueError("times is invalid: expected strictly increasing arrival times (sort them; durations must be > 0)")
        _check_scaling(self.time_scaling)
        if self.time_scaling == "trapezoidal":
            time_scaling("trapezoidal", 0.5, self.blend)  # validates blend
        pts.setflags(write=False)
        ts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "times", ts)

    @property
    def start_time(self) -> float:
        return float(self.times[0])

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    @property
    def duration(self) -> float:
        return self.end_time - self.start_time

    def evaluate(self, t):
        """(position, velocity, acceleration) at times t: each (2,) for a number, (K, 2) for an array.

        At a via point the segment that starts there is used.
        """
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        t_arr = np.atleast_1d(t_arr)
        if t_arr.ndim != 1 or not np.all(np.isfinite(t_arr)):
            raise ValueError("t is invalid: expected a finite number or a 1-D array of finite times [s]")
        slack = 1e-12 * self.duration
        if np.any(t_arr < self.start_time - slack) or np.any(t_arr > self.end_time + slack):
            raise ValueError(f"t is invalid: expected times within the path, {self.start_time} to {self.end_time} s")
        seg = np.clip(np.searchsorted(self.times, t_arr, side="right") - 1, 0, len(self.times) - 2)
        t0, t1 = self.times[seg], self.times[seg + 1]
        T = t1 - t0
        s, sd, sdd = time_scaling(self.time_scaling, (t_arr - t0) / T, self.blend)
        d = self.points[seg + 1] - self.points[seg]
        p = self.points[seg] + s[:, None] * d
        v = (sd / T)[:, None] * d
        a = (sdd / T**2)[:, None] * d
        if scalar:
            return p[0], v[0], a[0]
        return p, v, a

    @property
    def continuity(self) -> int:
        """k of C^k: 4 for "nonic", 2 "quintic", 1 "cubic" and "trapezoidal"."""
        return scaling_continuity(self.time_scaling)

    @property
    def acceleration_jumps(self) -> np.ndarray:
        """Interior times [s] where the acceleration jumps: the via points of a "cubic" scaling,
        and of a "trapezoidal" one with its blend corners (none for "quintic" and "nonic")."""
        if self.time_scaling not in ("cubic", "trapezoidal"):
            return np.empty(0)
        jumps = list(self.times[1:-1])
        if self.time_scaling == "trapezoidal":
            for t0, t1 in zip(self.times[:-1], self.times[1:]):
                corners = {t0 + self.blend * (t1 - t0), t1 - self.blend * (t1 - t0)}
                jumps.extend(c for c in corners if t0 < c < t1)
        return np.array(sorted(jumps))

    def evaluate_left(self, t):
        """(position, velocity, acceleration) at times t as :meth:`evaluate`, with the acceleration's
        left limit where it jumps (:attr:`acceleration_jumps`); elsewhere the same values."""
        t_arr = np.atleast_1d(np.asarray(t, dtype=float))
        p, v, a = self.evaluate(t_arr)
        seg = np.clip(np.searchsorted(self.times, t_arr, side="left") - 1, 0, len(self.times) - 2)
        t0, t1 = self.times[seg], self.times[seg + 1]
        T = t1 - t0
        tau = (t_arr - t0) / T  # in the segment that ends at a via point (side="left")
        if self.time_scaling == "trapezoidal":
            # the branch that ends at τ: rising up to the first corner, cruise up to the second
            # (the corners' τ are b and 1 − b to round-off), falling up to 1
            b = float(self.blend)
            peak = 1.0 / ((1.0 - b) * b)
            sdd = np.where(tau <= b + 1e-9, peak, np.where(tau <= 1.0 - b + 1e-9, 0.0, -peak))
        else:  # a polynomial, continuous inside its segment
            sdd = time_scaling(self.time_scaling, tau, self.blend)[2]
        a = (sdd / T**2)[:, None] * (self.points[seg + 1] - self.points[seg])
        if np.ndim(t) == 0:
            return p[0], v[0], a[0]
        return p, v, a

    def derivatives(self, t, order: int = 4) -> list:
        """[p, ṗ, p̈, …, p⁽ᵏ⁾] (k = order, each (K, 2)) at times t within the path, for the polynomial
        scalings (the segment that starts at a via point is used there)."""
        t_arr = np.atleast_1d(np.asarray(t, dtype=float))
        self.evaluate(t_arr)  # validates t
        seg = np.clip(np.searchsorted(self.times, t_arr, side="right") - 1, 0, len(self.times) - 2)
        t0, T = self.times[seg], self.times[seg + 1] - self.times[seg]
        ss = time_scaling_derivatives(self.time_scaling, (t_arr - t0) / T, order)
        d = self.points[seg + 1] - self.points[seg]
        return [self.points[seg] + ss[0][:, None] * d] + [(ss[k] / T**k)[:, None] * d for k in range(1, order + 1)]


def line(start, end, duration: float, time_scaling: str = "quintic", start_time: float = 0.0,
         blend: float = 0.25) -> TaskPath:
    """Straight line from `start` to `end` (each (2,) [m]) in `duration` [s], at rest at both ends."""
    duration = _positive("duration", duration)
    return TaskPath(np.array([start, end], dtype=float), np.array([start_time, start_time + duration]), time_scaling, blend)


def piecewise_linear(points, durations=None, times=None, time_scaling: str = "quintic", start_time: float = 0.0,
                     blend: float = 0.25) -> TaskPath:
    """Polyline through `points` (P, 2) [m], stopping at each via point.

    Give either `durations` (P − 1 segment times [s], or one number for all)
    or `times` (P arrival times [s]).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise ValueError(f"points has shape {pts.shape}, expected (P, 2) with P >= 2 end-effector points [m]")
    if (durations is None) == (times is None):
        raise ValueError("give exactly one of durations (P - 1 segment times) or times (P arrival times)")
    if times is None:
        d = np.broadcast_to(np.asarray(durations, dtype=float), (pts.shape[0] - 1,)) if np.ndim(durations) == 0 \
            else np.asarray(durations, dtype=float)
        if d.shape != (pts.shape[0] - 1,):
            raise ValueError(f"durations has shape {d.shape}, expected ({pts.shape[0] - 1},): one per segment")
        for k, v in enumerate(d):
            _positive(f"durations[{k}]", v)
        times = start_time + np.concatenate([[0.0], np.cumsum(d)])
    return TaskPath(pts, np.asarray(times, dtype=float), time_scaling, blend)


def out_and_back(start, end, duration: float, time_scaling: str = "quintic", blend: float = 0.25) -> TaskPath:
    """From `start` to `end` and back along the same line in `duration` [s] (half each way)."""
    duration = _positive("duration", duration)
    return piecewise_linear([start, end, start], durations=[duration / 2, duration / 2], time_scaling=time_scaling,
                            blend=blend)


def sample_times(start_time: float, end_time: float, dt: float) -> np.ndarray:
    """The grid start_time + k dt/2 up to end_time, with end_time itself as the last sample.

    These are the RK4 stage times of ``track(..., dt)``.
    """
    dt = _positive("dt", dt)
    h = 0.5 * dt
    count = int(np.floor((end_time - start_time) / h * (1 + 1e-12) + 1e-9))
    t = start_time + h * np.arange(count + 1)
    if end_time - t[-1] > 1e-9 * h:
        t = np.append(t, end_time)
    else:
        t[-1] = end_time
    return t


def _lengths(arm_or_lengths) -> np.ndarray:
    if hasattr(arm_or_lengths, "links"):
        return np.array([link.length for link in arm_or_lengths.links], dtype=float)
    lengths = np.asarray(arm_or_lengths, dtype=float)
    if lengths.ndim != 1 or lengths.size < 1 or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise ValueError(f"arm = {arm_or_lengths!r} is invalid: expected an Arm or a 1-D array of positive link lengths [m]")
    return lengths


def joint_trajectory_from_path(path: TaskPath, arm, dt: float, elbow: str = "down", initial=None,
                               damping: float = 1e-3, tolerance: float = 1e-12) -> JointTrajectory:
    """Joint motion of the rigid arm that follows `path`, sampled for ``track(..., dt)``.

    arm: an :class:`Arm` (its link lengths are used) or link lengths (n,) [m].
    Two links: analytic IK with `elbow` ("down": θ_1 >= 0, "up": θ_1 <= 0);
    ValueError naming the sample when a point is out of reach or where the
    arm is stretched or folded (singular Jacobian). n links: damped least
    squares from `initial` (n,) [rad] (default: 0.1 rad per joint, then the
    previous sample). Returns a quintic :class:`JointTrajectory` with samples
    on the grid of spacing dt/2 (see the module docstring).
    """
    if not isinstance(path, TaskPath):
        raise ValueError(f"path = {path!r} is invalid: expected a TaskPath (flexarm.trajectories.line, piecewise_linear, ...)")
    if elbow not in ("up", "down"):
        raise ValueError(f"elbow = {elbow!r} is invalid: expected 'up' or 'down'")
    lengths = _lengths(arm)
    t = sample_times(path.start_time, path.end_time, dt)
    p, v, a = path.evaluate(t)
    if lengths.size == 2:
        # Where the path's acceleration jumps (cubic and trapezoidal scalings) the knot is given
        # twice, left then right limit: track() then ends its steps there, and its error stays a
        # smooth function of the step (order 4; stepped across, the jump gave order 1).
        jumps = path.acceleration_jumps
        if jumps.size:
            t = np.sort(np.concatenate([t[~np.isin(np.round(t, 12), np.round(jumps, 12))], jumps, jumps]))
            p, v, a = path.evaluate(t)
            left = np.flatnonzero(np.diff(t) == 0.0)  # the first of each pair
            a[left] = path.evaluate_left(t[left])[2]
        th, thd, thdd = two_link_ik_motion(lengths[0], lengths[1], p, v, a, elbow)
        # Keep θ_0 continuous across the ±π wrap of the closed form.
        th = np.array(th)
        th[:, 0] = np.unwrap(th[:, 0])
        return JointTrajectory(t, th, thd, thdd, "quintic")
    from scipy.interpolate import make_interp_spline

    guess = np.full(lengths.size, 0.1) if initial is None else np.asarray(initial, dtype=float)
    th = np.empty((t.size, lengths.size))
    for k in range(t.size):
        try:
            guess = dls_ik(lengths, p[k], guess, damping, tolerance).theta
        except RuntimeError as err:  # a point the arm cannot reach (or only at a singularity): the path's fault
            raise ValueError(f"path is invalid at t = {t[k]:.6g} s: {err}") from err
        th[k] = guess
    th = np.unwrap(th, axis=0)
    spline = make_interp_spline(t, th, k=5)
    return JointTrajectory(t, th, spline(t, 1), spline(t, 2), "quintic")


def joint_rest_to_rest(start, end, duration: float, profile: str = "quintic", start_time: float = 0.0) -> JointTrajectory:
    """Rest-to-rest joint move from `start` to `end` (n,) [rad]: profile "cubic", "quintic" or "nonic"
    (C⁴, degree 9: what tracking through elastic joints needs)."""
    return JointTrajectory.rest_to_rest(start, end, _positive("duration", duration), profile, start_time)


def joint_via_points(points, times=None, durations=None, profile: str = "quintic", start_time: float = 0.0) -> JointTrajectory:
    """Joint motion through `points` (K, n) [rad], at rest at each: give `times` (K,) or `durations` (K − 1,)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise ValueError(f"points has shape {pts.shape}, expected (K, n) with K >= 2 joint configurations [rad]")
    if (durations is None) == (times is None):
        raise ValueError("give exactly one of times (K arrival times) or durations (K - 1 segment times)")
    if times is None:
        d = np.asarray(durations, dtype=float)
        if d.shape != (pts.shape[0] - 1,):
            raise ValueError(f"durations has shape {d.shape}, expected ({pts.shape[0] - 1},)")
        for k, v in enumerate(d):
            _positive(f"durations[{k}]", v)
        times = start_time + np.concatenate([[0.0], np.cumsum(d)])
    return JointTrajectory.via_points(np.asarray(times, dtype=float), pts, profile)


def spin_up(final_rate: float, spin_up_time: float, t_end: float, joints: int = 1, knots_per_second: float = 20.0,
            other_angles=None) -> JointTrajectory:
    """The classic spin-up of joint 0 (Kane, Ryan & Banerjee 1987; docs/theory.md §8):

        Ω(t) = (Ωs/Ts) (t − (Ts/2π) sin(2πt/Ts))  for t < Ts,   Ωs afterwards,

    final_rate Ωs [rad/s], spin_up_time Ts [s] (> 0), from 0 to t_end [s] (> 0).
    The angle, rate and acceleration are exact at the knots (quintic Hermite in
    between; knots_per_second sets their spacing). joints: n of the arm; the
    other joints are held at other_angles (n − 1 values, default 0).
    """
    ws, ts = float(final_rate), _positive("spin_up_time", spin_up_time)
    if not np.isfinite(ws):
        raise ValueError(f"final_rate = {final_rate!r} is invalid: expected a finite rate [rad/s]")
    t_end = _positive("t_end", t_end)
    joints = whole_number("joints", joints, expected="the arm's number of joints (>= 1)")
    rest = np.zeros(joints - 1) if other_angles is None else np.asarray(other_angles, dtype=float).reshape(-1)
    if rest.shape != (joints - 1,):
        raise ValueError(f"other_angles has shape {rest.shape}, expected ({joints - 1},) angles [rad]")
    knots = max(2, int(np.ceil(_positive("knots_per_second", knots_per_second) * t_end)) + 1)
    t = np.linspace(0.0, t_end, knots)
    if ts < t_end:
        t = np.union1d(t, [ts])
    c = 2.0 * np.pi / ts
    during = t < ts
    theta_end = ws * ts / 2.0  # (Ωs/Ts)(Ts²/2 + (Ts/2π)²(cos 2π − 1))
    th = np.where(during, (ws / ts) * (t**2 / 2.0 + (np.cos(c * t) - 1.0) / c**2), theta_end + ws * (t - ts))
    om = np.where(during, (ws / ts) * (t - np.sin(c * t) / c), ws)
    al = np.where(during, (ws / ts) * (1.0 - np.cos(c * t)), 0.0)
    pos, vel, acc = (np.zeros((len(t), joints)) for _ in range(3))
    pos[:, 0], vel[:, 0], acc[:, 0] = th, om, al
    pos[:, 1:] = rest
    return JointTrajectory(t, pos, vel, acc, "quintic")


__all__ = [
    "JointTrajectory",
    "spin_up",
    "TaskPath",
    "TIME_SCALINGS",
    "time_scaling_derivatives",
    "dls_ik",
    "joint_rest_to_rest",
    "joint_trajectory_from_path",
    "joint_via_points",
    "line",
    "out_and_back",
    "piecewise_linear",
    "rigid_end_effector",
    "rigid_jacobian",
    "sample_times",
    "time_scaling",
    "two_link_ik",
    "two_link_ik_motion",
]

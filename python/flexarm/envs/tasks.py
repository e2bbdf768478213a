"""The tasks: what an episode asks for, its goal observation, reward and success.

Each task samples a start and a goal per episode from the episode's random
generator, adds goal terms to the observation and computes the reward of a
batch of copies at once (arrays with one row per copy). Rewards are costs
integrated over the control step, r = −h Σ_k w_k c_k (h the control step,
c_k the terms below, w_k their weights), plus a one-off ``success`` bonus
when the episode terminates at its goal; so the return does not depend on h.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .. import _core

__all__ = ["Task", "RestToRest", "TipReach", "TASKS"]


class Task:
    """Base class. ``goal_size``: entries of a copy's goal vector; ``goal_obs_size``: its observation terms."""

    name = "task"
    goal_size = 0
    goal_obs_size = 0
    default_weights: dict[str, float] = {}
    default_tolerances: dict[str, float] = {}
    default_duration = 3.0

    def __init__(self, arm, joint_range=None, reward_weights: Mapping[str, float] | None = None,
                 tolerances: Mapping[str, float] | None = None, terminate_on_success: bool = True, **options):
        n = arm.n_links
        self.n = n
        self.lengths = np.array([link.length for link in arm.links])
        if joint_range is None:
            joint_range = [(-math.pi / 2, math.pi / 2)] * n
        jr = np.asarray(joint_range, dtype=float)
        if jr.shape == (2,):
            jr = np.tile(jr, (n, 1))
        if jr.shape != (n, 2) or not np.all(np.isfinite(jr)) or not np.all(jr[:, 0] <= jr[:, 1]):
            raise ValueError(f"joint_range = {joint_range!r} is invalid: expected (low, high) [rad], or one "
                             f"(low, high) per joint ({n}), with low <= high")
        self.joint_range = jr
        self.weights = self._merge("reward_weights", self.default_weights, reward_weights)
        self.tolerances = self._merge("tolerances", self.default_tolerances, tolerances)
        self.terminate_on_success = bool(terminate_on_success)
        self.configure(**options)

    @staticmethod
    def _merge(what: str, defaults: Mapping[str, float], given: Mapping[str, float] | None) -> dict[str, float]:
        out = dict(defaults)
        for k, v in dict(given or {}).items():
            if k not in defaults:
                raise ValueError(f"{what}[{k!r}] is unknown: expected one of {', '.join(defaults)}")
            v = float(v)
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"{what}[{k!r}] = {v!r} is invalid: expected a finite number >= 0")
            out[k] = v
        return out

    def configure(self, **options) -> None:
        if options:
            raise TypeError(f"{type(self).__name__} got unexpected keyword arguments: {', '.join(options)}")

    def sample_angles(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.joint_range[:, 0], self.joint_range[:, 1])

    # -- per-episode (one copy) ------------------------------------------------
    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(start joint angles (n,), goal (goal_size,)) of a new episode."""
        raise NotImplementedError

    # -- per step (a batch of copies) -------------------------------------------
    def goal_obs(self, goal: np.ndarray, s: Mapping[str, np.ndarray], t: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def reward(self, goal: np.ndarray, s: Mapping[str, np.ndarray], t: np.ndarray, h: float,
               torque_fraction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(reward (C,), success (C,) bool) for the sensor arrays ``s`` after a step ending at times t."""
        raise NotImplementedError

    def _costs(self, terms: Mapping[str, np.ndarray], h: float) -> np.ndarray:
        total = 0.0
        for k, c in terms.items():
            w = self.weights[k]
            if w:
                total = total + w * c
        return -h * total


class RestToRest(Task):
    """Move the joints from a random start to a random goal and stop there without vibration.

    Goal: joint angles θ* (n), drawn like the start, uniformly in ``joint_range``.
    Observation terms: θ* − θ (n). Cost terms (weights ``reward_weights``):
    ``angle_error`` ‖θ − θ*‖² [rad²] (1.0), ``joint_rate`` ‖θ̇‖² [rad²/s²] (0.01),
    ``deflection`` ‖w‖² of the tip deflections [m²] (100), ``deflection_rate``
    ‖ẇ‖² [m²/s²] (1), ``torque`` ‖τ/τ_max‖² (0.01); bonus ``success`` (10).
    Success (terminates when ``terminate_on_success``): |θ − θ*| <= ``angle`` rad,
    |θ̇| <= ``joint_rate`` rad/s, |w| <= ``deflection`` m and |ẇ| <= ``deflection_rate``
    m/s on every joint and link (``tolerances``; 0.01, 0.02, 1e-3, 0.01).
    """

    name = "RestToRest"
    default_duration = 5.0
    default_weights = {"angle_error": 1.0, "joint_rate": 0.01, "deflection": 100.0, "deflection_rate": 1.0,
                       "torque": 0.01, "success": 10.0}
    default_tolerances = {"angle": 0.01, "joint_rate": 0.02, "deflection": 1e-3, "deflection_rate": 0.01}

    def configure(self, **options) -> None:
        super().configure(**options)
        self.goal_size = self.n
        self.goal_obs_size = self.n

    def sample(self, rng):
        start = self.sample_angles(rng)
        goal = self.sample_angles(rng)
        return start, goal

    def goal_obs(self, goal, s, t):
        return goal - s["theta"]

    def reward(self, goal, s, t, h, torque_fraction):
        err = s["theta"] - goal
        terms = {"angle_error": np.einsum("ij,ij->i", err, err),
                 "joint_rate": np.einsum("ij,ij->i", s["theta_rate"], s["theta_rate"]),
                 "deflection": np.einsum("ij,ij->i", s["tip_deflections"], s["tip_deflections"]),
                 "deflection_rate": np.einsum("ij,ij->i", s["tip_deflection_rates"], s["tip_deflection_rates"]),
                 "torque": np.einsum("ij,ij->i", torque_fraction, torque_fraction)}
        tol = self.tolerances
        success = ((np.abs(err) <= tol["angle"]).all(axis=1)
                   & (np.abs(s["theta_rate"]) <= tol["joint_rate"]).all(axis=1)
                   & (np.abs(s["tip_deflections"]) <= tol["deflection"]).all(axis=1)
                   & (np.abs(s["tip_deflection_rates"]) <= tol["deflection_rate"]).all(axis=1))
        return self._costs(terms, h) + self.weights["success"] * success, success


class TipReach(Task):
    """Bring the deflected end effector (exact kinematics) to a target point, or track a moving one.

    Target: the rigid end effector at joint angles drawn uniformly in ``joint_range``
    (so it is reachable). With ``target_motion="circle"`` the target moves on a circle
    of ``radius`` [m] about that point at ``angular_rate`` [rad/s] from a random
    phase (tracking; no success termination). Observation terms: p* − p (2), p* (2)
    and the target velocity ṗ* (2). Cost terms: ``position_error`` ‖p − p*‖² [m²]
    (100), ``joint_rate`` ‖θ̇‖² (0.01), ``deflection_rate`` ‖ẇ‖² (1), ``torque``
    ‖τ/τ_max‖² (0.01); bonus ``success`` (10). Success (a fixed target only):
    ‖p − p*‖ <= ``position`` m, |θ̇| <= ``joint_rate``, |ẇ| <= ``deflection_rate``
    (5e-3, 0.05, 0.01).
    """

    name = "TipReach"
    default_weights = {"position_error": 100.0, "joint_rate": 0.01, "deflection_rate": 1.0, "torque": 0.01,
                       "success": 10.0}
    default_tolerances = {"position": 5e-3, "joint_rate": 0.05, "deflection_rate": 0.01}
    goal_size = 5  # centre (2), radius, angular rate, phase
    goal_obs_size = 6

    def configure(self, target_motion: str = "fixed", radius: float = 0.1, angular_rate: float = 1.0, **options):
        super().configure(**options)
        if target_motion not in ("fixed", "circle"):
            raise ValueError(f"target_motion = {target_motion!r} is invalid: expected 'fixed' or 'circle'")
        radius, angular_rate = float(radius), float(angular_rate)
        if target_motion == "circle" and not (math.isfinite(radius) and 0 < radius < 0.5 * self.lengths.sum()):
            raise ValueError(f"radius = {radius!r} is invalid: expected 0 < radius < half the reach "
                             f"({0.5 * self.lengths.sum():g} m)")
        if not math.isfinite(angular_rate):
            raise ValueError(f"angular_rate = {angular_rate!r} is invalid: expected a finite rate [rad/s]")
        self.moving = target_motion == "circle"
        self.radius, self.angular_rate = radius, angular_rate
        if self.moving:
            self.terminate_on_success = False

    def sample(self, rng):
        start = self.sample_angles(rng)
        centre = np.asarray(_core.rigid_end_effector(self.lengths, self.sample_angles(rng)))
        if self.moving:
            reach = self.lengths.sum()
            norm = np.linalg.norm(centre)
            if norm > reach - self.radius:  # keep the whole circle within reach
                centre = centre * ((reach - self.radius) / norm)
            return start, np.array([centre[0], centre[1], self.radius, self.angular_rate, rng.uniform(0, 2 * np.pi)])
        return start, np.array([centre[0], centre[1], 0.0, 0.0, 0.0])

    @staticmethod
    def target(goal: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Target position and velocity (C, 2) each at times t (C,)."""
        r, w = goal[:, 2], goal[:, 3]
        phase = w * t + goal[:, 4]
        c, s = np.cos(phase), np.sin(phase)
        p = goal[:, :2] + (r[:, None] * np.stack([c, s], axis=1))
        v = (r * w)[:, None] * np.stack([-s, c], axis=1)
        return p, v

    def goal_obs(self, goal, s, t):
        p, v = self.target(goal, t)
        return np.concatenate([p - s["end_effector"], p, v], axis=1)

    def reward(self, goal, s, t, h, torque_fraction):
        p, _ = self.target(goal, t)
        err = s["end_effector"] - p
        terms = {"position_error": np.einsum("ij,ij->i", err, err),
                 "joint_rate": np.einsum("ij,ij->i", s["theta_rate"], s["theta_rate"]),
                 "deflection_rate": np.einsum("ij,ij->i", s["tip_deflection_rates"], s["tip_deflection_rates"]),
                 "torque": np.einsum("ij,ij->i", torque_fraction, torque_fraction)}
        tol = self.tolerances
        success = ((np.sqrt(terms["position_error"]) <= tol["position"])
                   & (np.abs(s["theta_rate"]) <= tol["joint_rate"]).all(axis=1)
                   & (np.abs(s["tip_deflection_rates"]) <= tol["deflection_rate"]).all(axis=1))
        if self.moving:
            success = np.zeros_like(success)
        return self._costs(terms, h) + self.weights["success"] * success, success


TASKS: dict[str, type[Task]] = {"RestToRest": RestToRest, "TipReach": TipReach}


def make_task(name: str, arm, options: Mapping[str, Any]) -> Task:
    if name not in TASKS:
        raise ValueError(f"task = {name!r} is invalid: expected one of {', '.join(TASKS)}")
    return TASKS[name](arm, **options)

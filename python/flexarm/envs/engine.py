"""The batch engine shared by the single and the vector environments.

An :class:`Engine` holds C copies of one task on one model. The per-step work
is one call of the C++ :class:`flexarm._core.EnvBatch` for all copies (actions,
delay, physics on threads, observations, noise, rewards, termination and
truncation; cpp/include/flexarm/env_batch.hpp). Python draws each episode at
reset from the copy's own generator: the randomised arm, the start, the goal
and the seed of the copy's observation noise. The single environment is an
engine of one copy, so both have the same per-copy semantics by construction.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from .. import _core
from ..settings import default
from .model import Randomization, resolve_model, resolve_torque_limits
from .tasks import make_task
from .._checks import positive_number, whole_number

__all__ = ["Engine", "SENSORS", "DEFAULT_SENSORS"]

SENSORS = ("tip_deflections", "tip_deflection_rates", "end_effector", "strain", "torques", "modal", "motors")
DEFAULT_SENSORS = ("tip_deflections", "tip_deflection_rates", "end_effector")


def _seed_rng(seed):
    from gymnasium.utils import seeding

    return seeding.np_random(seed)[0]


class Engine:
    """C copies of a task (see :mod:`flexarm.envs` for the meaning of every keyword)."""

    def __init__(self, num_envs: int, task: str, model: Any = "deluca-siciliano-1991", *,
                 control_dt: float = 0.01, duration: float | None = None, max_episode_steps: int | None = None,
                 torque_limit=None, action_type: str = "torque", torque_rate_limit=None,
                 sensors: Sequence[str] = DEFAULT_SENSORS, strain_points: Sequence = (),
                 randomize: Mapping[str, Any] | None = None, observation_noise=0.0, action_delay: int = 0,
                 method: str = "rk4", substep_safety: float = 0.25, substeps: int | None = None,
                 rtol: float = 1e-8, atol: float = 1e-10, rho_inf: float | None = None, tangent: str | None = None,
                 geometric_stiffening: bool | None = None, geometry: str | None = None,
                 threads: int = 0, **task_options):
        self.num_envs = C = whole_number("num_envs", num_envs)
        self.base_arm = resolve_model(model, geometric_stiffening, geometry)
        arm = self.base_arm
        self.n, self.N = n, N = arm.n_links, arm.dof
        control_dt = positive_number("control_dt", control_dt, "a positive step [s], e.g. 0.01")
        self.h = control_dt
        self.torque_limits = resolve_torque_limits(arm, torque_limit)
        if action_type not in ("torque", "torque_rate"):
            raise ValueError(f"action_type = {action_type!r} is invalid: expected 'torque' or 'torque_rate'")
        self.action_type = action_type
        if torque_rate_limit is None:
            torque_rate_limit = self.torque_limits / 0.05  # the full range in 50 ms
        self.torque_rate_limits = np.broadcast_to(np.asarray(torque_rate_limit, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(self.torque_rate_limits)) or not np.all(self.torque_rate_limits > 0):
            raise ValueError(f"torque_rate_limit = {torque_rate_limit!r} is invalid: expected a positive finite "
                             f"rate [N m/s] or one per joint ({n})")
        self.task = make_task(task, arm, task_options)
        if duration is None:
            duration = self.task.default_duration
        if max_episode_steps is None:
            duration = float(duration)
            if not (math.isfinite(duration) and duration > 0):
                raise ValueError(f"duration = {duration!r} is invalid: expected a positive time [s]")
            max_episode_steps = max(1, int(round(duration / control_dt)))
        self.max_episode_steps = whole_number("max_episode_steps", max_episode_steps)
        self.randomization = Randomization(randomize)
        self.delay = whole_number("action_delay", action_delay, 0, "a whole number of control steps >= 0")
        self.substeps = 0 if substeps is None else whole_number(
            "substeps", substeps, expected="a whole number >= 1 or None (chosen from each episode's arm)")
        self.stepper_width = 2 * N + 3 * n + 2 + len(strain_points)
        self._layout(sensors, len(strain_points))
        noise = np.asarray(observation_noise, dtype=float)
        if noise.ndim == 0:
            noise = np.full(self.sensor_size, float(noise))
        if noise.shape != (self.sensor_size,) or not np.all(np.isfinite(noise)) or np.any(noise < 0):
            raise ValueError(f"observation_noise = {observation_noise!r} is invalid: expected a standard deviation "
                             f">= 0, or one per sensor entry of the observation ({self.sensor_size})")
        self.noise = noise
        task_code = "rest_to_rest" if self.task.name == "RestToRest" else "tip_reach"
        self.core = _core.EnvBatch(
            arm, C, control_dt, task_code, self.torque_limits, [int(c) for c in self.obs_cols], method=method,
            substep_safety=float(substep_safety), rtol=float(rtol), atol=float(atol), strain=list(strain_points),
            threads=int(threads), rate_action=action_type == "torque_rate", torque_rate_limits=self.torque_rate_limits,
            action_delay=self.delay, max_episode_steps=self.max_episode_steps, noise=noise,
            reward=self._reward_settings(), moving_target=bool(getattr(self.task, "moving", False)),
            rho_inf=float(default("rho_inf") if rho_inf is None else rho_inf),
            tangent=str(default("tangent") if tangent is None else tangent))
        self.rngs = [_seed_rng(None) for _ in range(C)]
        self.arms = [arm] * C
        self.parameters: list[dict[str, float]] = [{} for _ in range(C)]
        self.goal = np.zeros((C, self.task.goal_size))

    def _reward_settings(self) -> dict[str, Any]:
        d: dict[str, Any] = dict(self.task.weights)
        names = {"angle": "tol_angle", "position": "tol_position", "joint_rate": "tol_joint_rate",
                 "deflection": "tol_deflection", "deflection_rate": "tol_deflection_rate"}
        d.update({names[k]: v for k, v in self.task.tolerances.items()})
        d["terminate_on_success"] = self.task.terminate_on_success
        return d

    # -- layout --------------------------------------------------------------
    def _layout(self, sensors: Sequence[str], strain_count: int) -> None:
        n, N = self.n, self.N
        sensors = (sensors,) if isinstance(sensors, str) else tuple(sensors)
        for s in sensors:
            if s not in SENSORS:
                raise ValueError(f"sensors: {s!r} is unknown: expected some of {', '.join(SENSORS)}")
        if "motors" in sensors and not self.base_arm.n_elastic:
            raise ValueError("sensors include 'motors' but the model's joints are all rigid: 'motors' (motor angles "
                             "and rates) needs elastic joints (a `joint` table in [[hubs]])")
        if "strain" in sensors and strain_count == 0:
            raise ValueError("sensors include 'strain' but strain_points is empty: give (link, x [m], depth [m]) "
                             "points")
        if strain_count and "strain" not in sensors:
            raise ValueError("strain_points are given but sensors do not include 'strain': add 'strain' to sensors "
                             "to observe them, or drop strain_points")
        self.sensors = sensors
        # Output row of the stepper: q (N), qd (N), tau (n), ee (2), w (n), wd (n), strain (s);
        # q = (θ, δ, q_m): the modal coordinates end at link_dof, the motor angles follow (docs/theory.md §21).
        L = int(self.base_arm.link_dof)
        o_tau, o_ee = 2 * N, 2 * N + n
        o_w = o_ee + 2
        o_wd, o_s = o_w + n, o_w + 2 * n
        self.cols = {"theta": np.arange(n), "theta_rate": np.arange(N, N + n), "torques": np.arange(o_tau, o_tau + n),
                     "end_effector": np.arange(o_ee, o_ee + 2), "tip_deflections": np.arange(o_w, o_w + n),
                     "tip_deflection_rates": np.arange(o_wd, o_wd + n),
                     "strain": np.arange(o_s, o_s + strain_count),
                     "modal": np.concatenate([np.arange(n, L), np.arange(N + n, N + L)]),
                     "motors": np.concatenate([np.arange(L, N), np.arange(N + L, 2 * N)])}
        parts = ["theta", "theta_rate"] + [s for s in SENSORS if s in sensors]
        self.obs_parts = parts
        self.obs_cols = np.concatenate([self.cols[p] for p in parts]).astype(np.intp)
        self.sensor_size = len(self.obs_cols)
        self.obs_size = self.sensor_size + self.task.goal_obs_size

    def observation_names(self) -> list[str]:
        """One name per observation entry (e.g. 'theta[0]', 'end_effector[1]', 'goal[0]')."""
        names = []
        for p in self.obs_parts:
            names += [f"{p}[{i}]" for i in range(len(self.cols[p]))]
        return names + [f"goal[{i}]" for i in range(self.task.goal_obs_size)]

    def sensor_arrays(self, out: np.ndarray) -> dict[str, np.ndarray]:
        """Named views of stepper output rows (C, width): theta, theta_rate, end_effector, tip_deflections, ..."""
        return {k: out[:, c] for k, c in self.cols.items()}

    # -- episodes ------------------------------------------------------------
    def reset_copy(self, k: int, seed=None, options: Mapping[str, Any] | None = None) -> np.ndarray:
        """Start a new episode of copy k; returns its observation (float32)."""
        if seed is not None:
            self.rngs[k] = _seed_rng(seed)
        rng = self.rngs[k]
        values = self.randomization.draw(rng)
        arm = Randomization.build(self.base_arm, values) if values else self.base_arm
        start, goal = self.task.sample(rng)
        options = dict(options or {})
        if "start" in options:
            start = self._option_vector(options.pop("start"), "start", self.n)
        if "goal" in options:
            goal = self._option_vector(options.pop("goal"), "goal", self.task.goal_size)
        if options:
            raise ValueError(f"options: unknown keys {', '.join(map(repr, options))}: expected 'start', 'goal'")
        seed = int(rng.integers(0, 2 ** 63))  # the copy's observation-noise stream
        q0 = np.zeros(self.N)
        q0[:self.n] = start
        for i in arm.elastic_joints:  # an elastic joint's motor starts at its link's angle (spring at rest)
            q0[arm.motor_index(i)] = start[i]
        obs = self.core.reset(k, arm, q0, np.zeros(self.N), goal, seed, self.substeps)
        self.arms[k], self.parameters[k] = arm, values
        self.goal[k] = goal
        return obs

    @staticmethod
    def _option_vector(value, name: str, size: int) -> np.ndarray:
        v = np.asarray(value, dtype=float).reshape(-1)
        if v.shape != (size,) or not np.all(np.isfinite(v)):
            raise ValueError(f"options[{name!r}] = {value!r} is invalid: expected {size} finite numbers")
        return v

    # -- steps ---------------------------------------------------------------
    def step(self, actions, active: np.ndarray | None = None):
        """One control step of the active copies (all when None), in one C++ call.

        Returns (obs float32 (C, d), reward (C,), terminated, truncated, diverged (C,) bool); rows of
        inactive copies are meaningless. ValueError for a wrong shape or a NaN action.
        """
        try:
            return self.core.step(actions, active)
        except TypeError:
            raise TypeError(f"action = {actions!r} is invalid: expected numbers, an array of shape ({self.n},) or "
                            f"({self.num_envs}, {self.n}) of joint torques (or torque rates) within the action "
                            "space") from None

    def outputs(self) -> np.ndarray:
        """The stepper's output rows (C, width) after the last step (see :meth:`sensor_arrays`)."""
        return self.core.outputs

    def state(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of copy k (float64, the integrator's own state)."""
        x = self.core.state(k)
        return x[:self.N].copy(), x[self.N:].copy()

"""The single environment: :class:`FlexArmEnv`, a :class:`gymnasium.Env` over an engine of one copy."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .engine import Engine
from .._checks import whole_number

__all__ = ["FlexArmEnv", "RestToRestEnv", "TipReachEnv", "TipTrackEnv", "make_spaces"]


def make_spaces(engine: Engine) -> tuple[spaces.Box, spaces.Box]:
    """(observation space, action space) of one copy."""
    obs = spaces.Box(-np.inf, np.inf, shape=(engine.obs_size,), dtype=np.float32)
    bound = engine.torque_limits if engine.action_type == "torque" else engine.torque_rate_limits
    act = spaces.Box(-bound.astype(np.float32), bound.astype(np.float32), dtype=np.float32)
    return obs, act


def step_info(engine: Engine, k: int, terminated: bool, truncated: bool, diverged: bool) -> dict[str, Any]:
    """The info of copy k after a step (small: it is built at every step)."""
    info: dict[str, Any] = {"time": engine.core.steps(k) * engine.h}
    if terminated:
        info["is_success"] = True
    if truncated:
        info["truncation_reason"] = "diverged" if diverged else "time_limit"
        if diverged:
            info["error"] = engine.core.error(k)
    return info


class FlexArmEnv(gym.Env):
    """A flexible arm task (see :mod:`flexarm.envs` for every keyword and the spaces).

    FlexArmEnv(task="RestToRest", model="deluca-siciliano-1991", render_mode=None, **options)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, task: str = "RestToRest", model: Any = "deluca-siciliano-1991",
                 render_mode: str | None = None, render_size: int = 400, **options):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} is invalid: expected None or 'rgb_array'")
        self.engine = Engine(1, task, model, **options)
        self.observation_space, self.action_space = make_spaces(self.engine)
        self.render_mode = render_mode
        self.render_size = render_pixels(render_size)
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self.engine.h)))
        self._started = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.engine.rngs[0] = self.np_random
        obs = self.engine.reset_copy(0, None, options)
        self._started = True
        return obs, {"time": 0.0, "substeps": self.engine.core.substeps(0)}

    def step(self, action):
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        obs, reward, terminated, truncated, diverged = self.engine.step(action)
        term, trunc = bool(terminated[0]), bool(truncated[0])
        info = {"time": self.engine.core.steps(0) * self.engine.h} if not (term or trunc) else \
            step_info(self.engine, 0, term, trunc, bool(diverged[0]))
        return obs[0], float(reward[0]), term, trunc, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return render_copy(self.engine, 0, self.render_size)

    # -- what tests and users may inspect -------------------------------------
    @property
    def arm(self):
        """The arm of the current episode (randomised when ``randomize`` is given)."""
        return self.engine.arms[0]

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the integrator (float64)."""
        return self.engine.state(0)

    @property
    def torque(self) -> np.ndarray:
        """The torque [N m] applied (held) over the last control step."""
        return self.engine.outputs()[0, self.engine.cols["torques"]]

    @property
    def substep(self) -> float:
        """The fixed integration substep [s] of this episode (control_dt / substeps)."""
        return self.engine.core.substep(0)

    @property
    def goal(self) -> np.ndarray:
        return self.engine.goal[0].copy()

    @property
    def parameters(self) -> dict[str, float]:
        """The randomised parameters of this episode."""
        return dict(self.engine.parameters[0])

    @property
    def observation_names(self) -> list[str]:
        return self.engine.observation_names()


def render_pixels(size) -> int:
    """The side of a rendered frame [pixels], checked."""
    return whole_number("render_size", size, 16, "the image side in pixels, a whole number >= 16 (default 400)")


def render_copy(engine: Engine, k: int, size: int) -> np.ndarray:
    from .render import render_arm
    from .tasks import TipReach

    q, _ = engine.state(k)
    if not np.all(np.isfinite(q)):
        q = np.zeros_like(q)
    goal = engine.goal[k]
    if isinstance(engine.task, TipReach):
        p, _ = engine.task.target(goal[None, :], np.array([engine.core.steps(k) * engine.h]))
        return render_arm(engine.arms[k], q, goal_point=p[0], size=size)
    return render_arm(engine.arms[k], q, goal_q=goal, size=size)


class RestToRestEnv(FlexArmEnv):
    """``flexarm/RestToRest-v0``: a rest-to-rest move with vibration suppression."""

    def __init__(self, **options):
        super().__init__(task="RestToRest", **options)


class TipReachEnv(FlexArmEnv):
    """``flexarm/TipReach-v0``: bring the deflected tip to a fixed target point."""

    def __init__(self, **options):
        super().__init__(task="TipReach", **options)


class TipTrackEnv(FlexArmEnv):
    """``flexarm/TipTrack-v0``: the tip follows a target moving on a circle."""

    def __init__(self, **options):
        options.setdefault("target_motion", "circle")
        super().__init__(task="TipReach", **options)

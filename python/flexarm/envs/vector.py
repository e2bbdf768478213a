"""The vector environment: all copies stepped in C++ on threads in one call per step.

:class:`FlexArmVectorEnv` is a :class:`gymnasium.vector.VectorEnv` with
Gymnasium's default next-step autoreset: a copy whose episode ended in step
k is reset in step k + 1 (its action there is ignored, its reward is 0 and
it reports neither termination nor truncation). Copy i seeded with s + i
(``reset(seed=s)``) behaves exactly like a single environment seeded with
s + i and given the same actions.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .engine import Engine
from .single import make_spaces, render_copy, render_pixels

__all__ = ["FlexArmVectorEnv", "RestToRestVectorEnv", "TipReachVectorEnv", "TipTrackVectorEnv"]


class FlexArmVectorEnv(VectorEnv):
    """num_envs copies of a task; keywords as :class:`flexarm.envs.FlexArmEnv` plus ``threads``
    (0: one per hardware thread)."""

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, task: str = "RestToRest", model: Any = "deluca-siciliano-1991",
                 render_mode: str | None = None, render_size: int = 400, **options):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} is invalid: expected None or 'rgb_array'")
        self.engine = Engine(num_envs, task, model, **options)
        self.num_envs = self.engine.num_envs
        self.single_observation_space, self.single_action_space = make_spaces(self.engine)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self.render_size = render_pixels(render_size)
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self.engine.h)))
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=int(seed) if isinstance(seed, (int, np.integer)) else None)
        C = self.num_envs
        if seed is None:
            seeds = [None] * C
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + k for k in range(C)]
        else:
            seeds = list(seed)
            if len(seeds) != C:
                raise ValueError(f"seed has {len(seeds)} entries, expected one per copy ({C}), an int or None")
        obs = np.stack([self.engine.reset_copy(k, seeds[k], options) for k in range(C)])
        self._autoreset[:] = False
        self._started = True
        return obs, {}

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        engine = self.engine
        resetting = self._autoreset
        active = ~resetting if resetting.any() else None
        obs, reward, terminated, truncated, diverged = engine.step(actions, active)
        if active is not None:
            for k in np.flatnonzero(resetting):
                obs[k] = engine.reset_copy(k)
            reward = np.where(resetting, 0.0, reward)
            terminated = terminated & ~resetting
            truncated = truncated & ~resetting
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, self._infos(terminated, truncated, diverged)

    def _infos(self, terminated, truncated, diverged) -> dict[str, Any]:
        info: dict[str, Any] = {}
        if terminated.any():
            info["is_success"], info["_is_success"] = terminated.copy(), terminated.copy()
        if truncated.any():
            reason = np.full(self.num_envs, None, dtype=object)
            reason[truncated] = "time_limit"
            reason[truncated & diverged] = "diverged"
            info["truncation_reason"], info["_truncation_reason"] = reason, truncated.copy()
            if (truncated & diverged).any():
                err = np.full(self.num_envs, None, dtype=object)
                for k in np.flatnonzero(truncated & diverged):
                    err[k] = self.engine.core.error(int(k))
                info["error"], info["_error"] = err, truncated & diverged
        return info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return tuple(render_copy(self.engine, k, self.render_size) for k in range(self.num_envs))

    def state(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of copy k (float64)."""
        return self.engine.state(k)


class RestToRestVectorEnv(FlexArmVectorEnv):
    def __init__(self, num_envs: int = 1, **options):
        super().__init__(num_envs, task="RestToRest", **options)


class TipReachVectorEnv(FlexArmVectorEnv):
    def __init__(self, num_envs: int = 1, **options):
        super().__init__(num_envs, task="TipReach", **options)


class TipTrackVectorEnv(FlexArmVectorEnv):
    def __init__(self, num_envs: int = 1, **options):
        options.setdefault("target_motion", "circle")
        super().__init__(num_envs, task="TipReach", **options)

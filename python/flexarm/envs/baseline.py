"""A scripted baseline: joint PD control toward the goal angles (no learning, no model).

``pd_policy(n, kp, kd)`` returns ``policy(obs) -> torques`` for ``flexarm/RestToRest-v0`` with
the default observation (θ, θ̇, sensors, then the goal error θ* − θ last):
τ = kp (θ* − θ) − kd θ̇, clipped by the environment to its torque limits. The default gains
(kp = (1, 0.3) N m/rad, kd = (1, 0.02) N m s/rad) suit the De Luca preset at a 10 ms control
step: a slow, well damped shoulder; a small elbow kd, because the elbow angle is measured from
the deflected tip of link 0 (docs/theory.md §3), so its rate carries that link's vibration
(several rad/s at 29 Hz), which a larger kd sampled every 10 ms feeds back into the arm
(docs/environments.md gives its return).
"""

from __future__ import annotations

import numpy as np

__all__ = ["pd_policy"]


def pd_policy(n: int = 2, kp=(1.0, 0.3), kd=(1.0, 0.02)):
    kp = np.broadcast_to(np.asarray(kp, dtype=float), (n,)).copy()
    kd = np.broadcast_to(np.asarray(kd, dtype=float), (n,)).copy()

    def policy(obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        rate, error = obs[..., n:2 * n], obs[..., -n:]
        return (kp * error - kd * rate).astype(np.float32)

    return policy

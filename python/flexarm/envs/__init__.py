"""Gymnasium environments for flexible arms (``pip install 'flexarm[gym]'``), stepped in C++.

Importing this module registers, with :func:`gymnasium.register`:

- ``flexarm/RestToRest-v0``: a rest-to-rest joint move with vibration suppression;
- ``flexarm/TipReach-v0``: bring the deflected tip (exact kinematics) to a target point;
- ``flexarm/TipTrack-v0``: the tip follows a target moving on a circle;

each with a single-environment entry point (:class:`FlexArmEnv`) and a vector
entry point (:class:`FlexArmVectorEnv`), so ``gymnasium.make(id, model=...)``
and ``gymnasium.make_vec(id, num_envs=64, vectorization_mode="vector_entry_point")``
both work. ``gymnasium.make("flexarm.envs:flexarm/RestToRest-v0")`` imports
this module by itself. Spaces, rewards, the control step, the integration,
randomisation and the vector semantics: docs/environments.md.

Keywords of every environment (all optional):

``model``: preset name, model file path, ModelFile or Arm (default the De Luca preset);
``control_dt`` [s] (0.01): the zero-order-hold interval of the action;
``duration`` [s] (3) or ``max_episode_steps``: the time limit (truncation);
``torque_limit``: one number or one per joint [N m] (default the model's ``[[hubs]] torque_limit``);
``action_type``: ``"torque"`` (Box ±torque_limit) or ``"torque_rate"`` (Box ±torque_rate_limit
[N m/s], default torque_limit / 0.05 s; the held torque integrates it and is clipped to the limits);
``sensors``: some of ``"tip_deflections"``, ``"tip_deflection_rates"``, ``"end_effector"``,
``"strain"`` (with ``strain_points=[(link, x, depth), ...]``), ``"torques"``, ``"modal"``,
``"motors"`` (elastic joints: motor angles q_m, then their rates);
``randomize``: per-episode parameter distributions (:class:`flexarm.envs.model.Randomization`);
``observation_noise``: Gaussian standard deviation on the sensor entries; ``action_delay``: whole
control steps; ``method``: ``"rk4"`` (default), ``"semi_implicit_euler"``, ``"generalized_alpha"``
(with ``rho_inf`` and ``tangent``, ``"exact"`` or ``"modified"``, defaults those of
:class:`flexarm.SimulationOptions`) or ``"dopri5"``;
``substep_safety`` (0.25) or ``substeps``; ``rtol``, ``atol`` (dopri5); ``geometry`` (``"linear"``,
``"stiffened"``, ``"exact"``) or ``geometric_stiffening``;
``joint_range``, ``reward_weights``, ``tolerances``, ``terminate_on_success``; TipReach:
``target_motion``, ``radius``, ``angular_rate``; ``threads`` (vector env).
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as err:  # pragma: no cover - exercised without gymnasium installed
    raise ImportError(
        "flexarm.envs needs Gymnasium (>= 1.0): install it with pip install 'flexarm[gym]'") from err

from .engine import DEFAULT_SENSORS, SENSORS, Engine
from .model import RANDOMIZABLE, Randomization
from .single import FlexArmEnv, RestToRestEnv, TipReachEnv, TipTrackEnv
from .tasks import RestToRest, TipReach
from .vector import FlexArmVectorEnv, RestToRestVectorEnv, TipReachVectorEnv, TipTrackVectorEnv

__all__ = ["FlexArmEnv", "FlexArmVectorEnv", "RestToRestEnv", "TipReachEnv", "TipTrackEnv", "RestToRestVectorEnv",
           "TipReachVectorEnv", "TipTrackVectorEnv", "Engine", "Randomization", "RANDOMIZABLE", "SENSORS",
           "DEFAULT_SENSORS", "RestToRest", "TipReach", "ENV_IDS"]

ENV_IDS = {
    "flexarm/RestToRest-v0": ("RestToRestEnv", "RestToRestVectorEnv"),
    "flexarm/TipReach-v0": ("TipReachEnv", "TipReachVectorEnv"),
    "flexarm/TipTrack-v0": ("TipTrackEnv", "TipTrackVectorEnv"),
}


def _register() -> None:
    for env_id, (single, vector) in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(id=env_id, entry_point=f"flexarm.envs.single:{single}",
                           vector_entry_point=f"flexarm.envs.vector:{vector}")


_register()

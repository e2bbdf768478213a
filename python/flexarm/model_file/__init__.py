"""Model files: an arm described in TOML, as a dict, or by a preset name.

A model file holds the parameters of docs/theory.md §1 (links, hubs, payload,
gravity, modes, damping, tip-body overrides) and, optionally, the torque input
and simulation settings of a run. The schema is defined once, in
:data:`SCHEMA` (:mod:`.schema`); the reader (:mod:`.reader`) validates against
it and every error is a :class:`ModelFileError` naming the file, the key
(``links[1].flexural_rigidity``) and what was expected. No physics here: a
rectangular ``section`` is turned into ρ and EI by the C++
``Link.rectangular``. The writer (:mod:`.writer`) turns an arm back into a
dict and TOML; :mod:`.building` builds arms and reads files and presets, :mod:`.loading` loads them;
:mod:`.torques` builds the torque inputs.

Example (all SI units)::

    name = "my-arm"
    gravity = [0.0, 0.0]          # m/s², in the plane of motion

    [[links]]
    length = 0.5                  # m
    mass_per_length = 0.2         # kg/m
    flexural_rigidity = 1.0       # N m²
    modes = 2
    damping_ratio = 0.01          # one value, or a list of `modes` values

    [[links]]
    length = 0.4
    modes = 2
    section = { width = 0.04, depth = 0.02, youngs_modulus = 200e9, density = 7800 }

    [[hubs]]                      # one per link (may be omitted: massless hubs)
    inertia = 0.1                 # kg m²

    [[hubs]]
    mass = 1.0
    inertia = 0.1
    # optional: an elastic joint (docs/theory.md §21); without it the joint is rigid
    joint = { stiffness = 5.0, rotor_inertia = 1e-4, gear_ratio = 20.0, damping = 0.01 }

    [payload]
    mass = 0.1
    inertia = 0.0005

    [[torques]]                   # optional: the inputs of `flexarm simulate`,
    type = "bang-bang"            # one table per joint
    amplitude = 0.1               # N m
    switch_time = 0.5             # s
    end_time = 1.0                # s

    [[torques]]
    type = "constant"
    value = 0.0

    [simulation]                  # optional
    t_end = 2.0
    dt = 1e-4
    method = "rk4"
"""

from __future__ import annotations

from .loading import ModelFile, arm_from_dict, load_arm, load_model, model_from_dict
from .reader import read_model_dict
from .schema import (
    DEFAULT_MODES,
    HUB_FIELDS,
    JOINT_FIELDS,
    LINK_FIELDS,
    MAX_MODES,
    PAYLOAD_FIELDS,
    ROTOR_MODELS,
    SCHEMA,
    SECTION_FIELDS,
    SIMULATION_FIELDS,
    TOP_FIELDS,
    TORQUE_TYPES,
    Field,
    ModelFileError,
)
from .torques import make_torque, make_torques, parse_torque_option
from .writer import arm_to_dict, arm_to_toml, dumps_toml

__all__ = [
    "ModelFileError",
    "ModelFile",
    "SCHEMA",
    "JOINT_FIELDS",
    "arm_from_dict",
    "arm_to_dict",
    "arm_to_toml",
    "dumps_toml",
    "load_arm",
    "load_model",
    "make_torque",
    "make_torques",
    "model_from_dict",
    "parse_torque_option",
    "read_model_dict",
    "TORQUE_TYPES",
]

"""The schema of model files: each key once, with its unit, default and check.

:data:`SCHEMA` maps each table of a model file to its fields;
:data:`TORQUE_TYPES` maps each torque input type to its class in
:mod:`flexarm` and its parameters. :class:`ModelFileError` is the one error
every check raises.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

class ModelFileError(ValueError):
    """A model file (or dict) that does not follow the schema.

    ``str(err)`` is one line: ``<source>: <key>: <problem>; expected <what>``.
    ``err.source``, ``err.key`` and ``err.expected`` hold the parts.
    """

    def __init__(self, source: str, key: str, problem: str, expected: str = ""):
        self.source = source
        self.key = key
        self.problem = problem
        self.expected = expected
        where = f"{source}: {key}: " if key else f"{source}: "
        text = where + problem + (f"; expected {expected}" if expected else "")
        super().__init__(text)


@dataclass(frozen=True)
class Field:
    kind: str  # "positive", "accuracy", "non_negative", "int", "whole", "count", "str", "vector2", "ratio", "table", "float_list"
    unit: str = ""
    default: Any = None
    required: bool = False
    doc: str = ""


LINK_FIELDS: dict[str, Field] = {
    "length": Field("positive", "m", required=True, doc="link length l"),
    "mass_per_length": Field("positive", "kg/m", doc="ρ (or give `section`)"),
    "flexural_rigidity": Field("positive", "N m²", doc="EI (or give `section`)"),
    "modes": Field("count", "", doc="number of assumed modes, 0 = rigid (default: top-level `modes`, else 2)"),
    "damping_ratio": Field("ratio", "", default=0.0, doc="modal damping ζ: one value or a list of `modes` values"),
    "tip_mass": Field("non_negative", "kg", doc="override of the tip mass M_L the mode shapes see"),
    "tip_inertia": Field("non_negative", "kg m²", doc="override of the tip inertia J_L the mode shapes see"),
    "section": Field("table", "", doc="rectangular solid section {width, depth, youngs_modulus, density}"),
}
SECTION_FIELDS: dict[str, Field] = {
    "width": Field("positive", "m", required=True),
    "depth": Field("positive", "m", required=True, doc="dimension in the bending direction"),
    "youngs_modulus": Field("positive", "Pa", required=True),
    "density": Field("positive", "kg/m³", required=True),
}
HUB_FIELDS: dict[str, Field] = {
    "mass": Field("non_negative", "kg", default=0.0),
    "inertia": Field("non_negative", "kg m²", default=0.0),
    "friction": Field("non_negative", "N m s/rad", default=0.0),
    "torque_limit": Field("positive", "N m", doc="largest |τ| of the joint's motor (absent: no limit); "
                          "used by planners, controllers and flexarm.envs; simulate clips to it only with clip_torques=True"),
    "joint": Field("table", "", doc="an elastic joint {stiffness, rotor_inertia, gear_ratio, damping, motor_friction, "
                   "rotor} (docs/theory.md §21); absent: a rigid joint"),
}
JOINT_FIELDS: dict[str, Field] = {
    "stiffness": Field("positive", "N m/rad", required=True, doc="joint spring k, on q_m − θ"),
    "rotor_inertia": Field("positive", "kg m²", required=True, doc="motor rotor inertia J_m about its axis"),
    "gear_ratio": Field("positive", "", default=1.0, doc="r = rotor angle / link-side motor angle"),
    "damping": Field("non_negative", "N m s/rad", default=0.0, doc="joint damper d, on q̇_m − θ̇"),
    "motor_friction": Field("non_negative", "N m s/rad", default=0.0, doc="motor-side viscous friction b_m on q̇_m"),
    "rotor": Field("str", "", default="reduced", doc="'reduced' (rotor energy from its own spin) or 'complete'"),
}
ROTOR_MODELS = ("reduced", "complete")
PAYLOAD_FIELDS: dict[str, Field] = {
    "mass": Field("non_negative", "kg", default=0.0),
    "inertia": Field("non_negative", "kg m²", default=0.0),
}
SIMULATION_FIELDS: dict[str, Field] = {
    "t_end": Field("positive", "s", doc="end time"),
    "dt": Field("positive", "s", doc="fixed time step (fixed-step methods) or output interval of dopri5; "
                "leave out for the tolerance mode"),
    "tolerance": Field("accuracy", "", doc="accuracy target of the tolerance mode: every signal's estimated "
                       "error at most this fraction of its range (docs/theory.md §11.1); not with dt"),
    "output_dt": Field("positive", "s", doc="output spacing of the tolerance mode (default 1 ms)"),
    "method": Field("str", "", doc="integrator name, as flexarm.simulate's `method`"),
    "q0": Field("float_list", "", doc="initial q, length arm.dof"),
    "qd0": Field("float_list", "", doc="initial q̇, length arm.dof"),
    "record_every": Field("whole", "", doc="record every k-th step (>= 1)"),
    "rtol": Field("positive", "", doc="relative tolerance of dopri5"),
    "atol": Field("positive", "", doc="absolute tolerance of dopri5"),
    "rho_inf": Field("non_negative", "", doc="spectral radius at infinite frequency of generalized_alpha, in [0, 1]"),
    "tangent": Field("str", "", doc="Newton matrix of generalized_alpha: 'exact' (the default) or 'modified' "
                     "(the inertial forces' tangent left out)"),
    "clip_torques": Field("bool", "", doc="clip every joint torque to its hub's torque_limit during the run "
                          "(default false: simulate never clips by itself)"),
}
TOP_FIELDS: dict[str, Field] = {
    "name": Field("str"),
    "description": Field("str"),
    "gravity": Field("vector2", "m/s²", default=(0.0, 0.0)),
    "geometry": Field("str", "", doc="geometric level: 'linear', 'stiffened' (the default) or 'exact' "
                                     "(docs/theory.md §3, §8, §19)"),
    "geometric_stiffening": Field("bool", "",
                                  doc="the earlier spelling of geometry: true is 'stiffened', false 'linear'"),
    "modes": Field("count", "", doc="default mode count for links that do not set `modes`"),
    "links": Field("table", required=True, doc="array of link tables [[links]]"),
    "hubs": Field("table", doc="array of hub tables [[hubs]], one per link"),
    "payload": Field("table"),
    "torques": Field("table", doc="array of torque tables [[torques]], one per joint"),
    "simulation": Field("table"),
}
SCHEMA = {
    "top": TOP_FIELDS,
    "links": LINK_FIELDS,
    "links.section": SECTION_FIELDS,
    "hubs": HUB_FIELDS,
    "hubs.joint": JOINT_FIELDS,
    "payload": PAYLOAD_FIELDS,
    "simulation": SIMULATION_FIELDS,
}
DEFAULT_MODES = 2
MAX_MODES = 60  # flexarm::max_modes_per_link

# Torque inputs, one per joint (cpp/include/flexarm/torque_inputs.hpp): the
# name in files and on the command line → (class in flexarm, its parameters
# with their kinds; a parameter without a default is required).
TORQUE_TYPES: dict[str, tuple[str, dict[str, Field]]] = {
    "constant": ("Constant", {"value": Field("number", "N m", required=True)}),
    "step": ("Step", {"amplitude": Field("number", "N m", required=True),
                      "time": Field("number", "s", default=0.0)}),
    "bang-bang": ("BangBang", {"amplitude": Field("number", "N m", required=True),
                               "switch_time": Field("non_negative", "s", required=True),
                               "end_time": Field("non_negative", "s", required=True),
                               "start_time": Field("non_negative", "s", default=0.0)}),
    "sine": ("Sine", {"amplitude": Field("number", "N m", required=True),
                      "frequency_hz": Field("non_negative", "Hz", required=True),
                      "phase": Field("number", "rad", default=0.0),
                      "offset": Field("number", "N m", default=0.0)}),
    "table": ("Table", {"times": Field("float_list", "s", required=True),
                        "values": Field("float_list", "N m", required=True),
                        "hold": Field("bool", "", default=False,
                                      doc="true: zero-order hold (piecewise constant), false: linear")}),
    "joint-pd": ("JointPD", {"kp": Field("non_negative", "N m/rad", required=True),
                             "kd": Field("non_negative", "N m s/rad", default=0.0),
                             "target": Field("number", "rad", default=0.0),
                             "feedforward": Field("table", "", doc="a torque profile table (not joint-pd)"),
                             "joint": Field("int", "", doc="joint index read by the controller (default: its own)")}),
}

"""flexarm: dynamics of planar robot arms with flexible links.

The physics (modes, assumed-mode Lagrangian model, integrators, inverse
dynamics) lives in the C++ core ``flexarm._core``; this package adds analysis,
plots, model files and the command line. SI units throughout.
"""

from __future__ import annotations

from ._core import ElasticJoint, Hub, Link, LinkModes, Payload, count_roots_below, frequency_equation, frequency_roots
from .arm import Arm
from .model_file import ModelFile, ModelFileError, load_model
from .presets import list_presets, preset_path
from ._core import BangBang, Constant, JointPD, Sine, Step, Table, generalized_alpha_parameters, output_times, stable_step
from ._core import InputShaper, Shaped, StateFeedback
from .simulation import Trajectory, simulate
from .batch import SimulationError, simulate_batch
from .sweep import sweep
from ._core import DlsResult, JointTrajectory, dls_ik, rigid_end_effector, rigid_jacobian, two_link_ik, two_link_ik_motion
from .trajectories import TaskPath, joint_trajectory_from_path, line, out_and_back, piecewise_linear, spin_up
from .tracking import TrackingResult, track, tracking_step_limit
from .study import StudyResult, study
from .labelled import sweep_to_xarray
from .control import design_shaper, joint_pd_gain, lqr, vibration_modes
from .analysis import sensor_matrix
from .settings import SimulationOptions, method_names
from . import _core
from .identification import IdentificationResult, Measurements, base_parameters, identify, multisine
from .optimal_control import EKF, NMPC, MoveResult, PlanningError, TipInverseResult, closed_loop, plan_move, tip_inverse_dynamics

__version__ = _core.__version__  # one definition: the file VERSION, read by CMake and pyproject


def link_modes(link: Link, tip_mass: float = 0.0, tip_inertia: float = 0.0) -> LinkModes:
    """Solve the modes of one link with a tip body (docs/theory.md §5).

    link: a :class:`Link` (its ``modes`` sets how many); tip_mass M_L [kg] and
    tip_inertia J_L [kg m²] at x = l. Returns a :class:`LinkModes` with
    ``.beta`` [1/m], ``.omega`` [rad/s], ``.frequency_hz`` [Hz] (each of shape
    (modes,)) and ``.shape(x, derivative=0)`` → array (modes, len(x)).
    """
    return LinkModes(link, tip_mass, tip_inertia)


__all__ = [
    "SimulationOptions",
    "method_names",
    "Arm",
    "Hub",
    "ElasticJoint",
    "Payload",
    "Link",
    "LinkModes",
    "count_roots_below",
    "frequency_equation",
    "frequency_roots",
    "link_modes",
    "ModelFile",
    "ModelFileError",
    "load_model",
    "list_presets",
    "preset_path",
    "simulate",
    "Trajectory",
    "BangBang",
    "Step",
    "Constant",
    "Sine",
    "Table",
    "JointPD",
    "generalized_alpha_parameters",
    "output_times",
    "stable_step",
    "simulate_batch",
    "SimulationError",
    "sweep",
    "DlsResult", "JointTrajectory", "dls_ik", "rigid_end_effector", "rigid_jacobian", "two_link_ik",
    "two_link_ik_motion", "TaskPath", "joint_trajectory_from_path", "line", "out_and_back", "piecewise_linear", "spin_up",
    "TrackingResult", "track", "tracking_step_limit", "StudyResult", "study", "sweep_to_xarray",
    "InputShaper", "Shaped", "StateFeedback", "design_shaper", "joint_pd_gain", "lqr", "vibration_modes",
    "sensor_matrix", "identify", "IdentificationResult", "Measurements", "multisine", "base_parameters", "MoveResult", "PlanningError", "plan_move", "NMPC", "closed_loop", "tip_inverse_dynamics", "TipInverseResult", "EKF",
]

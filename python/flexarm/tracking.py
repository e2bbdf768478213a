"""Flexible inverse dynamics along a commanded motion: :func:`track`.

The computation is in C++ (``tracking.hpp``): with the joint motion θ(t)
prescribed, the modal rows of docs/theory.md §4 are integrated by RK4 for the link
vibrations, and the joint rows give the torques. This module wraps the result
in :class:`TrackingResult` and writes it to files.
"""

from __future__ import annotations

import csv
import json
import math
import threading
from dataclasses import dataclass, field
from os import PathLike
from typing import Any

import numpy as np

from . import _core
from .settings import DEFAULT, method_names, resolve
from ._core import JointTrajectory
from .trajectories import TaskPath, joint_trajectory_from_path
from ._checks import finite_number, whole_number


@dataclass
class TrackingResult:
    """Output of :func:`track`: K samples at times ``t``; n links, N = arm.dof.

    - ``q``, ``qd``, ``qdd`` (K, N): joint angles prescribed, modal coordinates integrated, then the
      motor coordinate q_m of each elastic joint (docs/theory.md §21.7);
    - ``tau`` (K, n) joint inputs [N m]: the motor torque (after the gear) of an elastic joint;
    - ``link_torques`` (K, n): torque on each link's hub [N m] — the joint spring and damper
      k (q_m − θ) + d (q̇_m − θ̇) of an elastic joint, ``tau`` of a rigid one;
    - ``motor_joints``: the elastic joints (their motor coordinates are the last columns of q);
      ``motor_torque_error`` [N m]: estimated largest error of their motor torques from the
      numerical differentiation of the link torques;
    - ``reaction_forces`` (K, n, 2): world-frame force [N] at each joint on everything beyond it (gravity included);
    - ``tip_deflections`` (K, n): w_i(l_i) [m];
    - ``end_effector``, ``end_effector_velocity``, ``end_effector_acceleration`` (K, 2): the deformed arm's tip;
    - ``commanded_end_effector`` (K, 2): the rigid arm at θ(t) (the commanded path);
    - ``com_position``, ``com_velocity``, ``com_acceleration`` (K, n, 2): link centres of mass;
    - ``dt`` (RK4 step), ``record_every``, ``steps``, ``stable_step`` (2.78/ω_max [s]);
    - ``metadata``: ``mode_counts`` (modes of each link) and ``path`` (the TaskPath, if one was given).

    :meth:`to_xarray` / :meth:`to_pandas` give labelled copies (see :mod:`flexarm.labelled`).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    reaction_forces: np.ndarray
    tip_deflections: np.ndarray
    end_effector: np.ndarray
    end_effector_velocity: np.ndarray
    end_effector_acceleration: np.ndarray
    commanded_end_effector: np.ndarray
    com_position: np.ndarray
    com_velocity: np.ndarray
    com_acceleration: np.ndarray
    dt: float
    record_every: int
    steps: int
    stable_step: float
    static_iterations: int = 0
    link_torques: np.ndarray | None = None
    motor_joints: tuple = ()
    motor_torque_error: float = 0.0
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.link_torques is None:
            self.link_torques = self.tau
        self.motor_joints = tuple(int(j) for j in np.ravel(np.asarray(self.motor_joints, dtype=np.int64)))

    @property
    def n_links(self) -> int:
        return self.tau.shape[1]

    @property
    def theta(self) -> np.ndarray:
        """Joint angles (K, n) [rad]."""
        return self.q[:, : self.n_links]

    @property
    def link_dof(self) -> int:
        """n + Σ modes: the columns of q before the motor coordinates."""
        return self.q.shape[1] - len(self.motor_joints)

    @property
    def modal_coordinates(self) -> np.ndarray:
        """δ (K, Σ modes)."""
        return self.q[:, self.n_links : self.link_dof]

    @property
    def motor_angles(self) -> np.ndarray:
        """q_m (K, number of elastic joints) [rad, link side], in the order of ``motor_joints``."""
        return self.q[:, self.link_dof :]

    @property
    def deviation(self) -> np.ndarray:
        """End effector minus commanded path (K, 2) [m]."""
        return self.end_effector - self.commanded_end_effector

    @property
    def deviation_norm(self) -> np.ndarray:
        """|deviation| (K,) [m]."""
        return np.linalg.norm(self.deviation, axis=1)

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns (one value per sample) for tables and CSV."""
        n, N, L = self.n_links, self.q.shape[1], self.link_dof

        def name(k: int, rate: str) -> str:
            if k < n:
                return f"theta{rate}_{k}"
            if k < L:
                return f"delta{rate}_{k - n}"
            return f"motor{rate}_{self.motor_joints[k - L]}"

        cols: dict[str, np.ndarray] = {"t": self.t}
        for rate, arr in (("", self.q), ("_dot", self.qd), ("_ddot", self.qdd)):
            for k in range(N):
                cols[name(k, rate)] = arr[:, k]
        for i in range(n):
            cols[f"tau_{i}"] = self.tau[:, i]
        for i in self.motor_joints:
            cols[f"link_torque_{i}"] = self.link_torques[:, i]
        for i in range(n):
            cols[f"reaction_{i}_x"] = self.reaction_forces[:, i, 0]
            cols[f"reaction_{i}_y"] = self.reaction_forces[:, i, 1]
        for i in range(n):
            cols[f"tip_deflection_{i}"] = self.tip_deflections[:, i]
        for name, arr in (("ee", self.end_effector), ("ee_vel", self.end_effector_velocity),
                          ("ee_acc", self.end_effector_acceleration), ("commanded", self.commanded_end_effector),
                          ("deviation", self.deviation)):
            cols[f"{name}_x"] = arr[:, 0]
            cols[f"{name}_y"] = arr[:, 1]
        for i in range(n):
            for name, arr in (("com", self.com_position), ("com_vel", self.com_velocity), ("com_acc", self.com_acceleration)):
                cols[f"{name}_{i}_x"] = arr[:, i, 0]
                cols[f"{name}_{i}_y"] = arr[:, i, 1]
        return cols

    def to_dataframe(self):
        """The columns as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    def to_xarray(self, mode_counts=None):
        """An :class:`xarray.Dataset` with dimensions time, joint, link, mode, axis; units and the
        run's settings as attributes (layout in :mod:`flexarm.labelled`; needs
        ``pip install 'flexarm[xarray]'``). mode_counts: modes of each link, when the result
        does not know them (one read from an old .npz)."""
        from ._labels import tracking_to_xarray

        return tracking_to_xarray(self, mode_counts)

    def to_pandas(self, mode_counts=None):
        """A wide :class:`pandas.DataFrame` indexed by time (columns theta[i], delta[i,j], tau[i], …;
        units in ``.attrs["units"]``; see :mod:`flexarm.labelled`)."""
        from ._labels import tracking_to_pandas

        return tracking_to_pandas(self, mode_counts)

    def to_csv(self, path: str | PathLike[str]) -> None:
        """Write one row per sample (header: the names of :meth:`columns`)."""
        cols = self.columns()
        names = list(cols)
        data = np.column_stack([cols[k] for k in names])
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(names)
            for row in data:
                w.writerow([repr(float(x)) for x in row])

    def to_npz(self, path: str | PathLike[str]) -> None:
        """Write every array, the scalars and the metadata (what JSON can hold: the tolerance mode's
        estimate, the method, the mode counts; not a TaskPath object) to a NumPy .npz file under
        exactly this name (see :meth:`from_npz`)."""
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        scalars = {k: np.asarray(getattr(self, k)) for k in _SCALARS}
        extra = {"motor_joints": np.asarray(self.motor_joints, dtype=np.int64)}
        if self.metadata.get("mode_counts") is not None:
            extra["mode_counts"] = np.asarray(self.metadata["mode_counts"], dtype=np.int64)
        meta = {}
        for key, value in self.metadata.items():
            try:
                json.dumps(value)
            except (TypeError, ValueError):
                continue
            meta[key] = value
        extra["metadata"] = np.array(json.dumps(meta))
        with open(path, "wb") as fh:  # the name as given (np.savez appends .npz to "run.NPZ")
            np.savez(fh, **arrays, **scalars, **extra)

    @classmethod
    def from_npz(cls, path: str | PathLike[str]) -> "TrackingResult":
        with np.load(path) as d:
            kw = {k: np.array(d[k]) for k in _ARRAYS if k in d.files}
            kw.update({k: d[k].item() for k in _SCALARS if k in d.files})
            if "motor_joints" in d.files:
                kw["motor_joints"] = tuple(int(j) for j in d["motor_joints"])
            if "metadata" in d.files:
                kw["metadata"] = json.loads(str(d["metadata"]))
            elif "mode_counts" in d.files:  # written before the metadata was stored
                kw["metadata"] = {"mode_counts": [int(m) for m in d["mode_counts"]]}
        return cls(**kw)


_ARRAYS = ("t", "q", "qd", "qdd", "tau", "reaction_forces", "tip_deflections", "end_effector", "end_effector_velocity",
           "end_effector_acceleration", "commanded_end_effector", "com_position", "com_velocity", "com_acceleration",
           "link_torques")
_SCALARS = ("dt", "record_every", "steps", "stable_step", "static_iterations", "motor_torque_error")


def tracking_step_limit(arm, joint_trajectory=None) -> float:
    """Largest RK4 step [s] :func:`track` accepts (2.78/ω_max of the joints-locked modes).

    joint_trajectory: a :class:`JointTrajectory` (configurations sampled along it),
    joint angles (n,), or None (straight arm). inf when every link is rigid.
    """
    return _core.tracking_step_limit(arm, joint_trajectory)


# A worker thread that runs track() for a sweep sets CANCEL.event (a threading.Event): signals
# reach only the main thread, so a Ctrl-C there sets the event and the worker's run stops at its
# next poll (as KeyboardInterrupt) instead of running to its end.
CANCEL = threading.local()


def track(arm, joint_trajectory, dt: float | None = None, *, record_every: int = DEFAULT, t_end: float | None = None,
          initial_modes: str = "static", check_stability: bool = DEFAULT, elbow: str = "down",
          method: str = DEFAULT, rho_inf: float = DEFAULT, tolerance: float = DEFAULT,
          output_dt: float = DEFAULT) -> TrackingResult:
    """Joint torques that make `arm` follow a commanded motion (flexible inverse dynamics).

    joint_trajectory: a :class:`JointTrajectory` (θ(t) prescribed), or a
    :class:`~flexarm.trajectories.TaskPath`, turned into one by the rigid-arm
    inverse kinematics with `elbow`, sampled at the RK4 stage times of `dt`
    (so the joint motion is exact wherever it is evaluated).
    dt: RK4 step [s], at most :func:`tracking_step_limit` (ValueError otherwise,
    giving the largest stable step). record_every: output every k-th step
    (and the last). t_end: stop before the trajectory's end [s].
    initial_modes: "static" (the links start in their static deflection
    under gravity and the initial joint motion) or "zero".
    method: "rk4" (default; dt at most :func:`tracking_step_limit`) or
    "generalized_alpha" ("genalpha"): the implicit Chung–Hulbert method on the
    modal rows, second order, no stability limit (dt set by accuracy), with
    spectral radius rho_inf in [0, 1]. Settings left out (``DEFAULT``) take the
    defaults of :class:`flexarm.SimulationOptions`.

    tolerance: instead of dt, an accuracy target (the default, 1e-3, when dt is not given;
    docs/theory.md §11.1): the step is chosen so that the torques, the tip deflections and the end
    effector each have an estimated global error of at most this fraction of their range (floors
    1e-6 N m, 1e-6 m); output every output_dt seconds (default 1 ms). The result's metadata holds
    ``error_estimate`` (per signal), ``error_time``, ``run_steps`` and ``total_steps``.

    Rigid links (0 modes) give exactly the rigid-arm inverse dynamics.

    Elastic joints (docs/theory.md §21.7, reduced rotor model): the links are tracked with their
    joints made rigid, which gives the link-side torques ``link_torques``; the motor angle is
    q_m = θ + e with k e + d ė = link torque, and ``tau`` holds the motor torques
    J_m r² q̈_m + b_m q̇_m + link torque. The trajectory must be C⁴ (profile 'nonic'; a task path
    is refused), else ValueError.
    """
    given_tolerance = tolerance is not DEFAULT and tolerance is not None
    given_output_dt = output_dt is not DEFAULT and output_dt is not None
    s = resolve(record_every=record_every, check_stability=check_stability, method=method, rho_inf=rho_inf)
    record_every, check_stability, method, rho_inf = (s["record_every"], s["check_stability"], s["method"],
                                                      s["rho_inf"])
    if t_end is not None:
        finite_number("t_end", t_end, expected="the end time of the tracked motion [s], a finite number within "
                      "the trajectory, or None for the trajectory's end")
    if dt is None:
        return _track_to_tolerance(arm, joint_trajectory, tolerance if given_tolerance else _core.default_tolerance,
                                   output_dt if given_output_dt else None,
                                   dict(t_end=t_end, initial_modes=initial_modes, check_stability=check_stability,
                                        elbow=elbow, method=method, rho_inf=rho_inf), record_every)
    if given_tolerance or given_output_dt:
        raise ValueError(f"dt = {dt!r} and tolerance/output_dt are both given: pass dt for a fixed step or "
                         "tolerance (and output_dt) for an accuracy target, not both")
    whole_number("record_every", record_every)
    try:
        dt_value = float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"dt = {dt!r} is invalid: expected a positive step [s]") from None
    if not np.isfinite(dt_value) or dt_value <= 0:
        raise ValueError(f"dt = {dt!r} is invalid: expected a positive finite step [s]")
    if initial_modes not in ("static", "zero"):
        raise ValueError(f"initial_modes = {initial_modes!r} is invalid: expected 'static' or 'zero'")
    metadata: dict[str, Any] = {"mode_counts": [int(arm.mode_count(i)) for i in range(arm.n_links)]}
    if isinstance(joint_trajectory, TaskPath):
        if arm.n_elastic:
            raise ValueError("joint_trajectory = a TaskPath is invalid for an arm with elastic joints "
                             f"{list(arm.elastic_joints)}: its sampled joint motion is only C², and the motor "
                             "torques need C⁴; give a JointTrajectory with profile='nonic'")
        metadata["path"] = joint_trajectory
        joint_trajectory = joint_trajectory_from_path(joint_trajectory, arm, dt_value, elbow)
    elif not isinstance(joint_trajectory, JointTrajectory):
        raise ValueError(f"joint_trajectory = {joint_trajectory!r} is invalid: expected a JointTrajectory or a TaskPath")
    if joint_trajectory.joints != arm.n_links:
        raise ValueError(f"joint_trajectory has {joint_trajectory.joints} joints, expected {arm.n_links} (one per link of the arm)")
    if not isinstance(method, str):
        raise ValueError(f"method = {method!r} is invalid: expected 'rk4' or 'generalized_alpha'")
    d = _core.track(arm, joint_trajectory, dt_value, int(record_every), t_end, initial_modes, bool(check_stability),
                    method, float(rho_inf), getattr(CANCEL, "event", None))
    n = arm.n_links
    K = d["t"].shape[0]
    return TrackingResult(
        t=d["t"], q=d["q"], qd=d["qd"], qdd=d["qdd"], tau=d["tau"],
        reaction_forces=d["reaction_forces"].reshape(K, n, 2),
        tip_deflections=d["tip_deflections"],
        end_effector=d["end_effector"], end_effector_velocity=d["end_effector_velocity"],
        end_effector_acceleration=d["end_effector_acceleration"],
        commanded_end_effector=d["commanded_end_effector"],
        com_position=d["com_position"].reshape(K, n, 2), com_velocity=d["com_velocity"].reshape(K, n, 2),
        com_acceleration=d["com_acceleration"].reshape(K, n, 2),
        dt=d["dt"], record_every=d["record_every"], steps=d["steps"], stable_step=d["stable_step"],
        static_iterations=d["static_iterations"], link_torques=d["link_torques"],
        motor_joints=tuple(arm.elastic_joints), motor_torque_error=d["motor_torque_error"],
        metadata={**metadata, "method": d["method"], "rho_inf": d["rho_inf"]},
    )


def _track_to_tolerance(arm, joint_trajectory, tolerance, output_dt, options: dict, record_every) -> TrackingResult:
    """track() in the tolerance mode: the climb of simulate's tolerance mode over fixed-step runs (flexarm._richardson)."""
    from . import _richardson

    tol = _richardson.check_tolerance(tolerance)
    if record_every != 1:
        raise ValueError(f"record_every = {record_every!r} is only used with a fixed dt: with a tolerance the "
                         "output spacing is output_dt")
    if isinstance(joint_trajectory, TaskPath):
        start, end = float(joint_trajectory.start_time), float(joint_trajectory.end_time)
    elif isinstance(joint_trajectory, JointTrajectory):
        start, end = float(joint_trajectory.start_time), float(joint_trajectory.end_time)
    else:
        raise ValueError(f"joint_trajectory = {joint_trajectory!r} is invalid: expected a JointTrajectory or a TaskPath")
    if options["t_end"] is not None:
        end = float(options["t_end"])
    span = end - start
    if not span > 0:
        raise ValueError(f"t_end = {options['t_end']!r} is invalid: expected a time after the trajectory's start")
    spacing = 0.0
    if output_dt is not None:
        try:
            spacing = float(output_dt)
        except (TypeError, ValueError):
            raise ValueError(f"output_dt = {output_dt!r} is invalid: expected an output spacing > 0 [s] "
                             "(or None for the default)") from None
    H = _core.output_spacing(span, spacing)
    intervals = round(span / H)
    path = None
    if isinstance(joint_trajectory, TaskPath) and arm.n_links != 2 and not arm.n_elastic:
        # n ≠ 2 links: the damped least squares warm-start from the previous sample, so the joint
        # motion (its null-space part) depends on the sample spacing, and runs at different steps
        # would track different motions (a 3-link line: estimates 50-200x below the differences
        # to a finer run). One joint motion for every run, sampled finely (θ̇, θ̈ come from a
        # quintic spline for n ≠ 2 anyway, not from the exact IK at the stage times). Its knots,
        # every H/16, hold the stage times of the runs at 1, 2, 4 and 8 steps per output interval.
        path = joint_trajectory
        joint_trajectory = joint_trajectory_from_path(path, arm, H / 8, options["elbow"])

    method = options["method"]
    order = {"rk4": 4}.get(method_names().get(method, method) if isinstance(method, str) else method, 2)
    k0 = 1
    if order == 4:
        limit = tracking_step_limit(arm, joint_trajectory if isinstance(joint_trajectory, JointTrajectory) else None)
        if math.isfinite(limit):
            k0 = max(1, math.ceil(H / limit - 1e-9))
    n = arm.n_links
    floors = {**{f"tau[{i}]": 1e-6 for i in range(n)}, **{f"tip_deflection[{i}]": 1e-6 for i in range(n)},
              "end_effector_x": 1e-6, "end_effector_y": 1e-6}

    def run(k: int):
        r = track(arm, joint_trajectory, H / k, record_every=k, **options)
        signals = {**{f"tau[{i}]": r.tau[:, i] for i in range(n)},
                   **{f"tip_deflection[{i}]": r.tip_deflections[:, i] for i in range(n)},
                   "end_effector_x": r.end_effector[:, 0], "end_effector_y": r.end_effector[:, 1]}
        return r, signals, r.t

    result, est, ks = _richardson.drive(run, k0, intervals, tol, order, floors, f"track ({method})", H)
    if path is not None:
        result.metadata["path"] = path
    result.metadata.update({
        "tolerance": tol, "output_dt": H, "error_estimator": "richardson",
        "error_estimate": {name: v[0] for name, v in est["signals"].items()},
        "error_time": {name: v[1] for name, v in est["signals"].items()},
        "signal_scale": {name: v[2] for name, v in est["signals"].items()},
        "run_steps": [H / k for k in ks], "total_steps": int(sum(k * intervals for k in ks)),
    })
    return result


__all__ = ["TrackingResult", "track", "tracking_step_limit"]

"""Simulation of the arm under joint torques, and the recorded trajectory.

:func:`simulate` runs entirely in C++ (``flexarm._core.simulate``): the
integrator, the torque profiles and the recording. Only a Python callable
passed as ``torques`` is called from the loop (once per integrator stage plus
once per recorded sample, holding the GIL), the slow path: about 4x slower
than the C++ profiles for a trivial function on the two-link arm, and slower
still for real Python controllers. Prefer the profiles, ``JointPD`` or a
sampled array.

:class:`Trajectory` holds the arrays and the run's metadata and saves to and
loads from ``.npz`` and ``.csv`` files.
"""

from __future__ import annotations

import json
from os import PathLike
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from . import _core
from ._labels import trajectory_fields_from_xarray, trajectory_to_pandas, trajectory_to_xarray
from .settings import DEFAULT, simulation_settings
from ._checks import is_real

__all__ = ["simulate", "Trajectory"]

_FORMAT = "flexarm-trajectory"
_FORMAT_VERSION = 1


_TOLERANCE_KEYS = ("tolerance", "output_dt", "error_estimator", "error_estimate", "error_time", "signal_scale",
                   "run_steps", "total_steps", "total_evaluations")


def simulate(
    arm,
    torques: Sequence[Any] | np.ndarray | Callable[[float, np.ndarray, np.ndarray], Any],
    t_end: float,
    dt: float | None = None,
    q0=None,
    qd0=None,
    method: str = DEFAULT,
    record_every: int = DEFAULT,
    rtol: float = DEFAULT,
    atol: float = DEFAULT,
    check_stability: bool = DEFAULT,
    rho_inf: float = DEFAULT,
    *,
    tolerance: float = DEFAULT,
    output_dt: float = DEFAULT,
    angle_floor: float = DEFAULT,
    length_floor: float = DEFAULT,
    torque_floor: float = DEFAULT,
    monitor_interval: int = DEFAULT,
    max_steps: int = DEFAULT,
    clip_torques: bool = DEFAULT,
    tangent: str = DEFAULT,
    threads: int = DEFAULT,
) -> "Trajectory":
    """Simulate the arm from t = 0 to t_end under joint torques (docs/theory.md §4).

    Two modes:

    - **tolerance-driven** (``tolerance=...``, and the default when neither ``dt``
      nor ``tolerance`` is given, with ``tolerance=1e-3``; docs/theory.md §11.1):
      the method and the step are chosen so that every recorded signal (hub
      angles, tip deflections, end-effector coordinates, torques) has an
      estimated global error of at most ``tolerance`` of its range over the run
      (the range floored at ``angle_floor`` [rad] for angles, ``length_floor``
      [m] for deflections and positions, ``torque_floor`` [N m] for torques).
      The result carries the estimate per signal (:attr:`Trajectory.error_estimate`)
      and the steps used. Output every ``output_dt`` seconds (default 1 ms, or
      t_end/100 below 0.1 s; made slightly smaller when t_end is not a whole
      number of spacings). ``method`` may be None (chosen: rk4 at steps H/k with
      the global estimate of docs/theory.md §11.1; rk8 when RK4's stable step is
      below the output spacing, i.e. modes too fast for the output grid, where
      order 8 needs 2-5x fewer evaluations, docs/theory.md §11.4; generalized-α
      for a damped, stiff arm, §11.3), ``"rk4"``, ``"rk8"``, ``"exponential_rosenbrock"``
      (docs/theory.md §11.3: no stability limit, the fast modes integrated exactly; fewer, dearer
      steps) or ``"generalized_alpha"``. ``max_steps``: the most
      steps one run may take (a target needing more is an error naming the signal).
    - **fixed step** (``dt=...``, exactly as before): dt is the fixed step of
      ``"rk4"`` (default), ``"rk8"``, ``"semi_implicit_euler"``, ``"generalized_alpha"`` and
      ``"exponential_rosenbrock"``;
      for ``"dopri5"`` (adaptive Dormand–Prince 5(4) with tolerances rtol, atol)
      only the spacing of the output times. No error estimate.

    arm: a :class:`flexarm.Arm`.
    torques: one entry per joint, each a profile (:class:`Constant`, :class:`Step`,
        :class:`BangBang`, :class:`Sine`, :class:`Table`, :class:`Shaped`), a
        :class:`JointPD` controller (constant, profile or JointTrajectory target),
        a number (constant torque [N m]) or an array of K torques
        sampled at the output times (:func:`flexarm.output_times`; linear in
        between). Also accepted: a (K, n_links) array of torques at the output
        times, a :class:`StateFeedback` (whole-arm law τ = τ_ff − K (x − x_ref),
        in C++), or a Python callable ``f(t, q, qd) -> tau`` (n_links values) —
        the slow path, called from the integration loop. A callable that jumps
        (bang-bang, a switched law) gives its jump times as the attribute
        ``f.breakpoints = [t1, t2, ...]``: steps then end on them, as on a
        profile's switches. Undeclared jumps fall inside steps, where no method
        sees them: the fixed-step error becomes O(h) and the tolerance mode's
        estimate of it is not reliable (docs/theory.md §11.1).
    t_end: duration [s] (> 0).
    method: ``"rk4"`` (default with dt), ``"rk8"`` (fixed-step order 8 on the
        Dormand–Prince 8(5,3) tableau, 12 evaluations a step, stable while
        ω h < 5.86), ``"semi_implicit_euler"`` (``"euler"``),
        ``"dopri5"`` (``"rk45"``) or ``"generalized_alpha"`` (``"genalpha"``,
        ``"generalized-alpha"``): the implicit Chung–Hulbert method, order 2,
        without a stability limit. Its Newton matrix includes M, K, D and the
        JointPD gains; a Python callable contributes no derivatives (it still
        works, converging more slowly if it is stiff). ``"exponential_rosenbrock"``
        (``"exprb32"``): exprb32, order 3, on the exact Jacobian (docs/theory.md §11.3); exact
        for the arm's linearisation over each step, so no stability limit and no numerical
        damping or phase error of the fast modes; each step costs one Jacobian and two small
        matrix exponentials (about 7x an RK4 step at 2 modes per link, 20x at 12).
    rho_inf: generalized_alpha's spectral radius at infinite frequency, in
        [0, 1] (default 0.8): 1 adds no numerical damping (energy conserved to
        second order), lower values damp the unresolved high modes faster.
    tangent: generalized_alpha's Newton matrix: ``"exact"`` (default; every term of the
        equations differentiated by dual numbers, quadratic convergence) or ``"modified"``
        (without the inertial forces' tangent; converges linearly and fails on fast, light
        arms; docs/theory.md §10). The solution is the same to the Newton tolerance.
    q0, qd0: initial q and q̇ (arm.dof entries each; default zero).
    record_every: record every record_every-th step (t_end is always recorded); fixed step only.
    check_stability: refuse a fixed dt of rk4, rk8 or semi_implicit_euler above the
        stability limit of the arm's highest mode with the JointPD gains
        (:func:`flexarm.stable_step`), and stop a run whose step becomes
        unstable along the motion (checked every ``monitor_interval`` steps,
        at least four times over a shorter run and at its end, against the
        linearised equations, 0: never); False integrates anyway.
    threads: tolerance mode only: the threads of its first three runs (steps H/k0, H/2k0, H/4k0,
        made by every climb; docs/theory.md §11.1). Default 0: two when the machine has two hardware
        threads (the finest run on a second thread, the two coarser ones here, about 1.75x less wall
        time; the result is the same to the bit); 1: one after the other. Always one for a Python
        callable and for generalized-α.
    clip_torques: clip every joint torque to the arm's limits
        (``arm.torque_limits``: ``Hub.torque_limit``, :meth:`Arm.with_torque_limits` or
        ``torque_limit`` in the model file) before it drives the arm, for every kind of
        torque source; the recorded torques are the clipped ones. Default False: the
        torques are applied as given. True for an arm without limits is a ValueError.

    Settings left out (``DEFAULT``) take the defaults of :class:`flexarm.SimulationOptions`.

    Returns a :class:`Trajectory` with K samples. Raises ValueError naming the
    argument for bad input, and when the state diverges, the step becomes
    unstable or a tolerance cannot be reached (with the signal and the time).
    """
    st = simulation_settings(dt=dt, method=method, record_every=record_every, rtol=rtol, atol=atol,
                             check_stability=check_stability, rho_inf=rho_inf, tolerance=tolerance,
                             output_dt=output_dt, angle_floor=angle_floor, length_floor=length_floor,
                             torque_floor=torque_floor, monitor_interval=monitor_interval, max_steps=max_steps,
                             clip_torques=clip_torques, tangent=tangent, threads=threads)
    dt_value = _seconds("dt", dt) if st["tolerance"] == 0.0 else 0.0
    run = _core.simulate(arm, torques, _seconds("t_end", t_end), dt_value, q0, qd0, st["method"], st["record_every"],
                         st["rtol"], st["atol"], st["check_stability"], st["rho_inf"], "when_slow", st["tolerance"],
                         st["output_dt"], st["angle_floor"], st["length_floor"], st["torque_floor"],
                         st["monitor_interval"], max(1, st["max_steps"]), st["clip_torques"], st["tangent"],
                         st["threads"])
    return _trajectory_from_run(run, arm)


def _seconds(name: str, value) -> float:
    """A time argument as a float (its range is the core's check); ValueError naming it otherwise."""
    if not is_real(value):
        raise ValueError(f"{name} = {value!r} is invalid: expected a positive finite time [s]")
    return float(value)


def elastic_metadata(arm) -> dict[str, Any]:
    """``elastic_joints`` (joint ids) and ``joint_stiffness`` (k of each) of an arm with elastic
    joints (docs/theory.md §21); empty for a rigid-joint arm, whose metadata stays as it was."""
    ids = [int(i) for i in arm.elastic_joints]
    if not ids:
        return {}
    return {"elastic_joints": ids, "joint_stiffness": [float(arm.hubs[i].joint.stiffness) for i in ids]}


def _trajectory_from_run(run: dict, arm) -> "Trajectory":
    metadata = {key: run[key] for key in ("method", "dt", "t_end", "record_every", "rtol", "atol", "steps",
                                          "rejected_steps", "evaluations", "torques")}
    if run["method"] == "generalized_alpha":
        metadata.update({key: run[key] for key in ("rho_inf", "newton_iterations", "factorizations")})
    if "tolerance" in run:
        metadata.update({key: run[key] for key in _TOLERANCE_KEYS})
        metadata["run_steps"] = [float(h) for h in run["run_steps"]]
    metadata["n_links"] = int(arm.n_links)
    metadata["dof"] = int(arm.dof)
    metadata["mode_counts"] = [int(arm.mode_count(i)) for i in range(arm.n_links)]
    metadata.update(elastic_metadata(arm))
    return Trajectory(run["t"], run["q"], run["qd"], run["tau"], run["energy"], run["end_effector"],
                      run["tip_deflections"], metadata, arm=arm)


class Trajectory:
    """A simulated motion: K samples of the state and what was recorded with it.

    Arrays (SI units): ``t`` (K,) [s]; ``q``, ``qd`` (K, N); ``tau`` (K, n) [N m],
    the torques applied at the recorded states; ``energy`` (K, 2): kinetic T
    and potential U [J]; ``end_effector`` (K, 2) [m]; ``tip_deflections`` (K, n)
    [m], w_i(l_i) of each link. ``metadata``: method, dt, t_end, record_every,
    rtol, atol, steps, rejected_steps, evaluations, torques (descriptions),
    n_links, dof, mode_counts (modes of each link), for generalized_alpha
    rho_inf, newton_iterations and factorizations, for a tolerance-driven run
    tolerance, output_dt, error_estimator, error_estimate, error_time,
    signal_scale (per signal), run_steps (the step of every run made),
    total_steps and total_evaluations (all runs, the estimate's cost
    included), and, once saved or loaded, the arm's model dictionary.

    :meth:`to_xarray` and :meth:`to_pandas` give labelled copies (dimensions
    time, joint, link, mode; see :mod:`flexarm.labelled`).
    """

    _ARRAYS = ("t", "q", "qd", "tau", "energy", "end_effector", "tip_deflections")

    def __init__(self, t, q, qd, tau, energy, end_effector, tip_deflections, metadata=None, arm=None):
        self.t = np.asarray(t, dtype=float)
        self.q = np.asarray(q, dtype=float)
        self.qd = np.asarray(qd, dtype=float)
        self.tau = np.asarray(tau, dtype=float)
        self.energy = np.asarray(energy, dtype=float)
        self.end_effector = np.asarray(end_effector, dtype=float)
        self.tip_deflections = np.asarray(tip_deflections, dtype=float)
        self.metadata = dict(metadata or {})
        self._arm = arm
        K = self.t.shape[0]
        for name in self._ARRAYS:
            a = getattr(self, name)
            if a.shape[0] != K:
                raise ValueError(f"Trajectory.{name} has {a.shape[0]} rows, expected one per time ({K})")

    # -- views -----------------------------------------------------------------
    @property
    def n_links(self) -> int:
        return int(self.tau.shape[1])

    @property
    def dof(self) -> int:
        return int(self.q.shape[1])

    @property
    def hub_angles(self) -> np.ndarray:
        """Joint angles θ (K, n) [rad]."""
        return self.q[:, : self.n_links]

    @property
    def hub_velocities(self) -> np.ndarray:
        """Joint rates θ̇ (K, n) [rad/s]."""
        return self.qd[:, : self.n_links]

    @property
    def elastic_joints(self) -> list[int]:
        """The joints with an elastic joint (docs/theory.md §21), in the order of their motor coordinates."""
        return [int(i) for i in self.metadata.get("elastic_joints", [])]

    @property
    def motor_angles(self) -> np.ndarray:
        """Motor angles q_m (K, n_elastic) [rad, link side], one column per :attr:`elastic_joints`
        entry (the last n_elastic coordinates of q)."""
        ne = len(self.elastic_joints)
        return self.q[:, self.dof - ne:]

    @property
    def motor_velocities(self) -> np.ndarray:
        """Motor rates q̇_m (K, n_elastic) [rad/s]."""
        ne = len(self.elastic_joints)
        return self.qd[:, self.dof - ne:]

    @property
    def joint_torsions(self) -> np.ndarray:
        """Joint-spring torques k (q_m − θ) (K, n_elastic) [N m] of the elastic joints."""
        ids = self.elastic_joints
        k = np.asarray(self.metadata.get("joint_stiffness", []), dtype=float)
        return (self.motor_angles - self.q[:, ids]) * k[None, :]

    @property
    def total_energy(self) -> np.ndarray:
        """T + U (K,) [J]."""
        return self.energy.sum(axis=1)

    @property
    def method(self) -> str | None:
        return self.metadata.get("method")

    @property
    def dt(self) -> float | None:
        return self.metadata.get("dt")

    @property
    def tolerance(self) -> float | None:
        """The accuracy target of a tolerance-driven run (None for a fixed step)."""
        return self.metadata.get("tolerance")

    @property
    def error_estimate(self) -> dict[str, float] | None:
        """A tolerance-driven run's a-posteriori estimate of its global error, per signal
        (theta[i], tip_deflection[i], end_effector_x, end_effector_y, tau[i]): the largest
        |error| over the run relative to max(range, floor) (docs/theory.md §11.1). None for a
        fixed step."""
        return self.metadata.get("error_estimate")

    @property
    def error_time(self) -> dict[str, float] | None:
        """Per signal, the time [s] of the largest estimated error (tolerance-driven runs)."""
        return self.metadata.get("error_time")

    @property
    def max_error_estimate(self) -> float | None:
        """The largest entry of :attr:`error_estimate` (None for a fixed step)."""
        est = self.error_estimate
        return max(est.values()) if est else None

    @property
    def arm(self):
        """The simulated :class:`flexarm.Arm` (rebuilt from the metadata after load), or None."""
        if self._arm is None and self.metadata.get("arm") is not None:
            from .arm import Arm

            self._arm = Arm.from_dict(self.metadata["arm"], source="trajectory metadata")
        return self._arm

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def __repr__(self) -> str:
        span = f"{self.t[0]:g}..{self.t[-1]:g} s" if len(self) else "empty"
        return (f"Trajectory({len(self)} samples, {span}, n_links={self.n_links}, dof={self.dof}, "
                f"method={self.method!r}, dt={self.dt!r})")

    # -- labelled exports ------------------------------------------------------
    def to_xarray(self, mode_counts=None):
        """An :class:`xarray.Dataset`: θ (time, joint), δ (time, link, mode), units and run metadata
        as attributes (layout in :mod:`flexarm.labelled`; needs ``pip install 'flexarm[xarray]'``)."""
        return trajectory_to_xarray(self, mode_counts)

    @classmethod
    def from_xarray(cls, ds) -> "Trajectory":
        """The trajectory of a Dataset made by :meth:`to_xarray`."""
        return cls(*trajectory_fields_from_xarray(ds))

    def to_pandas(self, mode_counts=None):
        """A wide :class:`pandas.DataFrame` indexed by time: columns theta[i], delta[i,j], tau[i], …;
        units and run metadata in ``.attrs`` (see :mod:`flexarm.labelled`)."""
        return trajectory_to_pandas(self, mode_counts)

    # -- files -----------------------------------------------------------------
    def _full_metadata(self) -> dict[str, Any]:
        meta = {"format": _FORMAT, "format_version": _FORMAT_VERSION}
        meta.update(self.metadata)
        if meta.get("arm") is None and self._arm is not None and hasattr(self._arm, "to_dict"):
            meta["arm"] = self._arm.to_dict()
        from ._core import __version__

        meta.setdefault("flexarm_version", __version__)
        return meta

    def _columns(self) -> list[tuple[str, np.ndarray]]:
        n, N = self.n_links, self.dof
        cols = [("t", self.t[:, None])]
        cols += [(f"q[{k}]", self.q[:, k:k + 1]) for k in range(N)]
        cols += [(f"qd[{k}]", self.qd[:, k:k + 1]) for k in range(N)]
        cols += [(f"tau[{i}]", self.tau[:, i:i + 1]) for i in range(n)]
        cols += [("kinetic", self.energy[:, 0:1]), ("potential", self.energy[:, 1:2])]
        cols += [("end_effector_x", self.end_effector[:, 0:1]), ("end_effector_y", self.end_effector[:, 1:2])]
        cols += [(f"tip_deflection[{i}]", self.tip_deflections[:, i:i + 1]) for i in range(n)]
        # elastic joints only (derived, not read back): q_m[i] repeats a q column, torsion[i] = k (q_m − θ)
        for c, i in enumerate(self.elastic_joints):
            cols += [(f"q_m[{i}]", self.motor_angles[:, c:c + 1]), (f"torsion[{i}]", self.joint_torsions[:, c:c + 1])]
        return cols

    def save(self, path: str | PathLike[str]) -> Path:
        """Write to ``.npz`` (arrays + JSON metadata) or ``.csv`` (metadata as a
        ``# metadata:`` JSON comment line, then one column per quantity, full
        precision). Returns the path."""
        path = Path(path)
        meta = self._full_metadata()
        suffix = path.suffix.lower()
        if suffix == ".npz":
            with open(path, "wb") as fh:  # the name as given: np.savez would append .npz to "run.NPZ"
                np.savez(fh, metadata=np.array(json.dumps(meta)),
                         **{name: getattr(self, name) for name in self._ARRAYS})
        elif suffix == ".csv":
            cols = self._columns()
            data = np.hstack([c for _, c in cols]) if len(self) else np.zeros((0, len(cols)))
            header = "\n".join([_FORMAT, "metadata: " + json.dumps(meta), ",".join(name for name, _ in cols)])
            np.savetxt(path, data, delimiter=",", fmt="%.17g", header=header, comments="# ")
        else:
            raise ValueError(f"path = '{path}' is invalid: expected a file name ending in .npz or .csv")
        return path

    @classmethod
    def load(cls, path: str | PathLike[str]) -> "Trajectory":
        """Read a trajectory written by :meth:`save` (.npz or .csv)."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as f:
                missing = [name for name in (*cls._ARRAYS, "metadata") if name not in f.files]
                if missing:
                    raise ValueError(f"{path}: not a flexarm trajectory (missing {', '.join(missing)})")
                meta = json.loads(str(f["metadata"]))
                arrays = {name: f[name] for name in cls._ARRAYS}
        elif suffix == ".csv":
            meta, names = None, None
            with open(path, encoding="utf-8") as fh:
                comments = []
                for line in fh:
                    if not line.startswith("#"):
                        break
                    comments.append(line[1:].strip())
            for line in comments:
                if line.startswith("metadata:"):
                    meta = json.loads(line[len("metadata:"):])
            if meta is None or meta.get("format") != _FORMAT or len(comments) < 3:
                raise ValueError(f"{path}: not a flexarm trajectory CSV (no '# metadata:' line)")
            names = comments[-1].split(",")
            data = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
            if data.shape[1] != len(names):
                raise ValueError(f"{path}: {data.shape[1]} columns but {len(names)} names in the header")
            col = {name: data[:, k] for k, name in enumerate(names)}
            N, n = int(meta["dof"]), int(meta["n_links"])
            arrays = {
                "t": col["t"],
                "q": np.column_stack([col[f"q[{k}]"] for k in range(N)]),
                "qd": np.column_stack([col[f"qd[{k}]"] for k in range(N)]),
                "tau": np.column_stack([col[f"tau[{i}]"] for i in range(n)]),
                "energy": np.column_stack([col["kinetic"], col["potential"]]),
                "end_effector": np.column_stack([col["end_effector_x"], col["end_effector_y"]]),
                "tip_deflections": np.column_stack([col[f"tip_deflection[{i}]"] for i in range(n)]),
            }
        else:
            raise ValueError(f"path = '{path}' is invalid: expected a file name ending in .npz or .csv")
        if meta.get("format") != _FORMAT:
            raise ValueError(f"{path}: not a flexarm trajectory (format = {meta.get('format')!r})")
        metadata = {k: v for k, v in meta.items() if k not in ("format", "format_version")}
        return cls(**arrays, metadata=metadata)

"""Measured time series for identification, and the same signals predicted by a model.

Signals (names are also the CSV column names; links 0-based):

- ``theta[i]`` joint angle [rad], ``theta_dot[i]`` joint rate [rad/s];
- of an elastic joint i (docs/theory.md §21): ``q_m[i]`` motor angle [rad, link side] (the motor
  encoder), ``q_m_dot[i]`` motor rate [rad/s], ``torsion[i]`` joint-spring torque k (q_m − θ) [N m];
- ``tip[i]`` tip deflection w_i(l_i) of link i [m] (in the link's frame);
- ``strain[i]@x:c`` bending strain of link i at distance x [m] from its joint, on the surface at
  distance c [m] from the neutral axis: ε = c·w_i''(x) [-] (positive in tension on the side
  opposite to the bending direction; flip the sign of the data for the other surface);
- ``ee_x``, ``ee_y`` end-effector position [m]; ``acc_x``, ``acc_y`` end-effector acceleration
  [m/s²] in the world frame (gravity not included);
- torques ``tau[i]`` [N m] are the inputs, held constant from one sample to the next.

Each signal has a noise level (its standard deviation, in the signal's units); the fit weighs
every residual by it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Measurements", "predict_signals", "read_csv", "write_csv", "signal_names"]

_SIGNAL = re.compile(r"^(theta|theta_dot|tip|q_m|q_m_dot|torsion)\[(\d+)\]$|^strain\[(\d+)\]@([^:]+):(.+)$|^(ee_x|ee_y|acc_x|acc_y)$")


def _parse_signal(name: str):
    m = _SIGNAL.match(name)
    if m is None:
        raise ValueError(f"signal {name!r} is unknown: expected theta[i], theta_dot[i], tip[i], strain[i]@x:c, "
                         "ee_x, ee_y, acc_x, acc_y, or q_m[i], q_m_dot[i], torsion[i] of an elastic joint i")
    if m.group(1):
        return m.group(1), int(m.group(2)), None, None
    if m.group(3):
        try:
            x, c = float(m.group(4)), float(m.group(5))
        except ValueError:
            raise ValueError(f"signal {name!r}: x and c of strain[i]@x:c must be numbers [m]") from None
        if not (np.isfinite(x) and np.isfinite(c) and c > 0 and x >= 0):
            raise ValueError(f"signal {name!r}: expected x >= 0 and a half-depth c > 0 [m]")
        return "strain", int(m.group(3)), x, c
    return m.group(6), None, None, None


def signal_names(arm, tips: bool = True) -> list[str]:
    """The usual sensor set: every joint angle, every elastic joint's motor angle and, with tips,
    every flexible link's tip deflection."""
    out = [f"theta[{i}]" for i in range(arm.n_links)] + [f"q_m[{i}]" for i in arm.elastic_joints]
    if tips:
        out += [f"tip[{i}]" for i in range(arm.n_links) if arm.mode_count(i) > 0]
    return out


@dataclass
class Measurements:
    """One experiment: times (K+1,) [s] uniformly spaced, torques (K+1, n) [N m] (row k acts over
    [t_k, t_{k+1})), signals {name: (K+1,) values} and noise {name: standard deviation}.

    The experiment starts at rest (q̇ = 0) unless ``initial_state`` (2N,) is given: the joint angles
    are the first sample of the theta signals, the modal coordinates the static deflection.
    """

    times: np.ndarray
    torques: np.ndarray
    signals: dict[str, np.ndarray]
    noise: dict[str, float]
    initial_state: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.times = np.asarray(self.times, dtype=float)
        self.torques = np.asarray(self.torques, dtype=float)
        if self.torques.ndim == 1:
            self.torques = self.torques[:, None]
        self.signals = {k: np.asarray(v, dtype=float) for k, v in self.signals.items()}
        self.noise = {k: float(v) for k, v in self.noise.items()}

    @property
    def dt(self) -> float:
        return float(self.times[1] - self.times[0])

    def validate(self, arm) -> None:
        """ValueError naming the first problem: lengths, NaN, spacing, sizes, noise levels."""
        t = self.times
        if t.ndim != 1 or t.size < 3:
            raise ValueError(f"times has shape {t.shape}: expected (K+1,) with at least 3 samples")
        if not np.all(np.isfinite(t)):
            raise ValueError(f"times has a non-finite value at sample {int(np.argmin(np.isfinite(t)))}")
        d = np.diff(t)
        if np.any(d <= 0):
            raise ValueError(f"times must increase: sample {int(np.argmax(d <= 0)) + 1} does not")
        if np.max(np.abs(d - d[0])) > 1e-6 * d[0]:
            raise ValueError(f"times must be uniformly spaced (one sample interval); found intervals from "
                             f"{d.min():.6g} to {d.max():.6g} s: resample the data first")
        n = arm.n_links
        if self.torques.shape != (t.size, n):
            raise ValueError(f"torques has shape {self.torques.shape}: expected ({t.size}, {n}) — one row per "
                             f"sample of times, one column per joint")
        if not np.all(np.isfinite(self.torques)):
            k, j = np.argwhere(~np.isfinite(self.torques))[0]
            raise ValueError(f"torques tau[{j}] has a non-finite value (NaN or inf) at sample {k} (t = {t[k]:g} s)")
        if not self.signals:
            raise ValueError("no measured signals: expected at least one of theta[i], tip[i], strain[...], ...")
        for name, v in self.signals.items():
            kind, i, x, _ = _parse_signal(name)
            if v.shape != t.shape:
                raise ValueError(f"signal {name} has {v.size} samples: expected {t.size} (the length of times)")
            if not np.all(np.isfinite(v)):
                k = int(np.argmin(np.isfinite(v)))
                raise ValueError(f"signal {name} has a non-finite value (NaN or inf) at sample {k} (t = {t[k]:g} s)")
            if i is not None and i >= n:
                raise ValueError(f"signal {name}: the arm has {n} links (0 to {n - 1})")
            if kind in ("q_m", "q_m_dot", "torsion") and arm.motor_index(i) < 0:
                raise ValueError(f"signal {name}: joint {i} is rigid; motor signals need an elastic joint "
                                 f"(elastic joints: {list(arm.elastic_joints)})")
            if kind in ("tip", "strain") and arm.mode_count(i) == 0:
                raise ValueError(f"signal {name}: link {i} is rigid (0 modes), it has no deflection")
            if kind == "strain" and x > arm.links[i].length:
                raise ValueError(f"signal {name}: x = {x:g} m is beyond the link's length {arm.links[i].length:g} m")
            s = self.noise.get(name)
            if s is None:
                raise ValueError(f"signal {name} has no noise level: give noise[{name!r}] (its standard deviation)")
            if not (np.isfinite(s) and s > 0):
                raise ValueError(f"noise[{name!r}] = {s} is invalid: expected a standard deviation > 0")
        if self.initial_state is not None:
            x0 = np.asarray(self.initial_state, dtype=float)
            if x0.shape != (2 * arm.dof,) or not np.all(np.isfinite(x0)):
                raise ValueError(f"initial_state has shape {x0.shape}: expected ({2 * arm.dof},) finite values (q, q̇)")


def _linear_rows(arm, name: str):
    """(coordinate indices, coefficients) when the signal is linear in q, else None."""
    kind, i, x, c = _parse_signal(name)
    if kind == "theta":
        return [i], np.array([1.0])
    if kind == "q_m":
        return [arm.motor_index(i)], np.array([1.0])
    if kind == "torsion":  # k (q_m − θ) with the model's k
        k = arm.hubs[i].joint.stiffness
        return [arm.motor_index(i), i], np.array([k, -k])
    if kind in ("tip", "strain"):
        lm = arm.modes(i)
        k0 = arm.mode_index(i)
        idx = list(range(k0, k0 + lm.count))
        if kind == "tip":
            return idx, np.asarray(lm.tip_value, dtype=float)
        return idx, c * np.asarray(lm.shape(np.array([x]), 2), dtype=float)[:, 0]
    return None


def predict_signals(arm, states: np.ndarray, torques: np.ndarray, names) -> dict[str, np.ndarray]:
    """The signals `names` of the model `arm` along states (K+1, 2N) = (q, q̇) under torques (K+1, n)."""
    N = arm.dof
    q, qd = states[:, :N], states[:, N:]
    out: dict[str, np.ndarray] = {}
    acc = None
    for name in names:
        kind, i, _, _ = _parse_signal(name)
        lin = _linear_rows(arm, name)
        if lin is not None:
            out[name] = q[:, lin[0]] @ lin[1]
        elif kind == "theta_dot":
            out[name] = qd[:, i].copy()
        elif kind == "q_m_dot":
            out[name] = qd[:, arm.motor_index(i)].copy()
        elif kind in ("ee_x", "ee_y"):
            ee = np.array([arm.end_effector(r) for r in q])
            out[name] = ee[:, 0 if kind == "ee_x" else 1]
        else:
            if acc is None:
                n = arm.n_links
                last = n - 1
                length = arm.links[last].length
                acc = np.array([arm.point_motion(a, b, arm.forward_dynamics(a, b, u), last, length)[2]
                                for a, b, u in zip(q, qd, torques)])
            out[name] = acc[:, 0 if kind == "acc_x" else 1]
    return out


def write_csv(path, data: Measurements) -> None:
    """CSV: a '# noise:' comment line (name=σ ...), then t, tau[i] and the signals as columns."""
    n = data.torques.shape[1]
    cols = ["t"] + [f"tau[{j}]" for j in range(n)] + list(data.signals)
    arr = np.column_stack([data.times, data.torques] + [data.signals[k] for k in data.signals])
    noise = " ".join(f"{k}={v:.17g}" for k, v in data.noise.items())
    with open(path, "w", encoding="utf-8") as f:
        f.write(f"# noise: {noise}\n")
        f.write(",".join(cols) + "\n")
        np.savetxt(f, arr, delimiter=",", fmt="%.17g")


def read_csv(path, noise: dict[str, float] | None = None) -> Measurements:
    """Read the CSV of :func:`write_csv`. Noise levels: the '# noise:' line, overridden by `noise`."""
    levels: dict[str, float] = {}
    header = None
    with open(path, encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if not s:
                continue
            if s.startswith("#"):
                body = s[1:].strip()
                if body == "flexarm-trajectory":  # the marker of Trajectory.save's CSV
                    raise ValueError(
                        f"{path} is a trajectory (the CSV of `flexarm simulate --out` or Trajectory.save), not "
                        "measurements: identify reads the CSV of flexarm.identification.write_csv, a '# noise:' "
                        "line, then t, tau[0], ..., and the measured signals (e.g. theta[0], tip[1]); make one "
                        "with Measurements(t, tau, signals, noise) and write_csv (docs/identification.md)")
                if body.startswith("noise:"):
                    for item in body[len("noise:"):].split():
                        k, _, v = item.partition("=")
                        try:
                            levels[k] = float(v)
                        except ValueError:
                            raise ValueError(f"{path}: line {lineno}: noise level {item!r} is not name=number") from None
                continue
            header = [c.strip() for c in s.split(",")]
            break
        if header is None:
            raise ValueError(f"{path}: no header line (t, tau[0], ..., signals)")
        try:
            arr = np.loadtxt(f, delimiter=",", ndmin=2)
        except ValueError as err:
            raise ValueError(f"{path}: {err}") from None
    if arr.shape[1] != len(header):
        raise ValueError(f"{path}: rows have {arr.shape[1]} values, the header names {len(header)} columns")
    if header[0] != "t":
        raise ValueError(f"{path}: the first column must be t (time [s]), found {header[0]!r}")
    taus = [k for k, c in enumerate(header) if c.startswith("tau[")]
    if not taus:
        raise ValueError(f"{path}: no torque columns tau[0], tau[1], ...")
    order = sorted(taus, key=lambda k: int(header[k][4:-1]))
    sig = {c: arr[:, k] for k, c in enumerate(header) if k and not c.startswith("tau[")}
    levels.update(noise or {})
    return Measurements(arr[:, 0], arr[:, order], sig, {k: levels[k] for k in sig if k in levels})

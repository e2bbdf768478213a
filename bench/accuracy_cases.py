"""The cases of the accuracy tests and benchmarks (docs/theory.md §11.1), shared by
bench/accuracy_references.py (which writes their converged references),
bench/accuracy.py and tests/python/test_accuracy.py.

Arm B: two links 0.5 m, ρ 0.2 kg/m, EI 1 N m²; hubs J 0.01 kg m² (hub 2 mass
0.1 kg); payload 0.05 kg / 1e-5 kg m²; bang-bang 0.1 / 0.05 N m switching at
0.5 s, off at 1 s; geometric stiffening on (the default).
"""

from __future__ import annotations

import numpy as np

import flexarm

OUTPUT_DT = 1e-3  # the default output spacing of the tolerance mode


GEOMETRIES = ("linear", "stiffened", "exact")


def arm_b(modes: int, damping: float = 0.0, stiffening: bool = True, geometry: str | None = None) -> flexarm.Arm:
    """Arm B; `geometry` ('linear', 'stiffened', 'exact') overrides `stiffening`."""
    link = flexarm.Link(0.5, 0.2, 1.0, modes=modes, damping_ratio=damping)
    hubs, payload = [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)], flexarm.Payload(0.05, 1e-5)
    if geometry is not None:
        return flexarm.Arm([link, link], hubs, payload, geometry=geometry)
    return flexarm.Arm([link, link], hubs, payload, geometric_stiffening=stiffening)


def arm_b_torques():
    return [flexarm.BangBang(0.1, 0.5, 1.0), flexarm.BangBang(0.05, 0.5, 1.0)]


def case(name: str, t_end: float | None = None):
    """(arm, torques, t_end) of a named case: 'arm-b-<m>' (m modes, undamped, stiffened),
    'arm-b-<m>-damped' (2 % modal damping), either with a geometric level appended
    ('arm-b-12-linear', 'arm-b-12-damped-exact'; default stiffened), or a preset name (its own torques)."""
    if name.startswith("arm-b-"):
        parts = name.split("-")
        geometry = parts.pop() if parts[-1] in GEOMETRIES else "stiffened"
        modes, damping = int(parts[2]), 0.02 if parts[-1] == "damped" else 0.0
        return arm_b(modes, damping, geometry=geometry), arm_b_torques(), 3.0 if t_end is None else t_end
    model = flexarm.load_model(name)
    return model.arm, model.make_torques(), float(model.simulation["t_end"]) if t_end is None else t_end


def signals(tr) -> dict[str, np.ndarray]:
    """The signals whose error the tolerance mode controls, by the names of Trajectory.error_estimate."""
    n = tr.tau.shape[1]
    out = {f"theta[{i}]": tr.q[:, i] for i in range(n)}
    out.update({f"tip_deflection[{i}]": tr.tip_deflections[:, i] for i in range(n)})
    out.update({"end_effector_x": tr.end_effector[:, 0], "end_effector_y": tr.end_effector[:, 1]})
    out.update({f"tau[{i}]": tr.tau[:, i] for i in range(n)})
    return out


FLOORS = {"theta": 1e-6, "tip_deflection": 1e-6, "end_effector_x": 1e-6, "end_effector_y": 1e-6, "tau": 1e-6}


def floor(name: str) -> float:
    return FLOORS[name.split("[")[0]]


def relative_errors(sig: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> dict[str, float]:
    """max |s − r| / max(range(r), floor) per signal (on the same output times)."""
    return {k: float(np.max(np.abs(sig[k] - ref[k])) / max(float(np.ptp(ref[k])), floor(k))) for k in ref}

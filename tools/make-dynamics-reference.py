"""Store the dynamics terms of a few arms at fixed states as data (tests/data/dynamics_reference.json).

Run once with a build of the commit whose numbers are the reference:
    PYTHONPATH=build/dev/python python tools/make-dynamics-reference.py
tests/python/test_dynamics_reference.py then checks that later builds agree to
round-off (||delta||_inf <= 1e-13 ||terms||_inf per quantity).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import flexarm


def arms():
    """(name, Arm): two and three links, rigid and flexible links, gravity, payload, damping, both models."""
    out = []
    for stiff in (False, True):
        deluca = flexarm.Arm(
            [flexarm.Link(length=0.5, mass_per_length=0.2, flexural_rigidity=1.0, modes=m) for m in (2, 2)],
            [flexarm.Hub(mass=0.0, inertia=0.1), flexarm.Hub(mass=1.0, inertia=0.1, friction=0.02)],
            flexarm.Payload(mass=0.1, inertia=5e-4), gravity=(0.0, 0.0), geometric_stiffening=stiff)
        mixed = flexarm.Arm(
            [flexarm.Link(length=0.7, mass_per_length=1.3, flexural_rigidity=40.0, modes=3, damping_ratio=[0.01]),
             flexarm.Link(length=0.5, mass_per_length=0.8, flexural_rigidity=12.0, modes=0),
             flexarm.Link(length=0.4, mass_per_length=0.5, flexural_rigidity=6.0, modes=5,
                          damping_ratio=[0.02, 0.03, 0.01, 0.01, 0.05])],
            [flexarm.Hub(mass=0.6, inertia=0.011, friction=0.1), flexarm.Hub(mass=0.4, inertia=0.006),
             flexarm.Hub(mass=0.3, inertia=0.004, friction=0.05)],
            flexarm.Payload(mass=0.25, inertia=0.003), gravity=(1.5, -9.81), geometric_stiffening=stiff)
        five = flexarm.Arm(
            [flexarm.Link(length=0.5, mass_per_length=0.2, flexural_rigidity=1.0, modes=3) for _ in range(5)],
            [flexarm.Hub(mass=0.0 if i == 0 else 1.0, inertia=0.1) for i in range(5)],
            flexarm.Payload(mass=0.1, inertia=5e-4), gravity=(0.0, -9.81), geometric_stiffening=stiff)
        tag = "stiffened" if stiff else "linear"
        out += [(f"deluca_{tag}", deluca), (f"mixed_{tag}", mixed), (f"five_{tag}", five)]
    return out


def states(arm, rng, count=4):
    for _ in range(count):
        scale = np.r_[np.ones(arm.n_links), 0.02 * np.ones(arm.dof - arm.n_links)]
        yield (scale * rng.standard_normal(arm.dof), scale * rng.standard_normal(arm.dof),
               rng.standard_normal(arm.dof), rng.standard_normal(arm.n_links))


def main(path: str) -> None:
    rng = np.random.default_rng(20)
    data = {"about": "dynamics terms of the arms of tools/make-dynamics-reference.py at random states",
            "arms": {}}
    for name, arm in arms():
        rows = []
        for q, qd, qdd, tau in states(arm, rng):
            e = arm.energy(q, qd)
            rows.append({
                "q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist(), "tau": tau.tolist(),
                "mass_matrix": np.asarray(arm.mass_matrix(q)).tolist(),
                "coriolis_centrifugal": np.asarray(arm.coriolis_centrifugal(q, qd)).tolist(),
                "gravity_forces": np.asarray(arm.gravity_forces(q)).tolist(),
                "inverse_dynamics": np.asarray(arm.inverse_dynamics(q, qd, qdd)).tolist(),
                "forward_dynamics": np.asarray(arm.forward_dynamics(q, qd, tau)).tolist(),
                "joint_reaction_forces": np.asarray(arm.joint_reaction_forces(q, qd, qdd)).tolist(),
                "energy": [float(e[0]), float(e[1])] if isinstance(e, tuple) else [e.kinetic, e.potential],
                "joint_positions": np.asarray(arm.joint_positions(q)).tolist(),
            })
        data["arms"][name] = {"dict": arm.to_dict(), "states": rows}
    Path(path).write_text(json.dumps(data, indent=None, separators=(",", ":")) + "\n")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/dynamics_reference.json")

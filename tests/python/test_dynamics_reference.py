"""The dynamics terms against values stored as data (tests/data/dynamics_reference.json).

The values were computed by the release before the recursive pass, mass matrix and
kinematics became one templated implementation (tools/make-dynamics-reference.py);
every later build must reproduce them to round-off: ||delta||_inf <= 1e-13 ||terms||_inf
for each quantity, both models, three arms, four random states each.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import flexarm

DATA = json.loads((Path(__file__).parent.parent / "data" / "dynamics_reference.json").read_text())
QUANTITIES = ["mass_matrix", "coriolis_centrifugal", "gravity_forces", "inverse_dynamics", "forward_dynamics",
              "joint_reaction_forces", "energy", "joint_positions"]


def evaluate(arm, row, name):
    q, qd, qdd, tau = (np.asarray(row[k]) for k in ("q", "qd", "qdd", "tau"))
    if name == "mass_matrix":
        return arm.mass_matrix(q)
    if name == "coriolis_centrifugal":
        return arm.coriolis_centrifugal(q, qd)
    if name == "gravity_forces":
        return arm.gravity_forces(q)
    if name == "inverse_dynamics":
        return arm.inverse_dynamics(q, qd, qdd)
    if name == "forward_dynamics":
        return arm.forward_dynamics(q, qd, tau)
    if name == "joint_reaction_forces":
        return arm.joint_reaction_forces(q, qd, qdd)
    if name == "energy":
        return np.array(arm.energy(q, qd))
    return arm.joint_positions(q)


@pytest.mark.parametrize("arm_name", sorted(DATA["arms"]))
def test_terms_match_the_stored_values_to_round_off(arm_name):
    entry = DATA["arms"][arm_name]
    arm = flexarm.Arm.from_dict(entry["dict"])
    for row in entry["states"]:
        for name in QUANTITIES:
            expected = np.asarray(row[name], dtype=float)
            got = np.asarray(evaluate(arm, row, name), dtype=float)
            scale = np.max(np.abs(expected))
            tolerance = 1e-13
            if name == "forward_dynamics":
                # q̈ solves M q̈ = B τ − h − K q − D q̇ − G: round-off in the terms is amplified by
                # cond(M) (up to 2e7 for the five-link arm), so the forward error of a
                # backward-stable solve is bounded by cond(M) eps; its backward error (the
                # residual of the equations at the q̈ found) must stay at round-off.
                q, qd, tau = (np.asarray(row[k]) for k in ("q", "qd", "tau"))
                tolerance = max(1e-13, 4 * np.finfo(float).eps * np.linalg.cond(arm.mass_matrix(q)))
                force = np.zeros(len(q))
                force[[arm.input_index(i) for i in range(arm.n_links)]] = tau
                residual = arm.inverse_dynamics(q, qd, got) - force
                force_scale = np.max(np.abs(arm.mass_matrix(q))) * np.max(np.abs(got)) + np.max(np.abs(force))
                assert np.max(np.abs(residual)) <= 1e-13 * max(force_scale, np.max(np.abs(row["inverse_dynamics"]))), (
                    arm_name, "forward_dynamics residual")
            assert np.max(np.abs(got - expected)) <= tolerance * scale, (arm_name, name)


def test_the_stored_arms_cover_both_models_and_rigid_links():
    arms = [flexarm.Arm.from_dict(e["dict"]) for e in DATA["arms"].values()]
    assert {a.geometric_stiffening for a in arms} == {False, True}
    assert any(a.mode_count(i) == 0 for a in arms for i in range(a.n_links))
    assert any(len({a.mode_count(i) for i in range(a.n_links)}) > 1 for a in arms)


def test_parameters_are_named_and_nominal():
    arm = flexarm.Arm.from_dict(DATA["arms"]["mixed_linear"]["dict"])
    pi, names = arm.parameters(), arm.parameter_names()
    assert len(pi) == len(names) == sum(2 + arm.mode_count(i) for i in range(arm.n_links)) + 3 * arm.n_links + 2
    values = dict(zip(names, pi))
    assert values["links[1].density_scale"] == 1.0 and values["links[2].rigidity_scale"] == 1.0
    assert values["hubs[0].friction"] == arm.hubs[0].friction
    assert values["payload.mass"] == arm.payload.mass
    omega = arm.modes(2).omega
    assert values["links[2].modal_damping[1]"] == pytest.approx(2 * arm.links[2].damping_ratio[1] * omega[1], rel=1e-15)
    assert np.allclose(np.diag(arm.damping_matrix())[arm.mode_index(2):arm.mode_index(2) + 5],
                       [values[f"links[2].modal_damping[{j}]"] for j in range(5)], rtol=0, atol=0)

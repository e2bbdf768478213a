"""Round-off on demanding arms: far from the base, high modes, heavy payload.

For the last link, everything beyond its modes is the payload, which is also
the tip body of its mode shapes (docs/theory.md §5 default). The normalisation
∫ρφφᵀ + m_p φ(l)φ(l)ᵀ + J_p φ'(l)φ'(l)ᵀ = I then makes that link's modal block
of M(q) exactly the identity in every configuration of the linear model — an
exact truth that exposes cancellation (tip slopes of high modes reach ~1e3–1e4
per metre here). With geometric stiffening (docs/theory.md §8) the block gains
∫ρ (Hδ)(Hδ)ᵀ dx, so there it is the identity only where the links are straight.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexarm


def demanding_arm(modes: int = 4, stiffening: bool = False) -> flexarm.Arm:
    links = [
        flexarm.Link(1.0, 1.0, 1.0, modes=0),
        flexarm.Link(1.0, 1.0, 1.0, modes=0),
        flexarm.Link(0.0562, 0.01, 1.0, modes=modes),
    ]
    return flexarm.Arm(links, [flexarm.Hub()] * 3, flexarm.Payload(2.0, 0.0), geometric_stiffening=stiffening)


@pytest.mark.parametrize("modes", [2, 4, 6])
def test_last_link_modal_block_is_the_identity_everywhere(modes):
    arm = demanding_arm(modes)
    assert np.abs(arm.modes(2).tip_slope).max() > 1000.0  # the demanding part
    rng = np.random.default_rng(modes)
    k = arm.mode_index(2)
    for _ in range(20):
        q = rng.normal(size=arm.dof) * 0.2
        q[:3] = rng.uniform(-np.pi, np.pi, 3)
        M = arm.mass_matrix(q)
        np.testing.assert_allclose(M[k:, k:], np.eye(modes), rtol=0, atol=1e-12)


@pytest.mark.parametrize("modes", [2, 4, 6])
def test_stiffened_modal_block_is_the_identity_where_the_links_are_straight(modes):
    arm = demanding_arm(modes, stiffening=True)
    rng = np.random.default_rng(modes)
    k = arm.mode_index(2)
    for _ in range(20):
        q = np.zeros(arm.dof)
        q[:3] = rng.uniform(-np.pi, np.pi, 3)
        np.testing.assert_allclose(arm.mass_matrix(q)[k:, k:], np.eye(modes), rtol=0, atol=1e-12)


@pytest.mark.parametrize("stiffening", [False, True])
def test_forward_and_inverse_dynamics_agree_to_round_off(stiffening):
    arm = demanding_arm(4, stiffening)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.normal(size=arm.dof) * 0.2
        q[:3] = rng.uniform(-np.pi, np.pi, 3)
        qd = rng.normal(size=arm.dof)
        tau = rng.normal(size=3)
        qdd = arm.forward_dynamics(q, qd, tau)
        force = arm.inverse_dynamics(q, qd, qdd)
        expected = np.r_[tau, np.zeros(arm.dof - 3)]
        scale = (np.abs(arm.mass_matrix(q)) @ np.abs(qdd)).max()
        assert np.abs(force - expected).max() <= 1e-13 * scale

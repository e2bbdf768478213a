"""Link parameter records: the rectangular-section constructor takes the same
options as Link(), and tip-body overrides reach the solved modes."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm


def test_rectangular_section_formulas_and_options():
    link = flexarm.Link.rectangular(0.3, 0.04, 0.02, 200e9, 7800.0, modes=3,
                                    damping_ratio=[0.01, 0.02, 0.03], tip_mass=1.5, tip_inertia=0.01)
    assert link.mass_per_length == pytest.approx(7800.0 * 0.04 * 0.02, rel=1e-15)
    assert link.flexural_rigidity == pytest.approx(200e9 * 0.04 * 0.02**3 / 12.0, rel=1e-15)
    assert link.damping_ratio == [0.01, 0.02, 0.03]
    assert (link.tip_mass, link.tip_inertia) == (1.5, 0.01)


def test_tip_overrides_reach_the_modes_and_the_damping_matrix():
    link = flexarm.Link.rectangular(0.3, 0.04, 0.02, 200e9, 7800.0, modes=2, damping_ratio=0.05, tip_mass=1.5)
    arm = flexarm.Arm([link], [flexarm.Hub()], flexarm.Payload(0.2, 0.003))
    modes = arm.modes(0)
    assert modes.tip_mass == 1.5            # override
    assert modes.tip_inertia == 0.003       # default: the payload's inertia
    expected = flexarm.frequency_roots(2, 1.5 / link.mass, 0.003 / (link.mass * 0.3**2))
    np.testing.assert_allclose(modes.lam, expected, rtol=1e-14)
    np.testing.assert_allclose(np.diag(arm.damping_matrix())[1:], 2 * 0.05 * modes.omega, rtol=1e-14)


@pytest.mark.parametrize("bad", ["x", [0.1, -0.2], [0.1, 0.2, 0.3]])
def test_bad_damping_ratios_raise(bad):
    with pytest.raises(ValueError, match="damping_ratio"):
        flexarm.Link.rectangular(0.3, 0.04, 0.02, 200e9, 7800.0, modes=2, damping_ratio=bad)

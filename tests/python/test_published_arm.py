"""The De Luca–Siciliano two-link arm against its published link frequencies.

A. De Luca and B. Siciliano, "Closed-form dynamic model of planar multilink
lightweight robots", IEEE Trans. Systems, Man, and Cybernetics 21(4), 1991:
both links ρ = 0.2 kg/m, l = 0.5 m, EI = 1 N m², J_h1 = J_h2 = 0.1 kg m²,
m_h2 = 1 kg, payload 0.1 kg with J_p = 0.0005 kg m², two clamped–mass modes per
link. The paper reports the link frequencies f11 = 0.48, f12 = 1.80,
f21 = 2.18, f22 = 15.91 Hz (two decimals). Link 1's tip body is hub 2, link 2
and the payload, as in docs/theory.md §5.
"""

from __future__ import annotations

import numpy as np

import flexarm


def test_link_frequencies_match_the_paper():
    arm = flexarm.Arm.from_toml("deluca-siciliano-1991")
    f = [arm.modes(0).frequency_hz, arm.modes(1).frequency_hz]
    np.testing.assert_allclose(np.round(f[0], 2), [0.48, 1.80], atol=1e-12)
    np.testing.assert_allclose(np.round(f[1], 2), [2.18, 15.91], atol=1e-12)
    # The tip body of link 1: m_h2 + ρ l + m_p and J_h2 + ρ l³/3 + m_p l² + J_p.
    tip_mass, tip_inertia = arm.default_tip_body(0)
    assert abs(tip_mass - (1.0 + 0.2 * 0.5 + 0.1)) < 1e-15
    assert abs(tip_inertia - (0.1 + 0.2 * 0.5**3 / 3 + 0.1 * 0.5**2 + 0.0005)) < 1e-15

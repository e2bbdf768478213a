"""stable_step and the pre-run check see every linear feedback (docs/theory.md §11).

The check of the issue: the De Luca-Siciliano preset with an LQR gain from Q = I, R = I about
q = 0 (A, B from arm.linearize). At 0.99 x the returned step every eigenvalue of A - B K
(times dt) lies inside RK4's stability region, at 1.05 x at least one lies outside, and a
larger dt is refused before any step with the limit in the message. The region is tested
directly from RK4's amplification polynomial, independently of the library's search.
"""
from __future__ import annotations

import re

import numpy as np
import pytest

import flexarm as fa
from flexarm import control


def rk4_amplification(z):
    return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


@pytest.fixture(scope="module")
def deluca():
    return fa.Arm.from_toml("deluca-siciliano-1991")


@pytest.fixture(scope="module")
def lqr_loop(deluca):
    N = deluca.dof
    K = control.lqr(deluca, np.eye(2 * N), np.eye(deluca.n_links))
    A, B = deluca.linearize()
    return K, np.linalg.eigvals(A - B @ K)


def test_lqr_limit_is_the_rk4_region_with_the_documented_margin(deluca, lqr_loop):
    K, ev = lqr_loop
    h = fa.stable_step(deluca, "rk4", fa.StateFeedback(K))
    open_loop = fa.stable_step(deluca, "rk4")
    assert h < 0.2 * open_loop  # the LQR loop is much faster than the arm's highest mode
    assert np.all(rk4_amplification(0.99 * h * ev) <= 1 + 1e-9)
    assert np.any(rk4_amplification(1.05 * h * ev) > 1 + 1e-9)


def test_a_larger_step_is_refused_before_any_step_with_the_limit(deluca, lqr_loop):
    K, _ = lqr_loop
    law = fa.StateFeedback(K)
    h = fa.stable_step(deluca, "rk4", law)
    with pytest.raises(ValueError, match="StateFeedback") as err:
        fa.simulate(deluca, law, 0.05, 1.05 * h)
    limit = float(re.search(r"dt <= ([0-9.eE+-]+) s", str(err.value)).group(1))
    assert limit == pytest.approx(h, rel=1e-3)
    # At 0.99 h the closed loop runs and stays bounded from a small deflection.
    q0 = np.zeros(deluca.dof)
    q0[deluca.n_links] = 1e-3
    tr = fa.simulate(deluca, law, 0.05, 0.99 * h, q0=q0)
    assert np.all(np.isfinite(tr.q)) and np.abs(tr.q).max() < 1.0


def test_joint_pd_and_open_loop_keep_their_limits(deluca):
    # Undamped, no gravity, no feedback: the classical 2.78 / omega_max.
    assert fa.stable_step(deluca, "rk4") == pytest.approx(2.78 / deluca.max_angular_frequency, rel=1e-12)
    pd = [fa.JointPD(kp=400.0, kd=40.0), fa.JointPD(kp=200.0, kd=20.0)]
    h = fa.stable_step(deluca, "rk4", pd)
    # Independent: the eigenvalues of the PD closed loop from the linearisation and the PD gradient.
    A, B = deluca.linearize()
    N = deluca.dof
    G = np.zeros((2, 2 * N))
    G[0, 0], G[1, 1], G[0, N], G[1, N + 1] = -400.0, -200.0, -40.0, -20.0
    ev = np.linalg.eigvals(A + B @ G)
    assert np.all(rk4_amplification(0.99 * h * ev) <= 1 + 1e-9)
    assert np.any(rk4_amplification(1.05 * h * ev) > 1 + 1e-9)

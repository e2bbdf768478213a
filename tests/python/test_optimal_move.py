"""The optimal-move example (examples/optimal_move.py) on a reduced problem:
the exact gradients it uses agree with differences of whole rollouts, and
SLSQP lowers the residual vibration well below bang-bang while reaching the
target at rest."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("optimal_move", ROOT / "examples" / "optimal_move.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def move(example):
    return example.Move(intervals=8, horizon=2.0)


def test_gradients_match_differences_of_whole_rollouts(move):
    rng = np.random.default_rng(0)
    u = move.U_bang.ravel() * (1 + 0.3 * rng.normal(size=move.K * move.n))
    e, grad = move.objective(u)
    jac = move.constraints_jacobian(u)
    h = 1e-6
    for k in range(u.size):
        p, m = u.copy(), u.copy()
        p[k] += h
        m[k] -= h
        fd = (move.objective(p)[0] - move.objective(m)[0]) / (2 * h)
        assert grad[k] == pytest.approx(fd, rel=1e-6, abs=1e-9 * abs(e) / h)
        fc = (move.constraints(p) - move.constraints(m)) / (2 * h)
        np.testing.assert_allclose(jac[:, k], fc, rtol=1e-6, atol=1e-9)


def test_optimiser_lowers_residual_vibration_against_bang_bang(move):
    U, res = move.solve(maxiter=100)
    e_bang = move.energy(move.rollout(move.U_bang)[-1])[0]
    e_opt = move.energy(move.rollout(U)[-1])[0]
    assert e_opt < 1e-3 * e_bang
    assert np.abs(move.constraints(U.ravel())).max() < 1e-8
    assert np.all(np.abs(U) <= move.bound + 1e-12)

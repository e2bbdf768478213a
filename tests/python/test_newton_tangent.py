"""The exact Newton matrix of generalized_alpha (``tangent="exact"``, the default; docs/theory.md §10).

Truth: the stored DOPRI5 reference of arm B with 6 modes (rtol 1e-12, tests/python/data/accuracy/,
written by bench/accuracy_references.py) for the accuracy and the order; flexarm.simulate with a
zero-order-hold table for the environment (the env test of test_envs.py, now over whole episodes
of random full-range torques); the modified matrix for "same solution". The cases here failed
with the modified matrix kept over steps and no step splitting (Newton did not converge): arm B
at ρ∞ = 1, dt = 0.5 ms, and the stiffened De Luca arm under random full-range torques.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import flexarm

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
import accuracy_cases as ac  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "accuracy"
SIGNALS = ("theta[0]", "theta[1]", "tip_deflection[0]", "tip_deflection[1]")


def reference(case: str):
    with np.load(DATA / f"{case}.npz", allow_pickle=False) as f:
        return f["t"], {k: f["signal:" + k] for k in SIGNALS}


def errors(case: str, t_end: float, dt: float):
    arm, torques, _ = ac.case(case)
    tr = flexarm.simulate(arm, torques, t_end, dt, method="generalized_alpha", rho_inf=1.0,
                          record_every=int(round(1e-3 / dt)))
    t_ref, ref = reference(f"{case}-{t_end:g}s")
    assert np.allclose(tr.t, t_ref, atol=1e-12)
    return tr, ac.relative_errors({k: v for k, v in ac.signals(tr).items() if k in SIGNALS}, ref)


def test_settings_default_and_bad_name():
    assert flexarm.SimulationOptions().tangent == "exact"
    assert "tangent" in flexarm.SimulationOptions.fields()
    o = flexarm.SimulationOptions()
    o.tangent = "modified"
    assert o.tangent == "modified"
    with pytest.raises(ValueError, match="tangent"):
        o.tangent = "full"
    arm, torques, _ = ac.case("arm-b-2")
    with pytest.raises(ValueError, match="tangent"):
        flexarm.simulate(arm, torques, 0.01, 1e-3, method="generalized_alpha", tangent="newton")


def test_second_order_where_every_mode_is_resolved():
    # Arm B with 2 modes (ω_max = 196 rad/s): the error falls by 4 per halving of dt (measured 3.8–3.9).
    e = [errors("arm-b-2", 1.5, dt)[1] for dt in (1e-3, 5e-4, 2.5e-4)]
    for k in SIGNALS:
        for a, b in zip(e, e[1:]):
            assert 3.3 < a[k] / b[k] < 4.7, (k, a[k], b[k])


def test_arm_b_six_modes_at_half_a_millisecond_runs():
    # The modified matrix, kept over steps and without step splitting, stopped at t = 0.7465 s.
    # With 6 modes the highest ones are not resolved (ω_max h ≈ 2 at 0.5 ms, and their phase error
    # over 1 s, T ω³ h² / 12, is far above 1): the error falls by only 2–3 per halving
    # (measured θ1 8.4e-4, 3.5e-4, 1.7e-4; w2 4.3e-3, 1.5e-3, 5.3e-4), not yet by 4.
    e = [errors("arm-b-6", 1.0, dt)[1] for dt in (5e-4, 2.5e-4, 1.25e-4)]
    for k in ("theta[0]", "tip_deflection[0]", "tip_deflection[1]"):
        for a, b in zip(e, e[1:]):
            assert 1.5 < a[k] / b[k] < 5.0, (k, a[k], b[k])
    assert max(e[0][k] for k in ("theta[0]", "tip_deflection[0]", "tip_deflection[1]")) < 5e-3


def test_same_solution_as_the_modified_matrix_where_both_converge():
    arm, torques, _ = ac.case("arm-b-6")
    a = flexarm.simulate(arm, torques, 0.5, 1e-3, method="generalized_alpha", rho_inf=0.8)
    b = flexarm.simulate(arm, torques, 0.5, 1e-3, method="generalized_alpha", rho_inf=0.8, tangent="modified")
    scale = np.ptp(a.q, axis=0) + 1e-9
    # Each run is within the Newton tolerance (1e-9 of the largest term) at every step; 500 steps apart.
    assert np.max(np.abs(a.q - b.q) / scale) < 1e-4
    assert a.metadata["newton_iterations"] < b.metadata["newton_iterations"]


def _short_deluca():
    model = flexarm.load_model("deluca-siciliano-1991")
    return model, model.make_torques()


def _ga(tangent, **kw):
    model, torques = _short_deluca()
    return flexarm.simulate(model.arm, torques, 0.6, 1e-2, method="generalized_alpha", tangent=tangent, **kw)


def test_the_tangent_setting_reaches_the_cli_and_model_files(tmp_path):
    from click.testing import CliRunner

    from flexarm.cli import cli

    exact, modified = _ga("exact"), _ga("modified")
    # Both converge here (10 ms steps), to the same solution within the Newton tolerance (measured 7e-12
    # apart), but not by the same iterations (measured 247 and 254).
    assert exact.metadata["newton_iterations"] != modified.metadata["newton_iterations"]
    out = tmp_path / "run.npz"
    res = CliRunner().invoke(cli, ["-q", "simulate", "deluca-siciliano-1991", "--t-end", "0.6", "--dt", "0.01",
                                   "--method", "generalized_alpha", "--tangent", "modified", "--out", str(out)])
    assert res.exit_code == 0, res.output
    run = flexarm.Trajectory.load(out)
    np.testing.assert_array_equal(run.q, modified.q)
    assert run.metadata["newton_iterations"] == modified.metadata["newton_iterations"]
    bad = CliRunner().invoke(cli, ["-q", "simulate", "deluca-siciliano-1991", "--t-end", "0.6", "--dt", "0.01",
                                   "--tangent", "newton"])
    assert bad.exit_code == 2 and "--tangent" in bad.output
    # A model file's [simulation] tangent is the run's (the CLI's summary runs through it).
    doc = flexarm.load_model("deluca-siciliano-1991").to_dict()
    doc["simulation"] = {"t_end": 0.6, "dt": 0.01, "method": "generalized_alpha", "tangent": "modified"}
    path = tmp_path / "m.toml"
    flexarm.model_file.model_from_dict(doc).to_toml(path)
    out2 = tmp_path / "run2.npz"
    res = CliRunner().invoke(cli, ["-q", "simulate", str(path), "--out", str(out2)])
    assert res.exit_code == 0, res.output
    np.testing.assert_array_equal(flexarm.Trajectory.load(out2).q, modified.q)


def test_the_tangent_setting_reaches_batch_and_sweep():
    model, torques = _short_deluca()
    modified = _ga("modified")
    runs = flexarm.simulate_batch([model.arm, model.arm], torques, 0.6, 1e-2, method="generalized_alpha",
                                  tangent="modified", threads=2)
    for r in runs:  # each case identical to simulate of that case alone
        np.testing.assert_array_equal(r.q, modified.q)
        assert r.metadata["newton_iterations"] == modified.metadata["newton_iterations"]
    with pytest.raises(ValueError, match="tangent"):
        flexarm.simulate_batch(model.arm, torques, 0.6, 1e-2, method="generalized_alpha", tangent="newton")
    table = flexarm.sweep("deluca-siciliano-1991", {"payload.mass": [0.1]}, t_end=0.6, dt=1e-2,
                          method="generalized_alpha", tangent="modified", trajectories=True, progress=False)
    assert table["error"].isna().all(), table["error"].tolist()
    np.testing.assert_array_equal(table["trajectory"][0].q, modified.q)


gym = pytest.importorskip("gymnasium")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_env_episode_of_random_full_range_torques_equals_simulate(seed):
    from flexarm.envs import FlexArmEnv

    env = FlexArmEnv("RestToRest", model="deluca-siciliano-1991", method="generalized_alpha", max_episode_steps=150)
    assert env.arm.geometry == "stiffened"
    env.reset(seed=seed)
    q0, qd0 = env.state
    arm = env.arm
    rng = np.random.default_rng(seed)
    lim = env.action_space.high
    taus, states = [], []
    for k in range(150):
        _, _, term, trunc, info = env.step(rng.uniform(-lim, lim).astype(np.float32))
        taus.append(env.torque)
        states.append(np.concatenate(env.state))
        if term or trunc:
            break
    # The modified matrix failed at 0.37, 0.8 and 1.0 s for these seeds (truncated, "diverged").
    assert not term and info.get("truncation_reason") == "time_limit", info
    assert len(taus) == 150
    taus, states = np.array(taus), np.array(states)
    m, dt = env.engine.core.substeps(0), env.substep
    times = np.arange(len(taus)) * m * dt
    traj = flexarm.simulate(arm, [flexarm.Table(times, taus[:, j], hold=True) for j in range(arm.n_links)],
                            t_end=len(taus) * m * dt, dt=dt, q0=q0, qd0=qd0, method="generalized_alpha",
                            record_every=m)
    sim = np.hstack([traj.q, traj.qd])[1:]
    scale = np.abs(states).max(axis=0) + 1e-3
    assert np.max(np.abs(sim - states) / scale) < 1e-11
    assert np.abs(taus).max() > 0.9 * lim.max()  # full-range torques


def test_the_tangent_setting_reaches_the_environments():
    from flexarm.envs import FlexArmEnv

    model, _ = _short_deluca()
    arm = model.arm
    modified = []
    for tangent in ("exact", "modified"):
        env = FlexArmEnv("RestToRest", model="deluca-siciliano-1991", method="generalized_alpha",
                         max_episode_steps=20, tangent=tangent)
        env.reset(seed=3)
        q0, qd0 = env.state
        rng = np.random.default_rng(3)
        taus, states = [], []
        for _ in range(20):
            env.step(rng.uniform(-env.action_space.high, env.action_space.high).astype(np.float32))
            taus.append(env.torque)
            states.append(np.concatenate(env.state))
        m, dt = env.engine.core.substeps(0), env.substep
        taus = np.array(taus)
        times = np.arange(len(taus)) * m * dt
        traj = flexarm.simulate(arm, [flexarm.Table(times, taus[:, j], hold=True) for j in range(arm.n_links)],
                                t_end=len(taus) * m * dt, dt=dt, q0=q0, qd0=qd0, method="generalized_alpha",
                                record_every=m, tangent=tangent)
        # an episode equals simulate with the same Newton matrix, to round-off
        np.testing.assert_allclose(np.hstack([traj.q, traj.qd])[1:], np.array(states), rtol=0, atol=1e-12)
        modified.append(np.array(states))
    assert not np.array_equal(modified[0], modified[1])  # the two matrices take other iterates
    with pytest.raises(ValueError, match="tangent"):
        FlexArmEnv("RestToRest", model="deluca-siciliano-1991", method="generalized_alpha", tangent="newton")

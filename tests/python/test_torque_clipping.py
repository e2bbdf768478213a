"""simulate(..., clip_torques=True): every torque clamped to the arm's limits (Hub.torque_limit).

Checked against a second way of getting the same torques: the clipped profile given directly
(a bang-bang of amplitude τ_max), and a Python callable that clips a PD law itself.
"""
from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa

PRESET = "deluca-siciliano-1991"  # 0.5 N m limits at both joints


@pytest.fixture(scope="module")
def arm():
    arm = fa.load_model(PRESET).arm
    assert np.all(arm.torque_limits == 0.5)
    return arm


def test_default_is_off_and_the_settings_object_holds_it():
    assert fa.SimulationOptions().clip_torques is False
    assert "clip_torques" in fa.SimulationOptions.fields()


@pytest.mark.parametrize("method, dt", [("rk4", 2e-4), ("generalized_alpha", 1e-3), ("dopri5", 1e-3)])
def test_clipped_bang_bang_equals_the_clipped_torque_given_directly(arm, method, dt):
    big = [fa.BangBang(0.8, 0.3, 0.6), fa.BangBang(-2.0, 0.2, 0.5)]
    clipped = [fa.BangBang(0.5, 0.3, 0.6), fa.BangBang(-0.5, 0.2, 0.5)]
    a = fa.simulate(arm, big, 0.8, dt, method=method, clip_torques=True)
    b = fa.simulate(arm, clipped, 0.8, dt, method=method)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert np.max(np.abs(a.tau)) == 0.5
    unclipped = fa.simulate(arm, big, 0.8, dt, method=method)
    assert np.max(np.abs(unclipped.tau)) == 2.0 and np.max(np.abs(unclipped.q - a.q)) > 1e-2


def test_clipped_pd_equals_a_callable_that_clips(arm):
    target = [0.6, -0.4]
    kp, kd = [20.0, 8.0], [2.0, 0.5]
    pd = [fa.JointPD(kp=kp[i], kd=kd[i], target=target[i]) for i in range(2)]

    def clipped_pd(t, q, qd):
        tau = np.array([kp[i] * (target[i] - q[i]) - kd[i] * qd[i] for i in range(2)])
        return np.clip(tau, -0.5, 0.5)

    a = fa.simulate(arm, pd, 1.0, 1e-4, clip_torques=True)
    b = fa.simulate(arm, clipped_pd, 1.0, 1e-4, check_stability=False)
    assert np.max(np.abs(a.tau)) == pytest.approx(0.5) and np.any(np.abs(a.tau) < 0.49)  # saturates, then not
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    # generalized-alpha with the saturated rows dropped from its Newton matrix converges to the same motion
    g = fa.simulate(arm, pd, 1.0, 1e-4, method="generalized_alpha", clip_torques=True)
    assert np.max(np.abs(g.q[:, :2] - a.q[:, :2])) < 1e-5


def test_batch_clips_like_simulate(arm):
    big = [fa.BangBang(0.8, 0.3, 0.6), fa.Constant(-1.0)]
    (r,) = fa.simulate_batch([arm], [big], 0.5, 2e-4, clip_torques=True)
    s = fa.simulate(arm, big, 0.5, 2e-4, clip_torques=True)
    np.testing.assert_array_equal(r.q, s.q)
    assert np.max(np.abs(r.tau)) == 0.5


def test_tolerance_mode_clips(arm):
    big = [fa.BangBang(0.8, 0.3, 0.6), fa.Constant(-1.0)]
    tr = fa.simulate(arm, big, 0.4, tolerance=1e-3, clip_torques=True)
    assert np.max(np.abs(tr.tau)) == 0.5


def test_bad_input(arm):
    free = arm.with_torque_limits([None, None])
    with pytest.raises(ValueError, match="clip_torques.*torque limits"):
        fa.simulate(free, [0.1, 0.1], 0.01, 1e-4, clip_torques=True)
    with pytest.raises(ValueError, match="clip_torques"):
        fa.simulate(arm, [0.1, 0.1], 0.01, 1e-4, clip_torques="yes")
    # one limited joint is enough; the other is not clipped
    half = arm.with_torque_limits([0.5, None])
    tr = fa.simulate(half, [1.0, 1.0], 0.01, 1e-4, clip_torques=True)
    np.testing.assert_array_equal(tr.tau[-1], [0.5, 1.0])


def test_model_file_and_cli_clip(arm, tmp_path):
    """[simulation] clip_torques and --clip-torques reach simulate: the run equals the clipped
    profile given directly, and --out writes the setting back."""
    from click.testing import CliRunner

    from flexarm.cli import cli

    text = fa.load_model(PRESET).to_toml()
    text = text.replace("[simulation]", "[simulation]\nclip_torques = true", 1)
    assert "clip_torques = true" in text
    model = tmp_path / "clip.toml"
    model.write_text(text)
    m = fa.load_model(model)
    assert m.simulation["clip_torques"] is True
    args = ["simulate", str(model), "--torque", "bang-bang:amplitude=0.8,switch_time=0.3,end_time=0.6",
            "--torque", "bang-bang:amplitude=-2.0,switch_time=0.2,end_time=0.5",
            "--t-end", "0.8", "--dt", "2e-4", "--quiet"]
    out = tmp_path / "run.npz"
    result = CliRunner().invoke(cli, args + ["--out", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    run = fa.Trajectory.load(out)
    direct = fa.simulate(arm, [fa.BangBang(0.5, 0.3, 0.6), fa.BangBang(-0.5, 0.2, 0.5)], 0.8, 2e-4)
    np.testing.assert_allclose(run.q, direct.q, rtol=0, atol=1e-12)
    assert np.max(np.abs(run.tau)) == 0.5
    # --no-clip-torques overrides the file
    out2 = tmp_path / "run2.npz"
    result = CliRunner().invoke(cli, args + ["--no-clip-torques", "--out", str(out2)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert np.max(np.abs(fa.Trajectory.load(out2).tau)) == 2.0
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("clip_torques = true", "clip_torques = 3"))
    with pytest.raises(fa.ModelFileError, match="simulation.clip_torques"):
        fa.load_model(bad)

"""Analysis functions: PSD and peaks on signals with known content, tables
against the Arm API, state-space export, summary statistics."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import flexarm
from flexarm import analysis as an


@pytest.fixture(scope="module")
def arm():
    return flexarm.load_model("deluca-siciliano-1991").arm


@pytest.fixture(scope="module")
def run(arm):
    model = flexarm.load_model("deluca-siciliano-1991")
    return flexarm.simulate(arm, model.make_torques(), t_end=4.0, dt=1e-3)


def test_psd_and_peaks_find_known_sines():
    t = np.arange(0, 8, 1e-3)
    y = np.sin(2 * np.pi * 3.0 * t) + 0.01 * np.sin(2 * np.pi * 47.0 * t)
    f, p = an.power_spectral_density(y, t)
    assert f[0] == 0 and f[-1] == pytest.approx(500.0)
    peaks = an.find_resonance_peaks(f, p, count=2)
    np.testing.assert_allclose(peaks["frequency [Hz]"], [3.0, 47.0], atol=0.1)
    # power ratio of the two lines ≈ amplitude ratio squared
    assert peaks["PSD"].iloc[1] / peaks["PSD"].iloc[0] == pytest.approx(1e-4, rel=0.3)


def test_psd_rejects_nonuniform_times():
    t = np.sort(np.random.default_rng(1).uniform(0, 1, 100))
    with pytest.raises(ValueError, match="uniformly sampled"):
        an.power_spectral_density(np.sin(t), t)
    with pytest.raises(ValueError, match="t or the rate fs"):
        an.power_spectral_density(np.zeros(10))


def test_natural_frequency_table_matches_arm(arm):
    table = an.natural_frequency_table(arm)
    np.testing.assert_array_equal(table["locked [Hz]"], arm.natural_frequencies(None, "locked"))
    np.testing.assert_array_equal(table["free [Hz]"], arm.natural_frequencies(None, "free"))


def test_resonance_table_peaks_match_free_frequencies(arm, run):
    res = an.resonance_table(run, arm, "tip[0]")
    final = arm.natural_frequencies(run.q[-1], "free")
    np.testing.assert_array_equal(res["table"]["free [Hz]"], final)
    # after the manoeuvre the joints are torque-free: the fundamental of the free arm shows
    first = res["table"]["peak near free [Hz]"].iloc[0]
    assert first == pytest.approx(final[0], rel=0.1)
    assert res["unit"] == "m"


def test_signals_against_trajectory_and_arm(arm, run):
    y, label, unit = an.get_signal(run, "theta[1]", arm)
    np.testing.assert_array_equal(y, run.q[:, 1])
    assert unit == "rad"
    tip, _, unit = an.get_signal(run, "tip[0]", arm)
    assert unit == "m"
    np.testing.assert_allclose(tip[100], arm.tip_deflection(run.q[100], 0), rtol=1e-12, atol=1e-15)
    ee = an.end_effector_path(arm, {"t": run.t, "q": run.q, "qd": run.qd})  # recomputed, no recording
    np.testing.assert_allclose(ee, run.end_effector, rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="expected theta"):
        an.get_signal(run, "bogus", arm)
    with pytest.raises(ValueError, match="out of range"):
        an.get_signal(run, "theta[5]", arm)
    assert "ee_x" in an.signal_names(arm)
    # without the arm the joints are the torques' columns: theta[3] returned a modal coordinate in rad
    plain = {"t": run.t, "q": run.q, "qd": run.qd, "tau": run.tau}
    np.testing.assert_array_equal(an.get_signal(plain, "theta[1]")[0], run.q[:, 1])
    for name in ("theta[3]", "theta_dot[5]"):
        with pytest.raises(ValueError, match="out of range; expected 0 to 1"):
            an.get_signal(plain, name)
    with pytest.raises(ValueError, match="needs the arm"):
        an.get_signal({"t": run.t, "q": run.q, "qd": run.qd}, "theta[0]")


def test_summary_statistics(arm, run):
    table = an.summary_statistics(run, arm)
    row = table.set_index("signal").loc["tau[0]"]
    assert row["max"] == pytest.approx(0.1) and row["min"] == pytest.approx(-0.1)
    row = table.set_index("signal").loc["theta[0]"]
    assert row["final"] == run.q[-1, 0]
    assert row["mean"] == pytest.approx(np.mean(run.q[:, 0]))


def test_mode_table(arm):
    table = an.mode_table(arm)
    assert len(table) == 4
    np.testing.assert_array_equal(table[table.link == 1]["f [Hz]"], arm.modes(1).frequency_hz)


def test_mode_convergence_is_monotone_and_matches_arm(arm):
    table = an.mode_convergence(arm, range(1, 6))
    assert list(table["modes per link"]) == [1, 2, 3, 4, 5]
    assert np.isnan(table["f3 [Hz]"].iloc[0])  # one mode per link: only n frequencies
    # the row with 2 modes is the preset itself
    np.testing.assert_allclose(table.iloc[1, 1:].to_numpy(dtype=float), arm.natural_frequencies()[:4], rtol=1e-12)
    # Rayleigh-Ritz: more modes never raise a frequency
    f1 = table["f1 [Hz]"].to_numpy()
    assert np.all(np.diff(f1) <= 1e-9 * f1[0])


def test_payload_sweep(arm):
    table = an.payload_sweep(arm, [0.0, 0.1, 1.0])
    assert list(table["payload [kg]"]) == [0.0, 0.1, 1.0]
    np.testing.assert_allclose(table.iloc[1, 1:].to_numpy(dtype=float), arm.natural_frequencies()[:4], rtol=1e-12)
    assert np.all(np.diff(table["f1 [Hz]"]) < 0)  # heavier payload, lower fundamental
    with pytest.raises(ValueError, match="masses"):
        an.payload_sweep(arm, [-1.0])


def test_state_space(arm):
    ss = an.state_space(arm)
    A, B = arm.linearize()
    np.testing.assert_array_equal(ss["A"], A)
    np.testing.assert_array_equal(ss["B"], B)
    assert ss["C"].shape == (2 * arm.dof, 2 * arm.dof)
    tips = an.state_space(arm, outputs="tips")
    q = np.zeros(arm.dof)
    q[arm.mode_index(0)] = 1e-3
    x = np.concatenate([q, np.zeros(arm.dof)])
    assert (tips["C"] @ x)[arm.n_links] == pytest.approx(arm.tip_deflection(q, 0), rel=1e-12)
    # the imaginary parts of the undamped free-joint system are the free natural frequencies
    w = np.sort(np.abs(np.linalg.eigvals(ss["A"]).imag))[::2] / (2 * np.pi)
    np.testing.assert_allclose(w[-4:], arm.natural_frequencies(None, "free"), rtol=1e-6)
    control = pytest.importorskip("control")
    sys_ = an.to_control(tips)
    assert isinstance(sys_, control.StateSpace) and sys_.nstates == 2 * arm.dof


def test_format_table():
    df = pd.DataFrame({"a [Hz]": [1.0, np.nan], "b_c": [2, 3]})
    assert "| a [Hz] | b_c |" in an.format_table(df, "markdown")
    latex = an.format_table(df, "latex")
    assert r"\begin{tabular}" in latex and r"b\_c" in latex and "--" in latex
    assert an.format_table(df, "csv").splitlines()[0] == "a [Hz],b_c"
    assert "<table" in an.format_table(df, "html")
    with pytest.raises(ValueError, match="fmt"):
        an.format_table(df, "xls")


def test_mode_convergence_keeps_rigid_links_rigid():
    # every link got m modes, rigid ones too: the table was another arm's frequencies
    arm = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=0), flexarm.Link(0.4, 0.2, 1.0, modes=2)],
                      [flexarm.Hub(inertia=0.1), flexarm.Hub(mass=0.5, inertia=0.01)])
    table = an.mode_convergence(arm, modes=[1, 2, 3])
    own = arm.natural_frequencies(joints="locked")
    np.testing.assert_allclose(table.iloc[1][["f1 [Hz]", "f2 [Hz]"]].to_numpy(dtype=float), own, rtol=1e-12)
    assert np.isnan(table.iloc[0]["f2 [Hz]"])  # one mode on the one flexible link: one frequency
    rigid = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=0)] * 2, [flexarm.Hub(inertia=0.1)] * 2)
    with pytest.raises(ValueError, match="all rigid"):
        an.mode_convergence(rigid)
    with pytest.raises(ValueError, match="whole mode counts"):
        an.mode_convergence(arm, modes=[1.5, 2])

"""Vibration control (docs/theory.md §9, §15): input shapers against the published
closed forms and the analytic damped oscillator, shaped moves of the De Luca–Siciliano
arm, LQR against independent Riccati solutions, StateFeedback in simulate and
simulate_batch, sensor output matrices against finite differences."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import flexarm as fa
from flexarm import control as fc

MOVE = np.array([0.5, -0.3])  # [rad]
KP, KD = (2.0, 0.5), (0.8, 0.1)  # N m/rad, N m s/rad


def step_response(t, f_hz, zeta):
    """Unit step response of x'' + 2ζω x' + ω² x = ω² u (zero for t < 0)."""
    w = 2 * np.pi * f_hz
    wd = w * np.sqrt(1 - zeta**2)
    t = np.asarray(t, dtype=float)
    tp = np.maximum(t, 0.0)
    x = 1 - np.exp(-zeta * w * tp) * (np.cos(wd * tp) + zeta * w / wd * np.sin(wd * tp))
    return np.where(t >= 0, x, 0.0)


def shaped_response(shaper, t, f_hz, zeta):
    return sum(a * step_response(t - ti, f_hz, zeta) for ti, a in zip(shaper.times, shaper.amplitudes))


def residual_amplitude(x, t, f_hz, zeta):
    """Amplitude of the free vibration x − 1 at time t (position and rate of the mode)."""
    w = 2 * np.pi * f_hz
    h = 1e-6
    xd = (x(t + h) - x(t - h)) / (2 * h)
    e = x(t) - 1.0
    wd = w * np.sqrt(1 - zeta**2)
    return np.hypot(e, (xd + zeta * w * e) / wd) * np.exp(zeta * w * t)  # envelope at time 0


# ---------------------------------------------------------------------------
# Shapers
# ---------------------------------------------------------------------------


def test_zv_matches_the_published_example():
    s = fa.InputShaper("zv", 1.0, damping_ratio=0.05)
    np.testing.assert_allclose(s.amplitudes, [0.53924, 0.46076], atol=5e-6)
    np.testing.assert_allclose(s.times, [0.0, 0.50063], atol=5e-6)
    K = np.exp(-0.05 * np.pi / np.sqrt(1 - 0.05**2))
    z = fa.InputShaper("zvd", 1.0, 0.05)
    np.testing.assert_allclose(z.amplitudes, np.array([1, 2 * K, K**2]) / (1 + K) ** 2, rtol=1e-14)
    np.testing.assert_allclose(z.times, [0, 0.5 / np.sqrt(1 - 0.05**2), 1 / np.sqrt(1 - 0.05**2)], rtol=1e-14)
    for kind in ("zv", "zvd", "zvdd", "ei"):
        assert abs(fa.InputShaper(kind, 2.3, 0.1).amplitudes.sum() - 1.0) < 1e-15


@pytest.mark.parametrize("kind", ["zv", "zvd", "zvdd"])
def test_shaped_step_leaves_no_residual_vibration_on_the_oscillator(kind):
    f, zeta = 1.3, 0.05
    s = fa.InputShaper(kind, f, zeta)
    t = np.linspace(s.times[-1], s.times[-1] + 5.0, 400)
    residual = shaped_response(s, t, f, zeta) - 1.0
    unshaped = step_response(t, f, zeta) - 1.0
    assert np.abs(residual).max() < 1e-14
    assert np.abs(unshaped).max() > 0.1


def test_sensitivity_is_the_residual_ratio_of_the_oscillator():
    # Off the design frequency, the residual amplitude of the shaped step over the
    # unshaped one, compared at the same time after the last impulse, is
    # V(f) e^{ζωt_N} (the standard V is normalised by the unshaped vibration at t = 0):
    # computed here from the analytic responses.
    s = fa.InputShaper("zv", 1.0, 0.05).convolve(fa.InputShaper("ei", 2.0, 0.0, 0.1))
    for f, zeta in ((0.8, 0.05), (1.25, 0.02), (2.3, 0.0), (3.1, 0.1)):
        tl = s.times[-1] + 0.37
        shaped = residual_amplitude(lambda t: shaped_response(s, t, f, zeta), tl, f, zeta)
        plain = residual_amplitude(lambda t: step_response(t, f, zeta), tl, f, zeta)
        ratio = shaped / plain * np.exp(-zeta * 2 * np.pi * f * s.times[-1])
        assert s.sensitivity(f, zeta) == pytest.approx(ratio, rel=1e-6, abs=1e-8)


def test_zvd_is_flat_at_the_design_frequency_and_zv_is_not():
    f0 = 1.0
    h = 1e-4
    zvd, zv = fa.InputShaper("zvd", f0), fa.InputShaper("zv", f0)
    slope = lambda s: (s.sensitivity(f0 + h) - s.sensitivity(f0 - h)) / (2 * h)
    # V(f0 ± h) = O(h²) for ZVD (slope → 0), O(h) for ZV (slope π/2 per Hz here).
    assert abs(slope(zvd)) < 1e-6
    assert zvd.sensitivity(f0 + h) < 1e-7
    assert abs(zv.sensitivity(f0 + h) / h - np.pi / 2) < 1e-3
    # Damped ZVD: still zero value and zero slope at its design point.
    zd = fa.InputShaper("zvd", f0, 0.1)
    assert zd.sensitivity(f0, 0.1) < 1e-14
    assert abs((zd.sensitivity(f0 + h, 0.1) - zd.sensitivity(f0 - h, 0.1)) / (2 * h)) < 1e-5


def test_ei_stays_below_its_tolerance_over_its_design_band():
    V = 0.05
    ei = fa.InputShaper("ei", 1.0, 0.0, V)
    # Closed form of the band for ζ = 0: |(1+V)/2 cos πr + (1−V)/2| <= V, i.e.
    # cos πr <= (3V − 1)/(1 + V), r in [r_lo, 2 − r_lo].
    r_lo = np.arccos((3 * V - 1) / (1 + V)) / np.pi
    band = np.linspace(r_lo, 2 - r_lo, 801)
    v = ei.sensitivity(band)
    assert v.max() <= V * (1 + 1e-12)
    assert v[0] == pytest.approx(V, rel=1e-9) and v[-1] == pytest.approx(V, rel=1e-9)
    assert ei.sensitivity(1.0) == pytest.approx(V, rel=1e-12)
    assert r_lo < 0.81  # ±19.9 % for V = 5 %, twice ZVD's band at the same V
    zvd = fa.InputShaper("zvd", 1.0)
    assert zvd.sensitivity(r_lo) > V


def test_bad_shaper_arguments_are_value_errors():
    for args, field in ((("zz", 1.0), "kind"), (("zv", 0.0), "frequency_hz"), (("zv", -1.0), "frequency_hz"),
                        (("zv", 1.0, -0.1), "damping_ratio"), (("zv", 1.0, 1.0), "damping_ratio"),
                        (("ei", 1.0, 0.0, 0.0), "tolerance"), (("ei", 1.0, 0.0, 1.0), "tolerance"),
                        (("zv", float("nan")), "frequency_hz"), ((None, 1.0), "kind")):
        with pytest.raises(ValueError, match=field):
            fa.InputShaper(*args)
    with pytest.raises(ValueError, match="amplitudes"):
        fa.InputShaper.from_impulses([0.0, 1.0], [0.5, 0.6])
    with pytest.raises(ValueError, match="frequencies_hz"):
        fa.InputShaper("zv", 1.0).sensitivity(np.array([1.0, -1.0]))


def test_shaped_profiles_are_sums_of_shifted_copies_and_pickle():
    s = fa.InputShaper("zvd", 1.1, 0.03).convolve(fa.InputShaper("zv", 2.7))
    t = np.linspace(-0.5, 4.0, 777)
    for base in (fa.Step(0.7, 0.2), fa.Table([0.0, 0.5, 1.5], [0.0, 1.0, -0.4]), fa.Sine(0.3, 0.9, 0.2, 0.1),
                 fa.BangBang(1.0, 0.5, 1.0)):
        sh = s.shape(base)
        expected = sum(a * base(t - ti) for ti, a in zip(s.times, s.amplitudes))
        np.testing.assert_allclose(sh(t), expected, atol=1e-14)
        assert len(sh.breakpoints) == len(base.breakpoints) * len(s)
        again = pickle.loads(pickle.dumps(sh))
        np.testing.assert_array_equal(again(t), sh(t))
    ramp = s.shape(fa.Table([0.0, 1.0], [0.0, 2.0]))
    tm = np.linspace(0.01, 3.0, 50)
    h = 1e-7
    fd = (ramp(tm + h) - ramp(tm - h)) / (2 * h)
    ok = np.min(np.abs(tm[:, None] - np.asarray(ramp.breakpoints)[None, :]), axis=1) > 1e-5
    np.testing.assert_allclose(ramp.rate(tm)[ok], fd[ok], atol=1e-6)
    assert pickle.loads(pickle.dumps(s)).times.tolist() == s.times.tolist()
    assert s.shape(2.0)(10.0) == pytest.approx(2.0)


# ---------------------------------------------------------------------------
# The De Luca–Siciliano arm: shaped rest-to-rest moves under joint PD
# ---------------------------------------------------------------------------


def _controllers(targets=None):
    targets = targets if targets is not None else [0.0, 0.0]
    return [fa.JointPD(KP[i], KD[i], target=targets[i]) for i in range(2)]


def _residual(arm, shaper, t_end=20.0, window=5.0):
    """Peak |tip deflection| of each link over the last `window` seconds of the move."""
    base = [fa.Step(m) for m in MOVE]
    targets = base if shaper is None else [shaper.shape(b) for b in base]
    dt = 0.5 * fa.stable_step(arm)
    tr = fa.simulate(arm, _controllers(targets), t_end, dt)
    late = tr.t >= t_end - window
    np.testing.assert_allclose(tr.hub_angles[-1], MOVE, atol=1e-2)  # the slow closed-loop mode still decays
    return np.abs(tr.tip_deflections[late]).max(axis=0)


@pytest.fixture(scope="module")
def deluca():
    return fa.Arm.from_toml("deluca-siciliano-1991")


def test_designed_zvd_removes_the_residual_vibration(deluca):
    unshaped = _residual(deluca, None)
    assert np.all(unshaped > 2e-4)  # the step leaves vibration of the order of a millimetre
    shaper = fa.design_shaper(deluca, "zvd", controllers=_controllers(), q=MOVE)
    shaped = _residual(deluca, shaper)
    assert np.all(unshaped / shaped >= 100.0), unshaped / shaped

    # Designed on a model whose EI is 20 % low: still 20x.
    d = deluca.to_dict()
    for link in d["links"]:
        link["flexural_rigidity"] *= 0.8
    low = fa.Arm.from_dict(d)
    wrong = fa.design_shaper(low, "zvd", controllers=_controllers(), q=MOVE)
    assert wrong.times[-1] != pytest.approx(shaper.times[-1], rel=1e-3)
    robust = _residual(deluca, wrong)
    assert np.all(unshaped / robust >= 20.0), unshaped / robust


def test_vibration_modes_free_arm_are_the_natural_frequencies(deluca):
    q = np.zeros(deluca.dof)
    q[:2] = MOVE
    modes = fa.vibration_modes(deluca, q=q)
    np.testing.assert_allclose(modes["frequency_hz"], deluca.natural_frequencies(q, joints="free"), rtol=1e-7)
    assert np.all(np.abs(modes["damping_ratio"]) < 1e-9)  # the preset has no damping
    # Closed loop: the rule picks the lightly damped modes, explicit choices work.
    table = fa.vibration_modes(deluca, _controllers(), q=MOVE)
    light = table[table["damping_ratio"] < 0.2]
    s = fa.design_shaper(deluca, "zv", _controllers(), q=MOVE)
    assert len(s) == 2 ** len(light)
    one = fa.design_shaper(deluca, "zv", _controllers(), q=MOVE, modes=[0])
    assert one.times[-1] == pytest.approx(0.5 / table["damped_frequency_hz"][0], rel=1e-12)
    assert len(fa.design_shaper(deluca, "zvd", modes=[1.0, (2.0, 0.1)])) == 9
    with pytest.raises(ValueError, match="modes"):
        fa.design_shaper(deluca, modes=[99], controllers=_controllers())
    with pytest.raises(ValueError, match="no lightly damped mode"):
        fa.design_shaper(deluca, controllers=_controllers(), q=MOVE, max_frequency_hz=0.1)


def test_pd_tracking_a_shaped_trajectory(deluca):
    # A JointTrajectory reference (θ and θ̇ tracked), shaped: the shaped motion
    # is still a JointTrajectory, and tracking it leaves less vibration.
    motion = fa.JointTrajectory.rest_to_rest(np.zeros(2), MOVE, 1.0)
    shaper = fa.design_shaper(deluca, "zvd", controllers=_controllers(), q=MOVE)
    shaped = shaper.shape(motion)
    assert shaped.end_time == pytest.approx(1.0 + shaper.duration)
    dt = 0.5 * fa.stable_step(deluca)
    res = []
    for ref in (motion, shaped):
        tr = fa.simulate(deluca, [fa.JointPD(KP[i], KD[i], target=ref) for i in range(2)], 15.0, dt)
        res.append(np.abs(tr.tip_deflections[tr.t >= 10.0]).max(axis=0))
        pd = pickle.loads(pickle.dumps(fa.JointPD(1.0, 0.1, target=ref)))
        assert isinstance(pd.target, fa.JointTrajectory)
    assert np.all(res[1] * 10 < res[0])
    with pytest.raises(ValueError, match=r"torques\[0\]\.target"):
        fa.simulate(deluca, [fa.JointPD(1.0, 0.1, target=fa.JointTrajectory.rest_to_rest([0.0], [1.0], 1.0)), 0.0],
                    0.1, dt)


# ---------------------------------------------------------------------------
# LQR and state feedback
# ---------------------------------------------------------------------------


def _hamiltonian_riccati(A, B, Q, R):
    """P from the stable invariant subspace of the Hamiltonian matrix (eigenvectors)."""
    n = A.shape[0]
    H = np.block([[A, -B @ np.linalg.solve(R, B.T)], [-Q, -A.T]])
    w, V = np.linalg.eig(H)
    X = V[:, w.real < 0]
    P = np.real(X[n:] @ np.linalg.inv(X[:n]))
    return 0.5 * (P + P.T)


def test_lqr_matches_independent_riccati_solutions_and_settles(deluca):
    import control

    N, n = deluca.dof, deluca.n_links
    q = np.zeros(N)
    q[:2] = MOVE
    Q = np.diag([10.0, 10.0] + [1000.0] * (N - n) + [0.0] * N)  # hub errors and deflections
    R = np.eye(n)
    K = fa.lqr(deluca, Q, R, q=MOVE)
    assert K.shape == (n, 2 * N)
    A, B = deluca.linearize(q=q)
    K_control, _, _ = control.lqr(A, B, Q, R)
    np.testing.assert_allclose(K, K_control, rtol=1e-6, atol=1e-8)
    K_ham = np.linalg.solve(R, B.T @ _hamiltonian_riccati(A, B, Q, R))
    np.testing.assert_allclose(K, K_ham, rtol=1e-6, atol=1e-8)
    closed = np.linalg.eigvals(A - B @ K)
    assert closed.real.max() < 0

    x_ref = np.zeros(2 * N)
    x_ref[:N] = q
    law = fa.StateFeedback(K, reference=x_ref)
    # The feedback adds no stiffer mode than the step allows (RK4: |λ| dt < 2.78).
    dt = min(0.5 * fa.stable_step(deluca), 1.5 / np.abs(closed).max())
    tr = fa.simulate(deluca, law, 12.0, dt)
    np.testing.assert_allclose(tr.hub_angles[-1], MOVE, atol=2e-4)
    assert np.abs(tr.tip_deflections[tr.t > 10.0]).max() < 1e-4  # a tenth of what a PD step leaves
    # The recorded torques are the law at the recorded states.
    k = len(tr.t) // 3
    np.testing.assert_allclose(tr.tau[k], -K @ (np.r_[tr.q[k], tr.qd[k]] - x_ref), rtol=1e-12, atol=1e-14)
    # Same in a batch, bit for bit, and mixed with per-joint cases.
    runs = fa.simulate_batch(deluca, [law, [0.0, 0.0]], 2.0, dt)
    single = fa.simulate(deluca, law, 2.0, dt)
    np.testing.assert_array_equal(runs[0].q, single.q)
    assert np.all(runs[1].q == 0.0)
    assert "StateFeedback" in single.metadata["torques"][0]


def test_state_feedback_reference_table_feedforward_and_errors(deluca):
    N, n = deluca.dof, deluca.n_links
    K = np.zeros((n, 2 * N))
    K[0, 0], K[1, 1], K[0, N], K[1, N + 1] = KP[0], KP[1], KD[0], KD[1]
    # A PD as a state feedback with a reference table = JointPD on the same Table
    # (reference rates set to the table's slopes, as JointPD does).
    times = np.array([0.0, 1.0, 3.0])
    th = np.array([[0.0, 0.0], [0.2, -0.1], MOVE])
    ref = np.zeros((3, 2 * N))
    ref[:, :2] = th
    slope = np.diff(th, axis=0) / np.diff(times)[:, None]
    dt = 0.5 * fa.stable_step(deluca)
    tables = [fa.Table(times, th[:, i]) for i in range(2)]
    pd = fa.simulate(deluca, [fa.JointPD(KP[i], KD[i], target=tables[i], feedforward=0.01) for i in range(2)],
                     4.0, dt)
    # JointPD's reference rate is the slope: give the state feedback a rate table that
    # is piecewise constant, via extra knots just after each breakpoint.
    eps = 1e-9
    t2 = np.array([0.0, eps, 1.0, 1.0 + eps, 3.0, 3.0 + eps])
    ref2 = np.zeros((6, 2 * N))
    ref2[:, :2] = np.interp(t2, times, th[:, 0])[:, None] * [1, 0] + np.interp(t2, times, th[:, 1])[:, None] * [0, 1]
    ref2[1:3, N:N + 2] = slope[0]
    ref2[3:5, N:N + 2] = slope[1]
    sf = fa.StateFeedback(K, reference=ref2, reference_times=t2, feedforward=[0.01, 0.01])
    out = fa.simulate(deluca, sf, 4.0, dt)
    np.testing.assert_allclose(out.q, pd.q, atol=1e-6)
    assert pickle.loads(pickle.dumps(sf)).reference.shape == (6, 2 * N)

    with pytest.raises(ValueError, match=r"torques\.K"):
        fa.simulate(deluca, fa.StateFeedback(np.zeros((2, 4))), 0.1, dt)
    with pytest.raises(ValueError, match=r"StateFeedback\.reference"):
        fa.StateFeedback(K, reference=np.zeros(3))
    with pytest.raises(ValueError, match=r"StateFeedback\.feedforward"):
        fa.StateFeedback(K, feedforward=[0.0])
    with pytest.raises(ValueError, match=r"StateFeedback\.K\[0, 1\]"):
        fa.StateFeedback(np.array([[1.0, np.nan]]))
    with pytest.raises(ValueError, match="Q has shape"):
        fa.lqr(deluca, np.eye(3), np.eye(2))
    with pytest.raises(ValueError, match="R is not positive definite"):
        fa.lqr(deluca, np.eye(2 * N), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="symmetric"):
        fa.lqr(deluca, np.eye(2 * N) + np.triu(np.ones((2 * N, 2 * N)), 1), 1.0)


# ---------------------------------------------------------------------------
# Sensor outputs of the linear model
# ---------------------------------------------------------------------------


def test_sensor_matrices_against_the_nonlinear_kinematics(deluca):
    N, n = deluca.dof, deluca.n_links
    q0 = np.zeros(N)
    q0[:2] = MOVE
    rng = np.random.default_rng(3)
    dx = rng.normal(size=2 * N)
    h = 1e-6
    C = fa.sensor_matrix(deluca, "end_effector", q=q0)
    fd = (deluca.end_effector(q0 + h * dx[:N]) - deluca.end_effector(q0 - h * dx[:N])) / (2 * h)
    np.testing.assert_allclose(C @ dx, fd, rtol=1e-6, atol=1e-9)
    tips = fa.sensor_matrix(deluca, "tip_deflections")
    np.testing.assert_allclose(tips @ np.r_[q0 + dx[:N], dx[N:]],
                               [deluca.tip_deflection(q0 + dx[:N], i) for i in range(n)], rtol=1e-12)
    np.testing.assert_array_equal(fa.sensor_matrix(deluca, "hub_angles") @ dx, dx[:n])
    np.testing.assert_array_equal(fa.sensor_matrix(deluca, "hub_rates") @ dx, dx[N:N + n])
    # Strain: depth/2 times the curvature of the deflection w(x) = Σ φ_j(x) δ_j,
    # here by a second difference of w along the link.
    link, x, depth = 1, 0.2, 0.004
    S = fa.sensor_matrix(deluca, "strain", link=link, x=x, depth=depth)
    k0, m = deluca.mode_index(link), deluca.mode_count(link)
    delta = dx[k0:k0 + m]
    hx = 1e-4
    w = [deluca.modes(link).shape(np.array([x + s * hx]), 0)[:, 0] @ delta for s in (-1, 0, 1)]
    np.testing.assert_allclose(S @ dx, 0.5 * depth * (w[0] - 2 * w[1] + w[2]) / hx**2, rtol=1e-5)
    with pytest.raises(ValueError, match="depth"):
        fa.sensor_matrix(deluca, "strain", link=0, x=0.1)
    with pytest.raises(ValueError, match="sensor"):
        fa.sensor_matrix(deluca, "torque")


# ---------------------------------------------------------------------------
# flexarm shape
# ---------------------------------------------------------------------------


def test_cli_shape_table_figure_and_errors(tmp_path):
    from click.testing import CliRunner

    from flexarm.cli import cli

    args = ["shape", "deluca-siciliano-1991", "--move", "0.5,-0.3", "--kp", "2,0.5", "--kd", "0.8,0.1",
            "--duration", "12", "--lqr", "--format", "csv", "--out", str(tmp_path), "-q"]
    result = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    import io

    import pandas as pd

    table = pd.read_csv(io.StringIO(result.output))
    assert list(table["case"]) == ["step", "zvd", "lqr"]
    res = table.set_index("case")
    for i in range(2):
        col = f"residual |tip[{i}]| [mm]"
        assert res.loc["zvd", col] * 50 < res.loc["step", col]
    assert (tmp_path / "shape.png").stat().st_size > 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "shape.csv"), table)
    bad = CliRunner().invoke(cli, ["shape", "deluca-siciliano-1991", "--move", "0.5"])
    assert bad.exit_code == 2 and "--move" in bad.output
    bad = CliRunner().invoke(cli, ["shape", "deluca-siciliano-1991", "--move", "0.5,0.1", "--kp", "-1"])
    assert bad.exit_code == 2


def test_plot_sensitivity_draws_the_curves(tmp_path):
    from flexarm.plots import plot_sensitivity

    zv, ei = fa.InputShaper("zv", 1.0), fa.InputShaper("ei", 1.0)
    f = np.linspace(0.5, 1.5, 101)
    fig = plot_sensitivity({"ZV": zv, "EI": ei}, f, design_hz=1.0, tolerance=0.05, path=tmp_path / "s.png")
    lines = fig.axes[0].get_lines()
    np.testing.assert_allclose(lines[0].get_ydata(), 100 * zv.sensitivity(f))
    np.testing.assert_allclose(lines[1].get_ydata(), 100 * ei.sensitivity(f))
    assert (tmp_path / "s.png").stat().st_size > 0


def _sagging_arm(joint=None):
    link = fa.Link(0.5, 0.2, 20.0, modes=2)
    hubs = [fa.Hub(0.0, 0.1), fa.Hub(1.0, 0.1, joint=joint)]
    return fa.Arm([link, link], hubs, fa.Payload(0.1, 0.0005), (0.0, -9.81))


@pytest.mark.parametrize("joint", [None, fa.ElasticJoint(200.0, 1e-5, 50.0)])
def test_a_linear_model_about_a_falling_arm_warns_and_the_equilibrium_is_at_rest(joint):
    # Under gravity the straight arm at zero torque accelerates (q̈ ~ 60 rad/s²): its "modes" were
    # returned without a word. static_equilibrium gives the sagged links and the holding torques.
    import warnings

    arm = _sagging_arm(joint)
    with pytest.warns(fc.NotAtRestWarning, match="not at rest.*static_equilibrium"):
        fc.vibration_modes(arm, q=[0.3, -0.2])
    q, tau = fc.static_equilibrium(arm, [0.3, -0.2])
    np.testing.assert_array_equal(q[:2], [0.3, -0.2])
    assert np.abs(q[2:]).max() > 1e-4  # the links sag
    qdd = arm.forward_dynamics(q, np.zeros(arm.dof), tau)
    assert np.abs(qdd).max() < 1e-9, qdd  # at rest: the independent check
    with warnings.catch_warnings():
        warnings.simplefilter("error", fc.NotAtRestWarning)
        fc.vibration_modes(arm, q=q, tau=tau)
        fc.lqr(arm, np.eye(2 * arm.dof), np.eye(2), q=q, tau=tau)
        fc.vibration_modes(fa.Arm(arm.links, arm.hubs, arm.payload), q=[0.3, -0.2])  # no gravity
    with pytest.raises(ValueError, match="theta"):
        fc.static_equilibrium(arm, [0.3])

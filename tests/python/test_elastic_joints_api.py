"""Elastic joints (docs/theory.md §21) through the Python layer: model files, pickles, trajectory
signals and exports, sensors, joint PD on the motor, shapers, sweeps, the CLI, CasADi,
identification and the environments. The physics itself is tested elsewhere; here every entry
point is checked against an independent route to the same number (the arm built directly, the
state-space solution, an analytic frequency, the simulated states)."""

from __future__ import annotations

import io
import multiprocessing
import pickle
import tomllib
import warnings

import numpy as np
import pandas as pd
import pytest
import scipy.linalg
from click.testing import CliRunner

import flexarm
from flexarm.cli import cli
from flexarm.model_file import ModelFileError, model_from_dict

K1, JM, R, D1 = 4.0, 1e-4, 30.0, 0.005  # joint 0: k [N m/rad], J_m [kg m²], r, d [N m s/rad]

MODEL_TOML = f"""
name = "elastic-test"
gravity = [0.0, 0.0]

[[links]]
length = 0.5
mass_per_length = 0.2
flexural_rigidity = 1.0
modes = 2

[[links]]
length = 0.5
mass_per_length = 0.2
flexural_rigidity = 1.0
modes = 2

[[hubs]]
inertia = 0.1
torque_limit = 0.5
joint = {{ stiffness = {K1}, rotor_inertia = {JM}, gear_ratio = {R}, damping = {D1} }}

[[hubs]]
mass = 1.0
inertia = 0.1
torque_limit = 0.5

[payload]
mass = 0.1
inertia = 0.0005

[[torques]]
type = "bang-bang"
amplitude = 0.1
switch_time = 0.5
end_time = 1.0

[[torques]]
type = "constant"
value = 0.0

[simulation]
t_end = 1.5
dt = 0.001
method = "rk4"
"""


@pytest.fixture()
def model_path(tmp_path):
    p = tmp_path / "elastic.toml"
    p.write_text(MODEL_TOML, encoding="utf-8")
    return p


def direct_arm(joint0=True, joint1=None, gravity=(0.0, 0.0)):
    """The arm of MODEL_TOML built with the constructors (an independent route from the file)."""
    links = [flexarm.Link(0.5, 0.2, 1.0, modes=2), flexarm.Link(0.5, 0.2, 1.0, modes=2)]
    j0 = flexarm.ElasticJoint(stiffness=K1, rotor_inertia=JM, gear_ratio=R, damping=D1) if joint0 else None
    hubs = [flexarm.Hub(0.0, 0.1, 0.0, 0.5, j0), flexarm.Hub(1.0, 0.1, 0.0, 0.5, joint1)]
    return flexarm.Arm(links, hubs, flexarm.Payload(0.1, 0.0005), gravity)


def random_state(arm, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=arm.dof) * 0.3, rng.normal(size=arm.dof), rng.normal(size=arm.n_links) * 0.1


def same_dynamics(a, b, seed=0):
    q, qd, tau = random_state(a, seed)
    assert a.dof == b.dof
    np.testing.assert_array_equal(a.mass_matrix(q), b.mass_matrix(q))
    np.testing.assert_array_equal(a.forward_dynamics(q, qd, tau), b.forward_dynamics(q, qd, tau))


# -- model files ----------------------------------------------------------------------------------


def test_model_file_joint_builds_the_arm_of_the_constructors(model_path):
    m = flexarm.load_model(model_path)
    assert list(m.arm.elastic_joints) == [0] and m.arm.dof == 2 + 4 + 1
    j = m.arm.hubs[0].joint
    assert (j.stiffness, j.rotor_inertia, j.gear_ratio, j.damping, j.motor_friction, j.rotor) == \
        (K1, JM, R, D1, 0.0, "reduced")
    assert m.arm.hubs[1].joint is None
    same_dynamics(m.arm, direct_arm())


def test_model_file_round_trip_keeps_the_joint(model_path):
    m = flexarm.load_model(model_path)
    for text in (m.to_toml(), m.arm.to_toml()):
        again = flexarm.Arm.from_dict(tomllib.loads(text))
        assert again.hubs[0].joint is not None and again.hubs[1].joint is None
        assert again.hubs[0].joint.reflected_inertia == pytest.approx(JM * R * R, rel=1e-15)
        same_dynamics(again, m.arm, seed=3)
    complete = direct_arm(joint1=flexarm.ElasticJoint(stiffness=2.0, rotor_inertia=3e-5, gear_ratio=10.0,
                                                      motor_friction=0.01, rotor="complete"))
    back = flexarm.Arm.from_dict(tomllib.loads(complete.to_toml()))
    assert back.hubs[1].joint.rotor == "complete" and back.hubs[1].joint.motor_friction == 0.01
    same_dynamics(back, complete, seed=4)


def test_a_hub_without_a_joint_table_has_todays_rigid_equations(model_path):
    d = tomllib.loads(MODEL_TOML)
    del d["hubs"][0]["joint"]
    arm = model_from_dict(d).arm
    assert arm.n_elastic == 0 and arm.dof == 6
    assert "joint" not in arm.to_dict()["hubs"][0]
    same_dynamics(arm, direct_arm(joint0=False))


@pytest.mark.parametrize("joint, key, words", [
    ({"stiffness": -1.0, "rotor_inertia": 1e-4}, "hubs[0].joint.stiffness", "positive"),
    ({"stiffness": 0.0, "rotor_inertia": 1e-4}, "hubs[0].joint.stiffness", "positive"),
    ({"stiffness": 1.0}, "hubs[0].joint.rotor_inertia", "missing"),
    ({"stiffness": 1.0, "rotor_inertia": 0.0}, "hubs[0].joint.rotor_inertia", "positive"),
    ({"stiffness": 1.0, "rotor_inertia": 1e-4, "gear_ratio": -2.0}, "hubs[0].joint.gear_ratio", "positive"),
    ({"stiffness": 1.0, "rotor_inertia": 1e-4, "damping": -0.1}, "hubs[0].joint.damping", ">= 0"),
    ({"stiffness": 1.0, "rotor_inertia": 1e-4, "rotor": "full"}, "hubs[0].joint.rotor", "'reduced' or 'complete'"),
    ({"stiffness": 1.0, "rotor_inertia": 1e-4, "stifness": 2.0}, "hubs[0].joint.stifness", "unknown key"),
    (3.0, "hubs[0].joint", "a table"),
])
def test_bad_joint_tables_name_the_field(joint, key, words):
    d = tomllib.loads(MODEL_TOML)
    d["hubs"][0]["joint"] = joint
    with pytest.raises(ModelFileError) as err:
        model_from_dict(d, source="m.toml")
    assert err.value.key == key and words in str(err.value), str(err.value)
    assert str(err.value).startswith(f"m.toml: {key}: ")


def test_joint_parameters_only_inside_an_existing_hub():
    """A joint lives in its hub's table, so parameters for a joint that does not exist cannot be
    written; the extra [[hubs]] table that would try is refused by the hub count."""
    d = tomllib.loads(MODEL_TOML)
    d["hubs"].append({"joint": {"stiffness": 1.0, "rotor_inertia": 1e-4}})
    with pytest.raises(ModelFileError, match=r"hubs: got 3 hubs for 2 links"):
        model_from_dict(d)
    d = tomllib.loads(MODEL_TOML)
    d["joints"] = [{"stiffness": 1.0}]
    with pytest.raises(ModelFileError, match=r"joints: unknown key"):
        model_from_dict(d)


def test_one_rigid_link_on_an_elastic_joint_from_a_file_has_the_analytic_frequency():
    """ω² = k (1/(r² J_m) + 1/J_l), J_l = J_h + ρl³/3 + m_p l² + J_p (motor free, no gravity)."""
    k, jm, r, jh, rho, l, mp, jp = 3.0, 2e-4, 12.0, 0.02, 0.4, 0.7, 0.15, 1e-3
    d = {"links": [{"length": l, "mass_per_length": rho, "flexural_rigidity": 5.0, "modes": 0}],
         "hubs": [{"inertia": jh, "joint": {"stiffness": k, "rotor_inertia": jm, "gear_ratio": r}}],
         "payload": {"mass": mp, "inertia": jp}}
    arm = flexarm.Arm.from_dict(d)
    jl = jh + rho * l**3 / 3 + mp * l**2 + jp
    f = np.sqrt(k * (1 / (r * r * jm) + 1 / jl)) / (2 * np.pi)
    np.testing.assert_allclose(arm.natural_frequencies(joints="free"), [f], rtol=1e-9)


# -- pickles, batch, multiprocessing -------------------------------------------------------------


def _forward(args):
    arm, q, qd, tau = args
    return arm.forward_dynamics(q, qd, tau)


def test_pickle_and_processes_keep_the_joint(model_path):
    arm = flexarm.load_model(model_path).arm
    back = pickle.loads(pickle.dumps(arm))
    assert type(back) is flexarm.Arm and back.hubs[0].joint.stiffness == K1
    same_dynamics(back, arm)
    q, qd, tau = random_state(arm, 5)
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        remote = pool.map(_forward, [(arm, q, qd, tau)])[0]
    np.testing.assert_array_equal(remote, arm.forward_dynamics(q, qd, tau))


def test_batch_equals_simulate_on_elastic_arms(model_path):
    m = flexarm.load_model(model_path)
    torques = m.make_torques()
    runs = flexarm.simulate_batch([m.arm, direct_arm(joint1=flexarm.ElasticJoint(stiffness=1.0, rotor_inertia=1e-4))],
                                  torques, 0.5, 1e-3, method="rk4")
    one = flexarm.simulate(m.arm, torques, 0.5, 1e-3, method="rk4")
    np.testing.assert_array_equal(runs[0].q, one.q)
    assert runs[0].elastic_joints == [0] and runs[1].elastic_joints == [0, 1]


# -- trajectory signals and exports ------------------------------------------------------------


@pytest.fixture()
def run(model_path):
    m = flexarm.load_model(model_path)
    return m.arm, flexarm.simulate(m.arm, m.make_torques(), 1.0, 1e-3, method="rk4")


def test_motor_angles_and_torsions_from_the_states(run):
    arm, tr = run
    m = arm.motor_index(0)
    assert m == arm.dof - 1
    np.testing.assert_array_equal(tr.motor_angles[:, 0], tr.q[:, m])
    np.testing.assert_array_equal(tr.motor_velocities[:, 0], tr.qd[:, m])
    np.testing.assert_allclose(tr.joint_torsions[:, 0], K1 * (tr.q[:, m] - tr.q[:, 0]), rtol=1e-15)
    assert np.abs(tr.joint_torsions).max() > 1e-3  # the bang-bang twists the joint
    y, _, unit = flexarm.analysis.get_signal(tr, "torsion[0]", arm)
    np.testing.assert_allclose(y, tr.joint_torsions[:, 0], rtol=1e-15)
    assert unit == "N m"
    np.testing.assert_array_equal(flexarm.analysis.get_signal(tr, "q_m[0]")[0], tr.q[:, m])  # from metadata
    with pytest.raises(ValueError, match=r"joint 1 is not elastic"):
        flexarm.analysis.get_signal(tr, "torsion[1]", arm)
    stats = flexarm.analysis.summary_statistics(tr, arm)
    row = stats.set_index("signal").loc["torsion[0]"]
    assert row["max"] == pytest.approx(tr.joint_torsions.max(), rel=1e-15)


def test_exports_carry_motor_angles_and_torsions(run, tmp_path):
    arm, tr = run
    df = tr.to_pandas()
    np.testing.assert_array_equal(df["q_m[0]"].to_numpy(), tr.q[:, -1])
    np.testing.assert_allclose(df["torsion[0]"].to_numpy(), K1 * (tr.q[:, -1] - tr.q[:, 0]), rtol=1e-15)
    assert df.attrs["units"]["torsion[0]"] == "N m"
    for suffix in (".csv", ".npz"):
        path = tr.save(tmp_path / f"run{suffix}")
        back = flexarm.Trajectory.load(path)
        np.testing.assert_array_equal(back.q, tr.q)
        np.testing.assert_allclose(back.joint_torsions, tr.joint_torsions, rtol=1e-15)
        assert back.arm.hubs[0].joint.stiffness == K1
    header = (tmp_path / "run.csv").read_text().splitlines()[2]
    assert header.endswith("q_m[0],torsion[0]")
    pytest.importorskip("xarray")
    ds = tr.to_xarray()
    assert list(ds["motor"].values) == [0]
    np.testing.assert_allclose(ds["torsion"].sel(motor=0).values, tr.joint_torsions[:, 0], rtol=1e-15)
    again = flexarm.Trajectory.from_xarray(ds)
    np.testing.assert_array_equal(again.q, tr.q)
    np.testing.assert_array_equal(again.joint_torsions, tr.joint_torsions)


def test_rigid_arm_outputs_have_no_motor_signals():
    arm = direct_arm(joint0=False)
    tr = flexarm.simulate(arm, [flexarm.Step(0.1), flexarm.Constant(0.0)], 0.2, 1e-3, method="rk4")
    assert "elastic_joints" not in tr.metadata and tr.elastic_joints == []
    n, N = 2, arm.dof
    expected = (["theta[0]", "theta[1]"] + [f"delta[{i},{j}]" for i in range(2) for j in (1, 2)]
                + ["theta_dot[0]", "theta_dot[1]"] + [f"delta_dot[{i},{j}]" for i in range(2) for j in (1, 2)]
                + ["tau[0]", "tau[1]", "kinetic_energy", "potential_energy", "end_effector_x", "end_effector_y",
                   "tip_deflection[0]", "tip_deflection[1]"])
    assert list(tr.to_pandas().columns) == expected
    names = [c for c, _ in tr._columns()]
    assert names == (["t"] + [f"q[{k}]" for k in range(N)] + [f"qd[{k}]" for k in range(N)]
                     + [f"tau[{i}]" for i in range(n)] + ["kinetic", "potential", "end_effector_x", "end_effector_y"]
                     + [f"tip_deflection[{i}]" for i in range(n)])
    assert not any("q_m" in s or "torsion" in s for s in flexarm.analysis.signal_names(arm))
    assert not any("q_m" in s or "torsion" in s for s in flexarm.analysis.summary_statistics(tr, arm)["signal"])
    pytest.importorskip("xarray")
    assert "motor" not in tr.to_xarray().dims


# -- sensors, joint PD, shapers, LQR -----------------------------------------------------------


def test_motor_sensors_are_linear_maps_of_the_state(model_path):
    arm = flexarm.load_model(model_path).arm
    N = arm.dof
    x = np.random.default_rng(2).normal(size=2 * N)
    m = arm.motor_index(0)
    assert flexarm.sensor_matrix(arm, "motor_angles") @ x == pytest.approx([x[m]])
    assert flexarm.sensor_matrix(arm, "motor_rates") @ x == pytest.approx([x[N + m]])
    assert flexarm.sensor_matrix(arm, "joint_torsions") @ x == pytest.approx([K1 * (x[m] - x[0])])
    np.testing.assert_array_equal(flexarm.sensor_matrix(arm, "hub_angles") @ x, x[:2])  # the link angles
    with pytest.raises(ValueError, match=r"needs an arm with elastic joints"):
        flexarm.sensor_matrix(direct_arm(joint0=False), "joint_torsions")


def test_joint_pd_gain_reads_the_motor_angle_as_the_simulation_does(model_path):
    """Small motion about the straight arm: the simulated JointPD run equals exp((A − B K) t) x0
    with K from joint_pd_gain; a K that read the link angle instead would not."""
    arm = flexarm.load_model(model_path).arm
    N = arm.dof
    pd_ = [flexarm.JointPD(0.6, 0.2), flexarm.JointPD(0.4, 0.1)]
    K = flexarm.control.joint_pd_gain(arm, pd_)
    m = arm.motor_index(0)
    assert K[0, m] == 0.6 and K[0, N + m] == 0.2 and K[0, 0] == 0.0 and K[1, 1] == 0.4
    A, B = arm.linearize()
    x0 = np.zeros(2 * N)
    x0[N + 2] = 1e-3  # a small modal rate
    x0[m] = 1e-3      # and a small motor offset
    T = 0.4
    tr = flexarm.simulate(arm, pd_, T, 2e-5, q0=x0[:N], qd0=x0[N:], method="rk4")
    x_sim = np.concatenate([tr.q[-1], tr.qd[-1]])
    x_lin = scipy.linalg.expm((A - B @ K) * T) @ x0
    scale = np.abs(x_lin).max()
    assert np.abs(x_sim - x_lin).max() < 1e-4 * scale
    K_link = K.copy()
    K_link[0, [m, N + m]] = 0.0
    K_link[0, [0, N]] = [0.6, 0.2]
    assert np.abs(x_sim - scipy.linalg.expm((A - B @ K_link) * T) @ x0).max() > 1e-2 * scale


def test_vibration_modes_and_shaper_of_an_elastic_arm(model_path):
    d = tomllib.loads(MODEL_TOML)
    d["hubs"][0]["joint"]["damping"] = 0.0
    arm = model_from_dict(d).arm
    free = flexarm.vibration_modes(arm)
    np.testing.assert_allclose(free["frequency_hz"], arm.natural_frequencies(joints="free"), rtol=1e-8)
    pd_ = [flexarm.JointPD(0.6, 0.2), flexarm.JointPD(0.4, 0.1)]
    closed = flexarm.vibration_modes(arm, pd_)
    A, B = arm.linearize()
    lam = np.linalg.eigvals(A - B @ flexarm.control.joint_pd_gain(arm, pd_))
    w = np.sort(np.abs(lam[lam.imag > 1e-6]))
    np.testing.assert_allclose(closed["frequency_hz"], w / (2 * np.pi), rtol=1e-10)
    shaper = flexarm.design_shaper(arm, "zv", pd_, max_frequency_hz=1.0)
    chosen = closed[(closed.damping_ratio < 0.2) & (closed.frequency_hz <= 1.0)]
    # a ZV shaper per mode: two impulses each, convolved: 2^modes impulses spanning Σ half damped periods
    assert len(shaper.times) == 2 ** len(chosen)
    np.testing.assert_allclose(shaper.times[-1], np.sum(0.5 / chosen.damped_frequency_hz), rtol=1e-9)


def test_lqr_and_static_state_with_elastic_joints(model_path):
    from flexarm.optimal_control._common import static_state

    arm = direct_arm(gravity=(0.0, -9.81))
    x, u = static_state(arm, np.array([0.4, -0.3]))
    N = arm.dof
    assert x[arm.motor_index(0)] != pytest.approx(0.4)  # the spring is stretched to hold the link
    np.testing.assert_allclose(arm.forward_dynamics(x[:N], x[N:], u), 0.0, atol=1e-9)
    K = flexarm.lqr(arm, np.ones(2 * N), 1.0, q=x[:N], tau=u)
    A, B = arm.linearize(q=x[:N], tau=u)
    assert np.linalg.eigvals(A - B @ K).real.max() < 0


# -- sweeps --------------------------------------------------------------------------------------


def test_sweep_over_joint_stiffness(model_path):
    arm = flexarm.load_model(model_path).arm
    ks = [2.0, 8.0]
    table = flexarm.sweep(arm, {"hubs[0].joint.stiffness": ks}, metrics=["free_frequencies[0]", "locked_frequencies[0]"],
                          progress=False)
    for k, (_, row) in zip(ks, table.iterrows()):
        direct = flexarm.Arm(arm.links, [flexarm.Hub(0.0, 0.1, 0.0, 0.5, flexarm.ElasticJoint(
            stiffness=k, rotor_inertia=JM, gear_ratio=R, damping=D1)), arm.hubs[1]], arm.payload)
        assert row["free_frequencies[0]"] == pytest.approx(direct.natural_frequencies(joints="free")[0], rel=1e-12)
        assert row["locked_frequencies[0]"] == pytest.approx(direct.natural_frequencies(joints="locked")[0], rel=1e-12)
    with pytest.raises(ValueError, match=r"hubs\[1\] has no 'joint'.*rigid"):
        flexarm.sweep(arm, {"hubs[1].joint.stiffness": [1.0]}, metrics=["free_frequencies[0]"], progress=False)
    bad = flexarm.sweep(arm, {"hubs[0].joint.stiffness": [-1.0]}, metrics=["free_frequencies[0]"], progress=False)
    assert "hubs[0].joint.stiffness" in bad["error"][0]


# -- CLI -----------------------------------------------------------------------------------------


def cli_run(*args):
    result = CliRunner().invoke(cli, list(args), catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result


def test_cli_simulate_and_frequencies_of_an_elastic_model(model_path, tmp_path):
    out = tmp_path / "run.csv"
    res = cli_run("simulate", str(model_path), "--format", "csv", "--out", str(out), "-q")
    table = pd.read_csv(io.StringIO(res.stdout)).set_index("signal")
    m = flexarm.load_model(model_path)
    tr = flexarm.simulate(m.arm, m.make_torques(), 1.5, 1e-3, method="rk4")
    assert table.loc["torsion[0]", "max"] == pytest.approx(tr.joint_torsions.max(), rel=1e-5)
    assert table.loc["q_m[0]", "final"] == pytest.approx(tr.motor_angles[-1, 0], rel=1e-5)
    back = flexarm.Trajectory.load(out)
    np.testing.assert_allclose(back.joint_torsions, tr.joint_torsions, rtol=1e-12)
    res = cli_run("frequencies", str(model_path), "--format", "csv")
    freq = pd.read_csv(io.StringIO(res.stdout))
    np.testing.assert_allclose(freq["free [Hz]"], m.arm.natural_frequencies(joints="free"), rtol=1e-5)
    np.testing.assert_allclose(freq["locked [Hz]"], m.arm.natural_frequencies(joints="locked"), rtol=1e-5)
    text = cli_run("frequencies", str(model_path)).stdout
    assert "elastic joint 0 (locked: motors held)" in text


def test_cli_report_and_figures_show_the_joints(model_path, tmp_path):
    cli_run("report", str(model_path), "--output", str(tmp_path / "r.html"), "--no-convergence", "-q")
    html = (tmp_path / "r.html").read_text(encoding="utf-8")
    assert "Elastic joints" in html and "torsion[0]" in html
    cli_run("simulate", str(model_path), "--figures", str(tmp_path / "figs"), "-q")
    assert (tmp_path / "figs" / "joint_torsions.png").stat().st_size > 1000


# -- CasADi and identification -------------------------------------------------------------------


def test_casadi_dynamics_of_an_elastic_arm():
    fc = pytest.importorskip("flexarm.casadi")
    from flexarm.identification import arm_with_parameters

    arm = direct_arm(joint1=flexarm.ElasticJoint(stiffness=2.0, rotor_inertia=5e-5, gear_ratio=15.0, damping=0.01,
                                                 motor_friction=0.02), gravity=(0.0, -9.81))
    N = arm.dof
    q, qd, tau = random_state(arm, 7)
    f = fc.dynamics(arm)
    np.testing.assert_allclose(np.asarray(f(np.r_[q, qd], tau)).ravel()[N:], arm.forward_dynamics(q, qd, tau),
                               rtol=1e-12, atol=1e-12)
    names = [s for s in fc.parameter_names(arm) if s.startswith("joints[")]
    assert names == [f"joints[{i}].{w}" for i in (0, 1) for w in ("stiffness", "damping", "reflected_inertia",
                                                                    "motor_friction")]
    p0 = fc.nominal_parameters(arm, names)
    np.testing.assert_allclose(p0, [K1, D1, JM * R * R, 0.0, 2.0, 0.01, 5e-5 * 225, 0.02], rtol=1e-15)
    fp = fc.dynamics(arm, params=names)
    p1 = p0 * np.array([1.5, 2.0, 0.7, 1.0, 0.8, 1.2, 1.3, 0.5]) + np.array([0, 0, 0, 0.01, 0, 0, 0, 0])
    other = arm_with_parameters(arm, dict(zip(names, p1)))
    assert other.hubs[0].joint.rotor_inertia == pytest.approx(p1[2] / R**2, rel=1e-15)
    np.testing.assert_allclose(np.asarray(fp(np.r_[q, qd], tau, p1)).ravel()[N:],
                               other.forward_dynamics(q, qd, tau), rtol=1e-10, atol=1e-10)


def test_identification_recovers_the_joint_parameters():
    from flexarm.identification import identify, multisine, simulate_measurements

    joint = flexarm.ElasticJoint(stiffness=2.0, rotor_inertia=2e-4, gear_ratio=20.0, damping=0.02)
    arm = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=1)], [flexarm.Hub(inertia=0.05, joint=joint)],
                      flexarm.Payload(0.1, 5e-4))
    t, tau = multisine(20.0, 200.0, (0.1, 8.0), [0.05])
    signals = ["theta[0]", "q_m[0]", "tip[0]"]
    data = simulate_measurements(arm, t, tau, signals, {s: 0.0 for s in signals})
    data.noise = {"theta[0]": 1e-6, "q_m[0]": 1e-6, "tip[0]": 1e-7}
    names = ["joints[0].stiffness", "joints[0].damping", "joints[0].reflected_inertia"]
    truth = np.array([2.0, 0.02, 2e-4 * 400])
    start = truth * np.array([1.3, 0.6, 1.25])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lin = identify(arm, data, names, method="linear", start=start)
        oe = identify(arm, data, names, method="output-error", start=start)
    np.testing.assert_allclose(lin.values, truth, rtol=2e-3)  # filtered derivatives
    np.testing.assert_allclose(oe.values, truth, rtol=1e-6)
    with pytest.raises(ValueError, match=r"joint 0 is rigid"):
        rigid = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=1)], [flexarm.Hub(inertia=0.05)])
        simulate_measurements(rigid, t, tau, ["q_m[0]"], {"q_m[0]": 0.0})


# -- environments --------------------------------------------------------------------------------


def test_envs_keep_the_joint_and_start_with_the_spring_at_rest(model_path):
    pytest.importorskip("gymnasium")
    from flexarm import envs

    env = envs.RestToRestEnv(model=str(model_path), randomize={"hub_friction": (0.0, 0.01)})
    env.reset(seed=3, options={"start": [0.3, -0.2]})
    arm = env.engine.arms[0]
    assert arm.hubs[0].joint is not None and arm.hubs[0].joint.stiffness == K1
    q, _ = env.engine.state(0)
    assert q[arm.motor_index(0)] == pytest.approx(0.3)
    np.testing.assert_allclose(arm.forward_dynamics(q, np.zeros(arm.dof), np.zeros(2)), 0.0, atol=1e-12)


def test_env_motor_sensor_reads_the_motor_coordinates(model_path):
    pytest.importorskip("gymnasium")
    from flexarm import envs

    env = envs.RestToRestEnv(model=str(model_path), sensors=("modal", "motors"))
    obs, _ = env.reset(seed=0, options={"start": [0.2, 0.1]})
    for _ in range(3):
        obs, *_ = env.step(np.array([0.2, -0.1], dtype=np.float32))
    names = env.engine.observation_names()
    q, qd = env.engine.state(0)
    arm = env.engine.arms[0]
    got = dict(zip(names, obs))
    m = arm.motor_index(0)
    assert got["motors[0]"] == pytest.approx(q[m], rel=1e-6) and got["motors[1]"] == pytest.approx(qd[m], rel=1e-6)
    assert len([s for s in names if s.startswith("modal[")]) == 2 * 4  # δ and δ̇ only, not the motor
    with pytest.raises(ValueError, match=r"'motors'.*needs elastic joints"):
        envs.RestToRestEnv(model="deluca-siciliano-1991", sensors=("motors",))


def test_dask_sweep_of_an_elastic_arm_equals_the_local_one(model_path):
    distributed = pytest.importorskip("distributed")
    m = flexarm.load_model(model_path)
    variations = {"hubs[0].joint.stiffness": [2.0, 6.0]}
    kw = dict(torques=m.make_torques(), t_end=0.5, dt=1e-3, metrics=["peak_tip_deflection", "free_frequencies[0]"],
              progress=False)
    local = flexarm.sweep(m.arm, variations, **kw)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = flexarm.sweep(m.arm, variations, client=client, **kw)
    pd.testing.assert_frame_equal(local, remote)
    assert local["peak_tip_deflection"].nunique() == 2


@pytest.mark.skipif("deluca-siciliano-elastic-joints" not in flexarm.list_presets(),
                    reason="the elastic-joint preset is added on another branch")
def test_cli_simulates_the_elastic_joint_preset():
    preset = "deluca-siciliano-elastic-joints"
    res = cli_run("simulate", preset, "--t-end", "1.0", "--dt", "0.001", "--format", "csv", "-q")
    table = pd.read_csv(io.StringIO(res.stdout)).set_index("signal")
    arm = flexarm.load_model(preset).arm
    assert all(f"torsion[{i}]" in table.index for i in arm.elastic_joints)


@pytest.mark.parametrize("options", [dict(method="dopri5", dt=1e-3), dict(method="generalized_alpha", dt=2e-4),
                                     dict(tolerance=1e-4)])
def test_every_method_reports_the_same_joint_torsion(model_path, options):
    m = flexarm.load_model(model_path)
    ref = flexarm.simulate(m.arm, m.make_torques(), 1.0, 1e-4, method="rk4")
    tr = flexarm.simulate(m.arm, m.make_torques(), 1.0, **options)
    assert tr.elastic_joints == [0]
    scale = np.abs(ref.joint_torsions).max()
    np.testing.assert_allclose(tr.joint_torsions[-1], ref.joint_torsions[-1], atol=2e-3 * scale)

"""Regressor form and parameter identification (docs/theory.md §17, docs/identification.md).

Independent truths: the inverse dynamics and energies of the core (Y π against them), the
textbook base-parameter count of the rigid two-link arm, and synthetic experiments with known
parameters and realistic sensor noise (the fit must recover them within the stated accuracy and
its σ must describe its error).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import flexarm
from flexarm import Arm, Hub, Link, Payload
from flexarm.identification import (IdentifiabilityWarning, Measurements, arm_with_parameters, base_parameters,
                                    identify, multisine, read_csv, simulate_measurements, stacked_regressor,
                                    write_csv, zero_columns)


def random_arm(rng, n, stiff, gravity=True):
    links = [Link(float(rng.uniform(0.3, 0.8)), float(rng.uniform(0.1, 0.5)), float(rng.uniform(0.5, 3.0)),
                  int(rng.integers(0, 4)), float(rng.uniform(0.0, 0.05))) for _ in range(n)]
    hubs = [Hub(float(rng.uniform(0, 1)), float(rng.uniform(0.01, 0.1)), float(rng.uniform(0, 0.05))) for _ in range(n)]
    g = (float(rng.normal()), -9.81) if gravity else (0.0, 0.0)
    return Arm(links, hubs, Payload(float(rng.uniform(0, 0.3)), float(rng.uniform(0, 1e-3))), g,
               geometric_stiffening=stiff)


def kinematic_regressor(arm, q, qd, qdd, points=30):
    """Y from point kinematics alone (Kane's form): column of link i's density scale
    ∫ρ_i J(x)ᵀ(p̈(x) − g) dx by Gauss–Legendre quadrature, masses Jᵀ(p̈ − g) at their points,
    rotary inertias a a·q̈ with a = ∂α/∂q (constant at both geometric levels), K q, D q̇ by hand."""
    names = list(arm.parameter_names())
    col = {n: k for k, n in enumerate(names)}
    N, n = arm.dof, arm.n_links
    Y = np.zeros((N, len(names)))
    g = np.asarray(arm.gravity)
    xg, wg = np.polynomial.legendre.leggauss(points)
    def point_force(i, x):
        J = arm.point_jacobian(q, i, x)
        a = arm.point_motion(q, qd, qdd, i, x)[2]
        return J.T @ (np.asarray(a) - g)
    A = np.array([arm.link_angles(e) for e in np.eye(N)]).T  # (n, N): α = A q
    for i, l in enumerate(arm.links):
        L = l.length
        for x, w in zip(0.5 * L * (xg + 1), 0.5 * L * wg):
            Y[:, col[f"links[{i}].density_scale"]] += w * l.mass_per_length * point_force(i, x)
        if i >= 1:
            Y[:, col[f"hubs[{i}].mass"]] = point_force(i - 1, arm.links[i - 1].length)
        a = A[i]
        Y[:, col[f"hubs[{i}].inertia"]] = a * (a @ qdd)
        Y[i, col[f"hubs[{i}].friction"]] = qd[i]
        k0 = arm.mode_index(i)
        K = np.diag(arm.stiffness_matrix())
        for j in range(l.modes):
            Y[k0 + j, col[f"links[{i}].rigidity_scale"]] = K[k0 + j] * q[k0 + j]
            Y[k0 + j, col[f"links[{i}].modal_damping[{j}]"]] = qd[k0 + j]
    last = n - 1
    Y[:, col["payload.mass"]] = point_force(last, arm.links[last].length)
    ap = A[last].copy()
    k0 = arm.mode_index(last)
    ap[k0:k0 + arm.mode_count(last)] += np.asarray(arm.modes(last).tip_slope)
    Y[:, col["payload.inertia"]] = ap * (ap @ qdd)
    return Y, names


@pytest.mark.parametrize("stiff", [False, True])
@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_regressor_times_parameters_is_inverse_dynamics(n, stiff):
    rng = np.random.default_rng(10 * n + stiff)
    for _ in range(3):
        arm = random_arm(rng, n, stiff)
        N = arm.dof
        for _ in range(3):
            q, qd, qdd = rng.normal(0, 0.5, N), rng.normal(0, 1.0, N), rng.normal(0, 2.0, N)
            q[n:] *= 0.05
            Y, names = arm.regressor(q, qd, qdd)
            assert Y.shape == (N, len(arm.parameters())) and list(names) == list(arm.parameter_names())
            f = arm.inverse_dynamics(q, qd, qdd)
            assert np.max(np.abs(Y @ arm.parameters() - f)) <= 1e-12 * max(1.0, np.max(np.abs(f)))
            # every column against the second method (point kinematics, quadrature along the links)
            Yk, _ = kinematic_regressor(arm, q, qd, qdd)
            assert np.allclose(Y, Yk, rtol=1e-10, atol=1e-12 * max(1.0, np.max(np.abs(Y))))


@pytest.mark.parametrize("stiff", [False, True])
def test_energy_regressor_matches_energy(stiff):
    rng = np.random.default_rng(3)
    for n in (1, 2, 3):
        arm = random_arm(rng, n, stiff)
        q, qd = rng.normal(0, 0.5, arm.dof), rng.normal(0, 1.0, arm.dof)
        q[n:] *= 0.05
        t, u = arm.energy_regressor(q, qd)
        T, U = arm.energy(q, qd)
        pi = arm.parameters()
        assert t @ pi == pytest.approx(T, rel=1e-12, abs=1e-14)
        assert u @ pi == pytest.approx(U, rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_regressor_and_energy_form_at_the_exact_level(n):
    """The third geometric level (docs/theory.md §19): its exact-curvature force and energy scale
    with EI, so Y π is still the whole generalised force and u·π the potential energy."""
    rng = np.random.default_rng(40 + n)
    for _ in range(3):
        arm = random_arm(rng, n, True).with_geometry("exact")
        N = arm.dof
        q, qd, qdd = rng.normal(0, 0.5, N), rng.normal(0, 1.0, N), rng.normal(0, 2.0, N)
        q[n:] *= 0.02
        Y, _ = arm.regressor(q, qd, qdd)
        f = arm.inverse_dynamics(q, qd, qdd)
        assert np.max(np.abs(Y @ arm.parameters() - f)) <= 1e-12 * max(1.0, np.max(np.abs(f)))
        t, u = arm.energy_regressor(q, qd)
        T, U = arm.energy(q, qd)
        assert t @ arm.parameters() == pytest.approx(T, rel=1e-12, abs=1e-14)
        assert u @ arm.parameters() == pytest.approx(U, rel=1e-12, abs=1e-14)


def test_regressor_columns_are_the_parameter_derivatives():
    """Y's column of a payload mass equals the change of the inverse dynamics per kg at a fixed basis
    (the tip bodies of the modes pinned, so that the basis does not move)."""
    arm = flexarm.Arm.from_toml("deluca-siciliano-1991").with_gravity((0.0, -9.81))
    pinned = [Link(l.length, l.mass_per_length, l.flexural_rigidity, l.modes, 0.0, *arm.default_tip_body(i))
              for i, l in enumerate(arm.links)]
    a0 = Arm(pinned, arm.hubs, arm.payload, tuple(arm.gravity))
    a1 = Arm(pinned, arm.hubs, Payload(arm.payload.mass + 0.5, arm.payload.inertia), tuple(arm.gravity))
    rng = np.random.default_rng(1)
    q, qd, qdd = rng.normal(0, 0.4, a0.dof), rng.normal(0, 1, a0.dof), rng.normal(0, 1, a0.dof)
    Y, names = a0.regressor(q, qd, qdd)
    col = Y[:, list(names).index("payload.mass")]
    diff = (a1.inverse_dynamics(q, qd, qdd) - a0.inverse_dynamics(q, qd, qdd)) / 0.5  # exact: f is affine in m_p
    assert np.allclose(col, diff, rtol=1e-9, atol=1e-12)


def test_zero_columns_flag_the_fixed_hub_mass():
    arm = flexarm.Arm.from_toml("deluca-siciliano-1991").with_gravity((0.0, -9.81))
    assert zero_columns(arm) == ["hubs[0].mass"]


@pytest.mark.parametrize("gravity, expected", [((0.0, 0.0), 5), ((0.0, -9.81), 6)])
def test_rigid_two_link_base_parameters_match_textbook_count(gravity, expected):
    """Rigid 2R arm: 3 inertial base parameters (ZZ1, ZZ2, MX2) + 2 frictions; gravity adds MX1."""
    arm = Arm([Link(0.6, 0.5, 1.0, 0), Link(0.4, 0.3, 1.0, 0)],
              [Hub(0.2, 0.01, 0.02), Hub(0.5, 0.02, 0.01)], Payload(0.2, 1e-3), gravity)
    rng = np.random.default_rng(0)
    K = 30
    Q, QD, QDD = rng.normal(0, 1, (K, 2)), rng.normal(0, 1, (K, 2)), rng.normal(0, 1, (K, 2))
    Y = stacked_regressor(arm, Q, QD, QDD)
    base = base_parameters(Y, arm.parameter_names())
    assert base.rank == expected
    # hub 0's mass never moves; rigid links have no bending, so their EI never enters
    assert sorted(base.unidentifiable) == ["hubs[0].mass", "links[0].rigidity_scale", "links[1].rigidity_scale"]
    pi = arm.parameters()
    assert np.allclose(Y[:, base.independent] @ (base.combination @ pi), Y @ pi, rtol=1e-10, atol=1e-12)
    combined = [nm for nm in base.names if "+" in nm or " - " in nm]
    assert combined, "the joint-1 parameters must appear combined"
    assert all(nm.split()[0] in arm.parameter_names() for nm in base.names)


def test_multisine_peaks_and_lines():
    t, tau = multisine(4.0, 500.0, (0.5, 10.0), [0.2, 0.05])
    assert tau.shape == (2001, 2)
    assert np.allclose(np.max(np.abs(tau), axis=0), [0.2, 0.05])
    spec = np.abs(np.fft.rfft(tau[:-1], axis=0))
    f = np.fft.rfftfreq(2000, 1 / 500.0)
    for j in range(2):
        lines = f[spec[:, j] > 1e-6 * spec[:, j].max()]
        assert lines.min() >= 0.5 - 1e-9 and lines.max() <= 10.0 + 1e-9
    lines0 = set(np.round(f[spec[:, 0] > 1e-6 * spec[:, 0].max()], 6))
    lines1 = set(np.round(f[spec[:, 1] > 1e-6 * spec[:, 1].max()], 6))
    assert not lines0 & lines1  # the joints' inputs are uncorrelated
    crest = np.max(np.abs(tau[:, 0])) / np.sqrt(np.mean(tau[:, 0] ** 2))
    assert crest < 2.0  # Schroeder phases (random phases give about 3 to 4)
    with pytest.raises(ValueError, match="band"):
        multisine(4.0, 500.0, (0.5, 300.0), [0.2])


# --- synthetic experiments -------------------------------------------------------------------

TRUE = {"links[0].rigidity_scale": 1.0, "links[1].rigidity_scale": 1.0, "payload.mass": 0.1,
        "hubs[1].inertia": 0.1}


def truth_arm():
    arm = flexarm.Arm.from_toml("deluca-siciliano-1991")
    links = [Link(l.length, l.mass_per_length, l.flexural_rigidity, l.modes, [0.02, 0.01]) for l in arm.links]
    return Arm(links, arm.hubs, arm.payload, tuple(arm.gravity))


def experiment(arm, seed, duration=3.0, rate=400.0, signals=None, amplitude=(0.01, 0.002)):
    t, tau = multisine(duration, rate, (0.3, 12.0), list(amplitude))
    signals = signals or ["theta[0]", "theta[1]", "tip[0]", "tip[1]"]
    clean = simulate_measurements(arm, t, tau, signals, {s: 0.0 for s in signals})
    noise = {s: (1e-4 if s.startswith("theta") else 0.01 * float(np.ptp(clean.signals[s]))) for s in signals}
    return simulate_measurements(arm, t, tau, signals, noise, seed=seed)


FIT = ["links[0].rigidity_scale", "links[1].rigidity_scale", "payload.mass", "hubs[1].inertia",
       "links[0].modal_damping[0]", "links[1].modal_damping[0]"]


def start_values(arm):
    pi = dict(zip(arm.parameter_names(), arm.parameters()))
    return [0.85, 1.15, 0.12, 0.09, 1.5 * pi[FIT[4]], 0.6 * pi[FIT[5]]]


def test_synthetic_experiment_recovers_parameters():
    arm = truth_arm()
    data = experiment(arm, seed=1)
    nominal = flexarm.Arm.from_toml("deluca-siciliano-1991")  # the model before the fit: no damping known
    res = identify(arm, data, FIT, start=start_values(arm))
    for name in FIT[:4]:
        assert res[name] == pytest.approx(TRUE[name], rel=0.01), name
        assert abs(res[name] - TRUE[name]) < 4 * res.sigma(name)
    zeta_true = {"links[0].modal_damping[0]": 0.02, "links[1].modal_damping[0]": 0.02}
    for name, z in zeta_true.items():
        assert res.damping_ratios[name][0] == pytest.approx(z, rel=0.10), name
    assert res.fit["reduced_chi2"] == pytest.approx(1.0, abs=0.1)
    assert res.arm.payload.mass == pytest.approx(res["payload.mass"])
    assert res.arm.links[1].flexural_rigidity == pytest.approx(res[FIT[1]] * nominal.links[1].flexural_rigidity)
    for s in data.signals:  # residuals of the returned arm are the noise
        assert np.std(res.residuals[s]) == pytest.approx(data.noise[s], rel=0.1)
    assert np.allclose(np.diag(res.correlation), 1.0)


def test_seed_study_small():
    """Three seeds: every estimate within 3.5 σ of the truth, and the reported σ of the same order as
    the spread (the 20-seed study with the 1.5× and coverage criteria is bench/identification.py)."""
    arm = truth_arm()
    names = FIT[:4]
    est, sig = [], []
    for seed in (11, 12, 13):
        res = identify(arm, experiment(arm, seed, duration=2.0), names, start=[0.9, 1.1, 0.11, 0.095])
        est.append(res.values)
        sig.append(res.std)
    est, sig = np.array(est), np.array(sig)
    truth = np.array([TRUE[n] for n in names])
    assert np.all(np.abs(est - truth) < 3.5 * sig)
    assert np.all(np.std(est, axis=0) < 4 * sig.mean(axis=0))


def test_linear_method_with_observable_modes():
    """Tip and root-strain sensors observe both modes of each link: the equation-error fit alone (biased
    by the noise in its regressor) gets EI and the payload within 10 %, and as the start of output
    error the fit ends within 1 %."""
    arm = truth_arm()
    sig = ["theta[0]", "theta[1]", "tip[0]", "tip[1]", "strain[0]@0.05:0.001", "strain[1]@0.05:0.001"]
    data = experiment(arm, seed=5, duration=2.0, rate=1000.0, signals=sig, amplitude=[0.3, 0.08])
    names = ["links[0].rigidity_scale", "links[1].rigidity_scale", "payload.mass"]
    lin = identify(arm, data, names, method="linear", start=[0.9, 1.1, 0.12])
    assert lin.method == "linear" and lin.stages[0]["stage"] == "linear"
    assert np.allclose(lin.values, [1.0, 1.0, 0.1], rtol=0.10)
    noise_free = simulate_measurements(arm, data.times, data.torques, sig, {s: 0.0 for s in sig})
    noise_free.noise = dict(data.noise)
    exact = identify(arm, noise_free, names, method="linear", start=[0.9, 1.1, 0.12])
    assert np.allclose(exact.values, [1.0, 1.0, 0.1], rtol=3e-3)  # the method itself: only the low-pass errs
    full = identify(arm, data, names, method="auto", start=[0.9, 1.1, 0.12])
    assert [s["stage"] for s in full.stages][0] == "linear" and full.stages[-1]["stage"] == "output-error"
    assert np.allclose(full.values, [1.0, 1.0, 0.1], rtol=0.01)


def test_arm_with_parameters_recomputes_the_basis():
    arm = truth_arm()
    new = arm_with_parameters(arm, {"links[1].density_scale": 1.5, "payload.mass": 0.3,
                                    "links[0].modal_damping[0]": 0.5})
    assert new.links[1].mass_per_length == pytest.approx(1.5 * arm.links[1].mass_per_length)
    assert new.payload.mass == 0.3
    assert np.allclose(new.parameters()[[0, 1]], 1.0)  # the new arm's own scales
    assert new.links[0].damping_ratio[0] == pytest.approx(0.5 / (2 * new.modes(0).omega[0]))
    assert new.modes(1).tip_mass == pytest.approx(0.3)
    # K scales exactly with the rigidity scale (the shapes do not depend on EI)
    stiffer = arm_with_parameters(arm, {"links[0].rigidity_scale": 1.3})
    assert np.allclose(stiffer.stiffness_matrix()[2:4, 2:4], 1.3 * arm.stiffness_matrix()[2:4, 2:4], rtol=1e-12)


# --- bad input ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def small_data():
    arm = truth_arm()
    return arm, experiment(arm, seed=2, duration=0.5, rate=200.0)


def test_unknown_parameter_names_are_named(small_data):
    arm, data = small_data
    with pytest.raises(ValueError, match=r"'payload\.masss'.*'hubs\[7\]\.inertia'"):
        identify(arm, data, ["payload.masss", "hubs[7].inertia"])


def test_fixed_hub_mass_is_refused(small_data):
    arm, data = small_data
    with pytest.raises(ValueError, match=r"hubs\[0\]\.mass never enter"):
        identify(arm, data, ["hubs[0].mass"])


def test_parameter_the_data_cannot_see(small_data):
    arm, data = small_data
    only_theta0 = Measurements(data.times, data.torques, {"theta[0]": data.signals["theta[0]"]},
                               {"theta[0]": 1e-1})
    with pytest.raises(ValueError, match=r"cannot see hubs\[1\]\.friction"):
        identify(arm, only_theta0, ["hubs[1].friction"])


def test_inseparable_parameters_warn(small_data):
    arm, data = small_data
    # link 1's stiffness and the payload both set link 1's frequency: half a second of data cannot
    # tell them apart
    with pytest.warns(IdentifiabilityWarning, match=r"cannot separate links\[1\]\.rigidity_scale and payload\.mass"):
        res = identify(arm, data, ["links[1].rigidity_scale", "payload.mass"], max_nfev=3)
    assert any("cannot separate" in w for w in res.warnings)


def test_bad_data_is_named(small_data):
    arm, data = small_data
    sig = dict(data.signals)
    sig["tip[1]"] = sig["tip[1]"][:-1]
    with pytest.raises(ValueError, match=r"signal tip\[1\] has 100 samples: expected 101"):
        identify(arm, Measurements(data.times, data.torques, sig, data.noise), ["payload.mass"])
    sig = dict(data.signals)
    sig["theta[1]"] = sig["theta[1]"].copy()
    sig["theta[1]"][7] = np.nan
    with pytest.raises(ValueError, match=r"signal theta\[1\] has a non-finite value .* at sample 7"):
        identify(arm, Measurements(data.times, data.torques, sig, data.noise), ["payload.mass"])
    tau = data.torques.copy()
    tau[3, 1] = np.inf
    with pytest.raises(ValueError, match=r"torques tau\[1\] has a non-finite value"):
        identify(arm, Measurements(data.times, tau, data.signals, data.noise), ["payload.mass"])
    with pytest.raises(ValueError, match=r"torques has shape"):
        identify(arm, Measurements(data.times, data.torques[:-2], data.signals, data.noise), ["payload.mass"])
    noise = dict(data.noise)
    del noise["tip[0]"]
    with pytest.raises(ValueError, match=r"signal tip\[0\] has no noise level"):
        identify(arm, Measurements(data.times, data.torques, data.signals, noise), ["payload.mass"])
    with pytest.raises(ValueError, match="signal 'tipp\\[0\\]' is unknown"):
        identify(arm, Measurements(data.times, data.torques, {"tipp[0]": data.signals["tip[0]"]}, {"tipp[0]": 1.0}),
                 ["payload.mass"])
    with pytest.raises(ValueError, match="method 'linear' needs every coordinate observable"):
        identify(arm, data, ["payload.mass"], method="linear")
    # these used to surface as numpy's or pybind11's own errors, deep inside the fit
    for kwargs, match in (({"max_iterations": 0}, "max_iterations"), ({"substeps": 1.5}, "substeps"),
                          ({"cutoff": "5"}, "cutoff"), ({"cutoff": -1.0}, "cutoff"), ({"max_nfev": 0}, "max_nfev")):
        with pytest.raises(ValueError, match=match):
            identify(arm, data, ["payload.mass"], **kwargs)
    with pytest.raises(TypeError, match="flexarm.Arm"):
        identify(None, data, ["payload.mass"])
    with pytest.raises(ValueError, match="at least 3 samples"):
        simulate_measurements(arm, data.times[:1], data.torques[:1], ["theta[0]"], {"theta[0]": 1e-4})


def test_csv_round_trip_and_cli(tmp_path, small_data):
    from click.testing import CliRunner

    from flexarm.cli import cli

    arm, data = small_data
    path = tmp_path / "data.csv"
    write_csv(path, data)
    back = read_csv(path)
    assert np.allclose(back.times, data.times) and back.noise == pytest.approx(data.noise)
    for s in data.signals:
        assert np.array_equal(back.signals[s], data.signals[s])
    model = tmp_path / "model.toml"
    d = flexarm.load_model("deluca-siciliano-1991").to_dict()
    d.update(arm.to_dict())
    from flexarm.model_file.writer import dumps_toml
    model.write_text(dumps_toml(d))
    out = tmp_path / "fitted.toml"
    r = CliRunner().invoke(cli, ["identify", str(model), str(path), "--params", "payload.mass", "--out", str(out),
                                 "--quiet"])
    assert r.exit_code == 0, r.output
    fitted = flexarm.Arm.from_toml(out)
    assert fitted.payload.mass == pytest.approx(0.1, rel=0.05)
    assert (tmp_path / "fitted-report.md").read_text().count("payload.mass") >= 1
    assert (tmp_path / "fitted-signals.png").stat().st_size > 1000
    r = CliRunner().invoke(cli, ["identify", str(model), str(path), "--params", "payload.mas", "--out", str(out)])
    assert r.exit_code == 2 and "unknown parameter name" in r.output

"""The single home of the simulation settings (flexarm.SimulationOptions).

- no Python entry point carries a literal default for a setting (inspected signatures);
- every entry point called without a setting records the settings object's default;
- the method names and aliases are one list, shared by the library and the CLI;
- a CLI run's saved [simulation] table reproduces the run (rho_inf included).
"""
from __future__ import annotations

import inspect

import numpy as np
import pytest
from click.testing import CliRunner

import flexarm as fa
from flexarm import batch, cli, settings, simulation, tracking
from flexarm.sweep.driver import sweep as sweep_driver

FIELDS = set(fa.SimulationOptions.fields())
PRESET = "deluca-siciliano-1991"


def entry_points():
    return [simulation.simulate, batch.simulate_batch, tracking.track, sweep_driver, cli.run_simulation,
            fa.simulate, fa.simulate_batch, fa.track]


@pytest.mark.parametrize("func", entry_points(), ids=lambda f: f"{f.__module__}.{f.__name__}")
def test_no_literal_default_for_a_setting(func):
    for name, p in inspect.signature(func).parameters.items():
        if name in FIELDS - {"t_end", "dt"} and p.default is not inspect.Parameter.empty:
            assert p.default is settings.DEFAULT or p.default is None, (func.__name__, name, p.default)


def test_the_settings_object_defines_defaults_and_checks():
    o = fa.SimulationOptions()
    assert o.method == "rk4" and o.record_every == 1 and 0 <= o.rho_inf <= 1 and o.check_stability
    assert settings.default("rho_inf") == o.rho_inf
    o.rho_inf = 1.5
    with pytest.raises(ValueError, match="rho_inf"):
        o.check()
    o = fa.SimulationOptions()
    o.method = "genalpha"
    assert o.method == "generalized_alpha"
    with pytest.raises(ValueError, match="method"):
        o.method = "no-such-method"
    assert set(o.to_dict()) == FIELDS


def test_method_names_are_one_list():
    names = fa.method_names()
    assert set(names.values()) == {"rk4", "semi_implicit_euler", "dopri5", "generalized_alpha", "exponential_rosenbrock",
                                   "rk8"}
    assert names["exprb32"] == "exponential_rosenbrock"
    assert names["symplectic_euler"] == "semi_implicit_euler" and names["rk45"] == "dopri5"
    assert cli.METHOD_NAMES == list(names)
    # Every name is accepted by the low-level check.
    for name in names:
        o = fa.SimulationOptions()
        o.method = name
        assert o.method == names[name]


@pytest.fixture(scope="module")
def model():
    return fa.load_model(PRESET)


def test_entry_points_record_the_default_when_a_setting_is_left_out(model):
    d = fa.SimulationOptions()
    arm, torques = model.arm, model.make_torques()
    tr = fa.simulate(arm, torques, 0.02, 0.002, method="generalized_alpha")
    assert tr.metadata["rho_inf"] == d.rho_inf
    tr = fa.simulate(arm, torques, 0.02, 1e-4)
    assert (tr.metadata["method"], tr.metadata["record_every"], tr.metadata["rtol"], tr.metadata["atol"]) == (
        d.method, d.record_every, d.rtol, d.atol)
    (tb,) = fa.simulate_batch([arm], [torques], 0.02, 0.002, method="generalized_alpha")
    assert tb.metadata["rho_inf"] == d.rho_inf and tb.metadata["record_every"] == d.record_every
    jt = fa.JointTrajectory.rest_to_rest([0.0, 0.0], [0.3, -0.2], 0.05)
    res = fa.track(arm, jt, 0.002, method="generalized_alpha")
    assert res.metadata["rho_inf"] == d.rho_inf and res.record_every == d.record_every


def test_a_cli_run_saved_simulation_table_reproduces_the_run(tmp_path, model):
    out = tmp_path / "run.npz"
    args = ["-q", "simulate", PRESET, "--t-end", "0.05", "--dt", "0.002", "--method", "genalpha", "--rho-inf", "0.55",
            "--out", str(out)]
    result = CliRunner().invoke(cli.cli, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    traj = fa.Trajectory.load(out)
    saved = tmp_path / "saved.toml"
    saved.write_text(str(traj.metadata["model_toml"]))
    again = fa.load_model(saved)
    assert again.simulation["rho_inf"] == 0.55 and again.simulation["method"] in ("genalpha", "generalized_alpha")
    # Running the saved model with nothing on the command line reproduces the run.
    out2 = tmp_path / "again.npz"
    result = CliRunner().invoke(cli.cli, ["-q", "simulate", str(saved), "--out", str(out2)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    traj2 = fa.Trajectory.load(out2)
    assert traj2.metadata["rho_inf"] == 0.55 and traj2.metadata["dt"] == traj.metadata["dt"]
    np.testing.assert_array_equal(traj2.q, traj.q)

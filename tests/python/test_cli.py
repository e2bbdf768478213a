"""Every flexarm command on small problems: exit status, files written, and
the numbers in the tables equal to the Python API."""

from __future__ import annotations

import io
import re
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import flexarm
from flexarm import analysis as an
from flexarm.cli import cli

PRESET = "deluca-siciliano-1991"
SHORT = ["--t-end", "1.5", "--dt", "0.002"]


def run(*args, ok=True):
    result = CliRunner().invoke(cli, list(args), catch_exceptions=False)
    if ok:
        assert result.exit_code == 0, result.output
    return result


def csv_table(text: str) -> pd.DataFrame:
    return pd.read_csv(io.StringIO(text))


def test_presets_lists_every_preset():
    table = csv_table(run("presets", "--format", "csv").stdout)
    assert list(table["name"]) == flexarm.list_presets()
    assert set(table["links"]) == {2, 3}


def test_modes_matches_link_modes(tmp_path):
    res = run("modes", PRESET, "--format", "csv", "--plot", str(tmp_path / "modes.png"))
    table = csv_table(res.stdout)
    arm = flexarm.load_model(PRESET).arm
    np.testing.assert_allclose(table[table.link == 0]["f [Hz]"], arm.modes(0).frequency_hz, rtol=1e-5)
    np.testing.assert_allclose(table["λ = βl"], np.concatenate([arm.modes(i).lam for i in range(2)]), rtol=1e-5)
    assert (tmp_path / "modes.png").stat().st_size > 1000


@pytest.mark.parametrize("joints", ["locked", "free"])
def test_frequencies_match_api(joints):
    table = csv_table(run("frequencies", PRESET, "--joints", joints, "--format", "csv").stdout)
    arm = flexarm.load_model(PRESET).arm
    np.testing.assert_allclose(table[f"{joints} [Hz]"], arm.natural_frequencies(None, joints), rtol=1e-5)


def test_frequencies_at_a_configuration():
    arm = flexarm.load_model(PRESET).arm
    q = np.zeros(arm.dof)
    q[1] = 1.0
    res = run("frequencies", PRESET, "--q", ",".join(map(str, q)), "--format", "csv")
    np.testing.assert_allclose(csv_table(res.stdout)["locked [Hz]"], arm.natural_frequencies(q, "locked"), rtol=1e-5)


def test_text_and_markdown_tables():
    text = run("frequencies", PRESET).stdout
    assert text.startswith("# deluca-siciliano-1991: natural frequencies") and "locked [Hz]" in text
    md = run("frequencies", PRESET, "--format", "markdown").stdout
    assert md.splitlines()[1].startswith("|---:")


def test_simulate_writes_npz_csv_and_figures(tmp_path):
    npz, csv, fig, figs = tmp_path / "run.npz", tmp_path / "run.csv", tmp_path / "fig.png", tmp_path / "figs"
    res = run("-q", "simulate", PRESET, *SHORT, "--out", str(npz), "--plot", str(fig), "--format", "csv")
    run("-q", "simulate", PRESET, *SHORT, "--out", str(csv), "--figures", str(figs))
    assert fig.stat().st_size > 1000
    assert sorted(p.name for p in figs.iterdir()) == sorted(
        f"{n}.png" for n in ["hub_angles", "tip_deflections", "end_effector", "torques", "energy", "psd",
                             "snapshots", "mode_shapes"])
    model = flexarm.load_model(PRESET)
    ref = flexarm.simulate(model.arm, model.make_torques(), t_end=1.5, dt=0.002, method="rk4")
    saved = flexarm.Trajectory.load(npz)
    np.testing.assert_array_equal(saved.q, ref.q)
    np.testing.assert_array_equal(flexarm.Trajectory.load(csv).q, ref.q)
    # the summary table is the API's summary of the same run
    table = csv_table(res.stdout).set_index("signal")
    api = an.summary_statistics(ref, model.arm).set_index("signal")
    np.testing.assert_allclose(table[["min", "max", "mean", "final"]].to_numpy(),
                               api[["min", "max", "mean", "final"]].to_numpy(), rtol=1e-5, atol=1e-12)


def test_simulate_torque_option_overrides_the_model(tmp_path):
    res = run("-q", "simulate", PRESET, *SHORT, "--format", "csv",
              "--torque", "step:amplitude=0.05", "--torque", "constant:value=0")
    table = csv_table(res.stdout).set_index("signal")
    assert table.loc["tau[0]", "max"] == pytest.approx(0.05)
    assert table.loc["tau[1]", "max"] == 0.0


def test_simulate_animation(tmp_path):
    run("-q", "simulate", PRESET, "--t-end", "0.5", "--dt", "0.005", "--animate", str(tmp_path / "a.gif"))
    assert (tmp_path / "a.gif").read_bytes()[:3] == b"GIF"


def test_convergence_and_payload_sweep(tmp_path):
    arm = flexarm.load_model(PRESET).arm
    res = run("-q", "convergence", PRESET, "--max-modes", "3", "--format", "csv", "--plot", str(tmp_path / "c.png"))
    table = csv_table(res.stdout)
    np.testing.assert_allclose(table.iloc[:, 1:].to_numpy(dtype=float),
                               an.mode_convergence(arm, range(1, 4)).iloc[:, 1:].to_numpy(dtype=float), rtol=1e-5)
    assert (tmp_path / "c.png").exists()
    res = run("-q", "payload-sweep", PRESET, "--masses", "0,0.5", "--format", "csv", "--plot", str(tmp_path / "p.svg"))
    np.testing.assert_allclose(csv_table(res.stdout)["f1 [Hz]"], an.payload_sweep(arm, [0, 0.5])["f1 [Hz]"], rtol=1e-5)
    assert (tmp_path / "p.svg").exists()


def test_linearize(tmp_path):
    out = tmp_path / "ss.npz"
    run("-q", "linearize", PRESET, "--out", str(out))
    arm = flexarm.load_model(PRESET).arm
    with np.load(out) as f:
        np.testing.assert_array_equal(f["A"], arm.linearize()[0])
        assert f["C"].shape == (4, 2 * arm.dof)


def test_report_is_self_contained(tmp_path):
    out = tmp_path / "report.html"
    run("-q", "report", PRESET, "-o", str(out), *SHORT, "--no-convergence")
    html = out.read_text()
    assert html.startswith("<!DOCTYPE html>")
    assert html.count("data:image/png;base64,") >= 5
    assert "src=\"http" not in html and "<link" not in html and "<script" not in html
    # nothing that points at this machine (a file:// link to its theory.md broke when shared)
    assert "file:" not in html and "href=" not in html and str(Path.home()) + "/" not in html
    assert "docs/theory.md §" in html
    arm = flexarm.load_model(PRESET).arm
    for f in arm.natural_frequencies(None, "free"):
        assert f"{f:.6g}" in html
    for heading in ["Link modes", "Natural frequencies of the arm", "Response", "Spectrum of", "Summary statistics"]:
        assert heading in html


def test_study_runs_flexarm_study(tmp_path):
    pytest.importorskip("flexarm.study")
    out = tmp_path / "study"
    res = run("-q", "study", PRESET, "--planes", "horizontal", "--payloads", "0.1",
              "--cases", "rigid-rigid,flexible-flexible", "--steps", "40", "--duration", "0.8",
              "--out", str(out), "--no-plots", "--format", "csv")
    table = csv_table(res.stdout)
    assert list(table["case"]) == ["rigid-rigid", "flexible-flexible"]
    assert any(out.iterdir())
    bad = CliRunner().invoke(cli, ["study", PRESET, "--no-such-keyword", "1"])
    assert bad.exit_code == 2 and "flexarm.study" in bad.stderr


@pytest.mark.parametrize("args,needle", [
    (["modes", "no-such-model"], "no such file or preset"),
    (["modes"], "Missing argument 'MODEL'"),
    (["frequencies", PRESET, "--joints", "sideways"], "Invalid value for '--joints'"),
    (["frequencies", PRESET, "--q", "1,2"], "expected arm.dof = 6"),
    (["simulate", PRESET, "--torque", "step:amplitude=1"], "one --torque per joint"),
    (["simulate", PRESET, "--torque", "kick:amplitude=1", "--torque", "step:amplitude=1"], "torques[0].type"),
    (["simulate", PRESET, "--t-end", "-1"], "--t-end = -1 is invalid"),
    (["simulate", PRESET, "--t-end", "1", "--output-dt", "-1"], "--output-dt = -1.0 is invalid"),
    (["simulate", PRESET, "--tolerance", "0"], "--tolerance = 0.0 is invalid"),
    (["simulate", PRESET, "--rho-inf", "0.5", "--dt", "1e-3"], "--rho-inf = 0.5 has no effect with"),
    (["simulate", PRESET, "--rho-inf", "0.5", "--method", "rk4", "--dt", "1e-3"], "with --method rk4"),
    (["simulate", PRESET, *SHORT, "--out", "run.txt"], ".npz or .csv"),
    (["report", PRESET, "-o", "report.pdf"], ".html"),
])
def test_bad_input_exits_2_with_one_line(args, needle):
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("flexarm"), lines


def test_malformed_model_file_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(flexarm.preset_path(PRESET).read_text().replace("flexural_rigidity = 1.0", "flexural_rigidity = 0", 1))
    result = CliRunner().invoke(cli, ["modes", str(bad)])
    assert result.exit_code == 2
    assert result.stderr.strip() == (f"flexarm modes: error: {bad}: links[0].flexural_rigidity: got 0.0; "
                                     "expected a positive number [N m²]")


def test_python_dash_m_and_quiet(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(Path(flexarm.__file__).parent.parent), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-m", "flexarm", "frequencies", PRESET, "--quiet", "--format", "csv"],
                         capture_output=True, text=True, env=env, check=False)
    assert out.returncode == 0 and out.stderr == ""
    assert out.stdout.splitlines()[0] == "mode,locked [Hz],free [Hz]"
    bad = subprocess.run([sys.executable, "-m", "flexarm", "modes", "nope"], capture_output=True, text=True, env=env)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_simulate_with_generalized_alpha_and_rho_inf(tmp_path):
    out = tmp_path / "run.npz"
    run("-q", "simulate", PRESET, *SHORT, "--method", "generalized_alpha", "--rho-inf", "0.5", "--out", str(out))
    traj = flexarm.Trajectory.load(out)
    assert traj.method == "generalized_alpha" and traj.metadata["rho_inf"] == 0.5
    model = flexarm.load_model(PRESET)
    ref = flexarm.simulate(model.arm, model.make_torques(), 1.5, 0.002, method="genalpha", rho_inf=0.5)
    np.testing.assert_allclose(traj.q, ref.q, rtol=0, atol=1e-12)
    res = run("-q", "simulate", PRESET, *SHORT, "--method", "genalpha", "--rho-inf", "2", ok=False)
    assert res.exit_code == 2 and "--rho-inf = 2" in res.output


def test_a_model_file_setting_is_named_as_its_table_entry(tmp_path):
    model = tmp_path / "m.toml"
    text = flexarm.preset_path(PRESET).read_text()
    assert "[simulation]" in text
    # a step the file's own checks accept (positive) but the arm cannot take: simulate refuses it
    model.write_text(re.sub(r"^tolerance = .*$", "dt = 0.5", text, count=1, flags=re.M))
    result = CliRunner().invoke(cli, ["simulate", str(model)])
    assert result.exit_code == 2, result.output
    assert "error: [simulation] dt = 0.5 is invalid: expected dt <= " in result.stderr, result.stderr
    result = CliRunner().invoke(cli, ["simulate", str(model), "--dt", "0.25"])
    assert "error: --dt = 0.25 is invalid" in result.stderr, result.stderr


def test_flexarm_without_a_command_prints_the_help_laid_out():
    result = CliRunner().invoke(cli, [])
    assert result.exit_code == 2
    lines = result.stderr.splitlines()
    assert lines[0].startswith("Usage: flexarm") and len(lines) > 10, result.stderr
    assert any(line.strip().startswith("simulate") for line in lines)


# --- found by trying the command line the way users do -----------------------------------------

def test_an_upper_case_npz_name_is_the_file_written(tmp_path):
    # np.savez appends ".npz" to a name that does not end in it exactly: "run.NPZ" became run.NPZ.npz
    out = tmp_path / "run.NPZ"
    run("-q", "simulate", PRESET, *SHORT, "--out", str(out))
    assert out.is_file() and not (tmp_path / "run.NPZ.npz").exists()
    assert len(flexarm.Trajectory.load(out).t) > 10
    ss = tmp_path / "ss.NPZ"
    run("-q", "linearize", PRESET, "--out", str(ss))
    assert set(np.load(ss).files) >= {"A", "B", "C", "D"}


def test_identify_names_a_trajectory_csv_as_not_measurements(tmp_path):
    traj = tmp_path / "run.csv"
    run("-q", "simulate", PRESET, *SHORT, "--out", str(traj))
    bad = run("identify", PRESET, str(traj), "--params", "payload.mass", "--out", str(tmp_path / "f.toml"), ok=False)
    assert bad.exit_code == 2 and "is a trajectory" in bad.stderr and "write_csv" in bad.stderr
    assert not (tmp_path / "f.toml").exists()


def _rigid_model(tmp_path):
    doc = flexarm.load_model(PRESET).to_dict()
    for link in doc["links"]:
        link["modes"] = 0
    path = tmp_path / "rigid.toml"
    from flexarm.model_file.writer import dumps_toml
    path.write_text(dumps_toml(doc))
    return path


def test_shape_of_an_all_rigid_arm_is_refused_by_name(tmp_path):
    bad = run("shape", str(_rigid_model(tmp_path)), "--move", "0.3,0.2", "--kp", "1", "--kd", "0.5", ok=False)
    assert bad.exit_code == 2 and "all rigid" in bad.stderr and "Traceback" not in bad.output


def test_study_takes_the_model_geometry_and_extra_modes():
    common = ["-q", "study", PRESET, "--planes", "horizontal", "--payloads", "0.1", "--cases", "flexible-flexible",
              "--duration", "0.8", "--steps", "40", "--format", "csv"]
    peak = [c for c in csv_table(run(*common).stdout).columns if c.startswith("peak")][0]
    stiffened = csv_table(run(*common).stdout)[peak].iloc[0]
    linear = csv_table(run("--geometry", "linear", *common).stdout)[peak].iloc[0]
    one_mode = csv_table(run(*common, "--modes", "1").stdout)[peak].iloc[0]
    # --geometry was ignored (the stiffened numbers under a "linear model" heading), --modes overwritten
    assert linear != stiffened and one_mode != stiffened
    api = flexarm.study(list(flexarm.load_model(PRESET).arm.links), payloads=[0.1], planes=["horizontal"],
                        cases=["flexible-flexible"], duration=0.8, steps=40, geometry="linear",
                        hubs=list(flexarm.load_model(PRESET).arm.hubs), modes=2, plots=False)
    assert np.isclose(api.summary[peak].iloc[0], linear, rtol=1e-5)


def test_study_of_elastic_joints_says_why_not():
    bad = run("study", "deluca-siciliano-elastic-joints", "--planes", "horizontal", "--payloads", "0.1",
              "--cases", "flexible-flexible", "--time-scaling", '"nonic"', ok=False)
    assert bad.exit_code == 2 and "elastic joints" in bad.stderr and "C⁴" in bad.stderr


@pytest.mark.parametrize("edit, needle", [
    (lambda b: b.replace("flexural_rigidity = 1.0".encode(), "flexural_rigidity = 1.0 # \xa7".encode("latin-1"), 1),
     "not UTF-8 text"),
    (lambda b: b.replace(b"[simulation]", b"[simulation]\nrecord_every = -3", 1), "got -3; expected a whole number >= 1"),
    (lambda b: b.replace(b"[simulation]", b"[simulation]\nrecord_every = 0", 1), "whole number >= 1"),
    (lambda b: b"geometry = 'curved'\n" + b, "geometry"),
    # values so extreme that the mode shapes fail: the link is named (no key before)
    (lambda b: b.replace(b"length = 0.5", b"length = 1e-300", 1), "links[0] (its mode shapes"),
    (lambda b: b.replace(b"mass_per_length = 0.2", b"mass_per_length = 1e-300", 1), "links[0]: frequency_roots"),
])
def test_model_file_messages_name_the_file_once(tmp_path, edit, needle):
    raw = flexarm.preset_path(PRESET).read_bytes()
    bad = tmp_path / "bad.toml"
    bad.write_bytes(edit(raw))
    assert bad.read_bytes() != raw
    result = run("modes", str(bad), ok=False)
    assert result.exit_code == 2 and needle in result.stderr, result.stderr
    assert result.stderr.count("bad.toml") == 1, result.stderr


def test_a_model_file_with_a_byte_order_mark_reads():
    raw = flexarm.preset_path(PRESET).read_bytes()
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "bom.toml"
        path.write_bytes(b"\xef\xbb\xbf" + raw)
        assert flexarm.load_model(path).arm.dof == flexarm.load_model(PRESET).arm.dof


def test_a_run_too_short_for_a_spectrum_gets_its_other_figures_and_report(tmp_path):
    # three samples: the PSD needs eight, and write_figures and the report failed as a whole
    short = ["--t-end", "0.004", "--dt", "0.002"]
    run("-q", "simulate", PRESET, *short, "--figures", str(tmp_path / "figs"))
    written = sorted(p.stem for p in (tmp_path / "figs").iterdir())
    assert "psd" not in written and {"hub_angles", "tip_deflections", "snapshots"} <= set(written)
    run("-q", "report", PRESET, *short, "--no-convergence", "-o", str(tmp_path / "r.html"))
    html = (tmp_path / "r.html").read_text()
    assert "a spectrum needs at least 8" in html and "Summary statistics" in html


def test_a_warning_is_one_line_once(tmp_path):
    # the moves of `shape` are designed about the end configuration; under gravity it is not at
    # rest and the control layer warns (twice, from two places): Python printed both with their
    # source lines
    model = tmp_path / "vertical.toml"
    text = flexarm.preset_path(PRESET).read_text()
    assert "gravity = [0.0, 0.0]" in text
    model.write_text(text.replace("gravity = [0.0, 0.0]", "gravity = [0.0, -9.81]", 1))
    result = CliRunner().invoke(cli, ["-q", "shape", str(model), "--move", "0.5,-0.3", "--kp", "2,0.5",
                                      "--kd", "0.8,0.1", "--out", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    lines = result.stderr.strip().splitlines()
    assert lines == [line for line in lines if line.startswith("flexarm: warning: ")], lines
    assert len(lines) == 1 and "not at rest" in lines[0], lines


def test_report_takes_the_output_spacing_of_the_tolerance_mode(tmp_path):
    # `report` took --tolerance but not --output-dt (only a model file's output_dt reached it)
    out = tmp_path / "spaced.html"
    run("-q", "report", PRESET, "-o", str(out), "--t-end", "0.2", "--tolerance", "1e-3", "--output-dt", "0.002",
        "--no-convergence")
    html = out.read_text()
    assert html.startswith("<!DOCTYPE html>")
    assert "output_dt = 0.002" in html

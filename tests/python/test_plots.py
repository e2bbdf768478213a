"""Plots run headless (Agg), return Figures with the expected artists, and save PNG/SVG/PDF."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure

import flexarm
from flexarm import analysis as an
from flexarm import plots


@pytest.fixture(scope="module")
def arm():
    return flexarm.load_model("deluca-siciliano-1991").arm


@pytest.fixture(scope="module")
def run(arm):
    return flexarm.simulate(arm, flexarm.load_model("deluca-siciliano-1991").make_torques(), t_end=2.5, dt=2e-3)


def labels(ax):
    return [line.get_label() for line in ax.get_lines()]


def test_hub_angles(run, tmp_path):
    fig = plots.plot_hub_angles(run, tmp_path / "h.png")
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    assert labels(fig.axes[0]) == ["θ0", "θ1"]
    assert "[deg]" in fig.axes[0].get_ylabel() and "[deg/s]" in fig.axes[1].get_ylabel()
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), np.degrees(run.q[:, 0]))
    assert (tmp_path / "h.png").stat().st_size > 1000


def test_tip_deflections_in_mm(run, arm):
    fig = plots.plot_tip_deflections(run, arm)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "tip deflection [mm]"
    np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), 1e3 * run.tip_deflections[:, 1])


def test_end_effector_path_torques_energy(run, arm, tmp_path):
    fig = plots.plot_end_effector_path(run, arm, tmp_path / "ee.svg")
    line = fig.axes[0].get_lines()[0]
    np.testing.assert_allclose(np.column_stack([line.get_xdata(), line.get_ydata()]), run.end_effector)
    assert (tmp_path / "ee.svg").read_text().lstrip().startswith("<?xml")
    fig = plots.plot_torques(run, tmp_path / "tau.pdf")
    assert labels(fig.axes[0]) == ["τ0", "τ1"] and fig.axes[0].get_ylabel() == "joint torque [N m]"
    assert (tmp_path / "tau.pdf").read_bytes()[:4] == b"%PDF"
    fig = plots.plot_energy(run, arm)
    assert labels(fig.axes[0]) == ["kinetic T", "potential U", "total T + U"]
    np.testing.assert_allclose(fig.axes[0].get_lines()[2].get_ydata(), run.energy.sum(axis=1))


def test_response_has_four_panels(run, arm):
    fig = plots.plot_response(run, arm)
    assert [a.get_title() for a in fig.axes] == ["Hub angles", "Tip deflections", "Torques", "End-effector path"]


def test_psd_marks_predicted_frequencies(run, arm):
    res = an.resonance_table(run, arm, "tip[0]")
    pred = {"joints locked": res["table"]["locked [Hz]"], "joints free": res["table"]["free [Hz]"]}
    fig = plots.plot_psd(res["f"], res["psd"], pred, res["peaks"], unit="m")
    ax = fig.axes[0]
    assert ax.get_yscale() == "log" and ax.get_xlabel() == "frequency [Hz]"
    vlines = [l for l in ax.get_lines() if len(l.get_xdata()) == 2 and l.get_xdata()[0] == l.get_xdata()[1]]
    assert sorted(l.get_xdata()[0] for l in vlines) == pytest.approx(
        sorted(np.concatenate([res["table"]["locked [Hz]"], res["table"]["free [Hz]"]])))
    peaks = [l for l in ax.get_lines() if l.get_label() == "peaks"]
    assert len(peaks) == 1 and len(peaks[0].get_xdata()) == len(res["peaks"])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["signal", "joints locked", "joints free", "peaks"]


def test_mode_shapes(arm):
    fig = plots.plot_mode_shapes(arm)
    assert len(fig.axes) == arm.n_links
    for i, ax in enumerate(fig.axes):
        lines = [l for l in ax.get_lines() if l.get_label().startswith("mode")]
        assert len(lines) == arm.mode_count(i)
        x = lines[0].get_xdata()
        np.testing.assert_allclose(lines[0].get_ydata(), arm.modes(i).shape(x)[0])


def test_snapshots_and_animation(run, arm, tmp_path):
    fig = plots.plot_snapshots(run, arm, times=[0.0, 1.0, 2.0])
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["t = 0 s", "t = 1 s", "t = 2 s"]
    # each snapshot draws every link as a curve from link_shape
    last = [l for l in ax.get_lines() if len(l.get_xdata()) == 40]
    assert len(last) == 3 * arm.n_links
    fig = plots.animate(run, arm, tmp_path / "a.gif", fps=2, dpi=40)
    assert (tmp_path / "a.gif").read_bytes()[:3] == b"GIF"
    with pytest.raises(ValueError, match=".gif or .mp4"):
        plots.animate(run, arm, tmp_path / "a.avi")


def test_rigid_vs_flexible(run, arm):
    d = arm.to_dict()
    for link in d["links"]:
        link["modes"] = 0
    rigid_arm = flexarm.Arm.from_dict(d)
    rigid = flexarm.simulate(rigid_arm, flexarm.load_model("deluca-siciliano-1991").make_torques(), t_end=2.5, dt=2e-3)
    fig = plots.plot_rigid_vs_flexible(rigid, run, rigid_arm, arm)
    assert len(fig.axes) == 2
    assert labels(fig.axes[1]) == ["rigid", "flexible"]
    assert "θ0 rigid" in labels(fig.axes[0])


def test_study_plots(arm):
    fig = plots.plot_mode_convergence(an.mode_convergence(arm, range(1, 4)))
    assert fig.axes[0].get_xlabel() == "modes per link" and len(fig.axes[0].get_lines()) == 4
    fig = plots.plot_payload_sweep(an.payload_sweep(arm, [0, 0.5, 1]))
    assert fig.axes[0].get_ylabel() == "natural frequency [Hz]"


def test_save_figure_rejects_unknown_suffix(arm, tmp_path):
    with pytest.raises(ValueError, match=".png, .svg, .pdf"):
        plots.plot_mode_shapes(arm, tmp_path / "m.jpg")

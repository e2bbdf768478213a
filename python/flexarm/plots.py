"""Figures of arms and trajectories (matplotlib).

Every function returns its :class:`matplotlib.figure.Figure`; pass ``path=``
(``.png``, ``.svg`` or ``.pdf``) to save it as well. Trajectories are anything
:func:`flexarm.analysis.as_trajectory` accepts (a :class:`flexarm.Trajectory`,
a dict or an ``.npz`` archive with t, q, qd, tau). Axes carry units; angles
are plotted in degrees, deflections in millimetres.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from . import analysis as _an

__all__ = [
    "save_figure",
    "plot_hub_angles",
    "plot_tip_deflections",
    "plot_end_effector_path",
    "plot_torques",
    "plot_energy",
    "plot_response",
    "plot_psd",
    "plot_mode_shapes",
    "plot_snapshots",
    "animate",
    "arm_animation",
    "animation_html",
    "plot_rigid_vs_flexible",
    "plot_mode_convergence",
    "plot_payload_sweep",
    "plot_sensitivity",
]

FIGURE_FORMATS = (".png", ".svg", ".pdf")
_STYLE = {"font.size": 10, "axes.grid": True, "grid.alpha": 0.3, "axes.spines.top": False,
          "axes.spines.right": False, "legend.frameon": False, "lines.linewidth": 1.4}


def _figure(rows: int = 1, cols: int = 1, size=(7.0, 4.0), **kw) -> tuple[Figure, Any]:
    # Figure() directly, not pyplot: no global state, works with any backend.
    import matplotlib

    with matplotlib.rc_context(_STYLE):
        fig = Figure(figsize=size, layout="constrained")
        axes = fig.subplots(rows, cols, squeeze=False, **kw)
        for ax in axes.flat:
            ax.grid(True, alpha=0.3)
            ax.spines["top"].set_visible(False)
            ax.spines["right"].set_visible(False)
    return fig, axes


def save_figure(fig: Figure, path: str | Path, dpi: int = 150) -> Path:
    """Save a figure; the format comes from the suffix (.png, .svg, .pdf)."""
    path = Path(path)
    if path.suffix.lower() not in FIGURE_FORMATS:
        raise ValueError(f"path = {str(path)!r}: expected a file name ending in {', '.join(FIGURE_FORMATS)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def _done(fig: Figure, path) -> Figure:
    if path is not None:
        save_figure(fig, path)
    return fig


def _legend(ax, **kw):
    if ax.get_legend_handles_labels()[0]:
        kw.setdefault("fontsize", 9)
        ax.legend(frameon=False, **kw)


# ---------------------------------------------------------------------------
# Time histories
# ---------------------------------------------------------------------------


def plot_hub_angles(traj, path=None, title: str | None = None) -> Figure:
    """Hub angles θ_i [deg] and velocities θ̇_i [deg/s] against time."""
    tr = _an.as_trajectory(traj)
    n = tr.tau.shape[1] if tr.tau is not None else _n_from(traj, tr)
    top = [(np.degrees(tr.q[:, i]), f"θ{i}") for i in range(n)]
    bottom = [(np.degrees(tr.qd[:, i]), f"θ̇{i}") for i in range(n)]
    return _two_panels(tr.t, top, bottom, ("hub angle [deg]", "hub velocity [deg/s]"),
                       title or "Hub angles and velocities", path, size=(7, 5))


def _two_panels(t, top, bottom, ylabels, title, path, size) -> Figure:
    """Two stacked time histories: `top` and `bottom` are lists of (values, label)."""
    fig, ax = _figure(2, 1, size=size, sharex=True)
    for row, curves in enumerate((top, bottom)):
        for values, label in curves:
            ax[row, 0].plot(t, values, label=label)
        ax[row, 0].set_ylabel(ylabels[row])
        _legend(ax[row, 0])
    ax[1, 0].set_xlabel("time [s]")
    fig.suptitle(title)
    return _done(fig, path)


def _n_from(traj, tr) -> int:
    arm = getattr(traj, "arm", None)
    if arm is not None:
        return arm.n_links
    raise ValueError("trajectory: without torques (tau) the number of joints is unknown; pass a trajectory with tau")


def plot_tip_deflections(traj, arm, path=None, title: str | None = None) -> Figure:
    """Tip deflection w_i(l_i) of every link [mm] against time."""
    tr = _an.as_trajectory(traj)
    w = _an.tip_deflections(arm, tr)
    fig, ax = _figure()
    for i in range(w.shape[1]):
        ax[0, 0].plot(tr.t, 1e3 * w[:, i], label=f"link {i}")
    ax[0, 0].set_xlabel("time [s]")
    ax[0, 0].set_ylabel("tip deflection [mm]")
    _legend(ax[0, 0])
    fig.suptitle(title or "Tip deflections")
    return _done(fig, path)


def plot_end_effector_path(traj, arm, path=None, title: str | None = None, show_arm: bool = True) -> Figure:
    """End-effector path in the plane [m], with the arm at start and end."""
    tr = _an.as_trajectory(traj)
    p = _an.end_effector_path(arm, tr)
    fig, ax = _figure(size=(5.5, 5))
    a = ax[0, 0]
    a.plot(p[:, 0], p[:, 1], color="C0", label="end effector")
    a.plot(*p[0], "o", color="C2", label="start")
    a.plot(*p[-1], "s", color="C3", label="end")
    if show_arm:
        for k, style in ((0, dict(color="0.6", lw=1.0)), (-1, dict(color="0.2", lw=1.6))):
            _draw_arm(a, arm, tr.q[k], **style)
    a.set_aspect("equal", adjustable="datalim")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    _legend(a, loc="best")
    fig.suptitle(title or "End-effector path")
    return _done(fig, path)


def plot_torques(traj, path=None, title: str | None = None) -> Figure:
    """Joint torques τ_i [N m] against time."""
    tr = _an.as_trajectory(traj)
    if tr.tau is None:
        raise ValueError("trajectory: has no torques (tau) to plot")
    fig, ax = _figure()
    for i in range(tr.tau.shape[1]):
        ax[0, 0].plot(tr.t, tr.tau[:, i], label=f"τ{i}", drawstyle="steps-post")
    ax[0, 0].set_xlabel("time [s]")
    ax[0, 0].set_ylabel("joint torque [N m]")
    _legend(ax[0, 0])
    fig.suptitle(title or "Joint torques")
    return _done(fig, path)


def plot_joint_torsions(traj, path=None, title: str | None = None) -> Figure:
    """Elastic joints (docs/theory.md §21): the joint torsion k (q_m − θ) [N m] and the motor angle
    minus the link angle [deg] of each, against time. ValueError for a rigid-joint run."""
    ids = list(getattr(traj, "elastic_joints", []))
    if not ids:
        raise ValueError("trajectory: has no elastic joints (no motor angles or joint torsions to plot)")
    lag = traj.motor_angles - traj.q[:, ids]
    top = [(traj.joint_torsions[:, c], f"torsion {i}") for c, i in enumerate(ids)]
    bottom = [(np.degrees(lag[:, c]), f"q_m{i} − θ{i}") for c, i in enumerate(ids)]
    return _two_panels(traj.t, top, bottom, ("joint torsion [N m]", "motor − link angle [deg]"),
                       title or "Elastic joints", path, size=(7.0, 5.5))


def plot_energy(traj, arm, path=None, title: str | None = None) -> Figure:
    """Kinetic, potential and total energy [J] against time."""
    tr = _an.as_trajectory(traj)
    e = _an.energies(arm, tr)
    fig, ax = _figure()
    a = ax[0, 0]
    a.plot(tr.t, e[:, 0], label="kinetic T")
    a.plot(tr.t, e[:, 1], label="potential U")
    a.plot(tr.t, e.sum(axis=1), color="k", lw=1.0, label="total T + U")
    a.set_xlabel("time [s]")
    a.set_ylabel("energy [J]")
    _legend(a)
    fig.suptitle(title or "Energy")
    return _done(fig, path)


def plot_response(traj, arm, path=None, title: str | None = None) -> Figure:
    """Four panels: hub angles, tip deflections, torques and end-effector path."""
    tr = _an.as_trajectory(traj)
    fig, ax = _figure(2, 2, size=(10, 7))
    n = arm.n_links
    for i in range(n):
        ax[0, 0].plot(tr.t, np.degrees(tr.q[:, i]), label=f"θ{i}")
    ax[0, 0].set(xlabel="time [s]", ylabel="hub angle [deg]", title="Hub angles")
    w = _an.tip_deflections(arm, tr)
    for i in range(n):
        ax[0, 1].plot(tr.t, 1e3 * w[:, i], label=f"link {i}")
    ax[0, 1].set(xlabel="time [s]", ylabel="tip deflection [mm]", title="Tip deflections")
    if tr.tau is not None:
        for i in range(tr.tau.shape[1]):
            ax[1, 0].plot(tr.t, tr.tau[:, i], label=f"τ{i}", drawstyle="steps-post")
    ax[1, 0].set(xlabel="time [s]", ylabel="joint torque [N m]", title="Torques")
    p = _an.end_effector_path(arm, tr)
    ax[1, 1].plot(p[:, 0], p[:, 1], label="end effector")
    _draw_arm(ax[1, 1], arm, tr.q[0], color="0.6", lw=1.0)
    _draw_arm(ax[1, 1], arm, tr.q[-1], color="0.2", lw=1.6)
    ax[1, 1].set_aspect("equal", adjustable="datalim")
    ax[1, 1].set(xlabel="x [m]", ylabel="y [m]", title="End-effector path")
    for a in ax.flat:
        _legend(a)
    if title:
        fig.suptitle(title)
    return _done(fig, path)


# ---------------------------------------------------------------------------
# Spectra
# ---------------------------------------------------------------------------


def plot_psd(f, p, predicted: Mapping[str, Sequence[float]] | None = None, peaks=None, path=None,
             unit: str = "", label: str = "signal", title: str | None = None, f_max: float | None = None,
             resolution: float | None = None) -> Figure:
    """PSD on a log scale, predicted frequencies as vertical lines, peaks as markers.

    predicted: e.g. {"joints locked": f_locked, "joints free": f_free} [Hz];
    peaks: a table from :func:`flexarm.analysis.find_resonance_peaks` or an
    array of peak frequencies. f_max: upper frequency limit (default: a bit
    above the highest predicted frequency, within the Nyquist range).
    resolution: the PSD's true resolution [Hz], shown in the axis label.
    """
    f = np.asarray(f, dtype=float)
    p = np.asarray(p, dtype=float)
    fig, ax = _figure(size=(7, 4))
    a = ax[0, 0]
    a.semilogy(f[1:], p[1:], color="C0", label=label)
    styles = [dict(color="C3", ls="--"), dict(color="C2", ls=":"), dict(color="C4", ls="-.")]
    top = 0.0
    for k, (name, freqs) in enumerate((predicted or {}).items()):
        freqs = [x for x in np.asarray(freqs, dtype=float).ravel() if np.isfinite(x)]
        for j, x in enumerate(freqs):
            a.axvline(x, lw=1.0, alpha=0.8, label=name if j == 0 else None, **styles[k % len(styles)])
        top = max(top, max(freqs, default=0.0))
    if peaks is not None:
        pf = np.asarray(peaks["frequency [Hz]"] if hasattr(peaks, "columns") else peaks, dtype=float)
        a.plot(pf, np.interp(pf, f, p), "v", color="k", ms=6, label="peaks")
    hi = f_max if f_max is not None else (min(f[-1], 1.3 * top) if top > 0 else f[-1])
    a.set_xlim(0, hi)
    visible = p[1:][(f[1:] <= hi) & (p[1:] > 0)]
    if visible.size:  # keep about 12 decades below the highest peak in view
        a.set_ylim(max(visible.min(), visible.max() * 1e-12) / 2, visible.max() * 3)
    a.set_xlabel("frequency [Hz]" if resolution is None else f"frequency [Hz] (resolution {resolution:.3g} Hz)")
    a.set_ylabel(f"PSD [{unit}²/Hz]" if unit else "PSD [1/Hz]")
    _legend(a)
    fig.suptitle(title or "Power spectral density")
    return _done(fig, path)


# ---------------------------------------------------------------------------
# Modes and the deformed arm
# ---------------------------------------------------------------------------


def plot_mode_shapes(arm, path=None, points: int = 200, title: str | None = None) -> Figure:
    """Mode shapes φ_ij(x) of each link (normalised to unit modal mass), one panel a link."""
    n = arm.n_links
    fig, ax = _figure(1, n, size=(3.6 * n, 3.4))
    for i in range(n):
        a = ax[0, i]
        lm = arm.modes(i)
        if lm.count == 0:
            a.text(0.5, 0.5, "rigid link", ha="center", va="center", transform=a.transAxes)
        else:
            x = np.linspace(0.0, lm.length, points)
            phi = np.asarray(lm.shape(x))
            for j in range(lm.count):
                a.plot(x, phi[j], label=f"mode {j + 1}: {lm.frequency_hz[j]:.3g} Hz")
        a.axhline(0, color="0.5", lw=0.8)
        a.set_xlabel("x [m]")
        a.set_ylabel("φ [1/√kg]" if i == 0 else "")
        a.set_title(f"link {i}")
        _legend(a, fontsize=8)
    fig.suptitle(title or "Mode shapes (unit modal mass)")
    return _done(fig, path)


def _draw_arm(ax, arm, q, color="k", lw=1.5, alpha=1.0, label=None, points: int = 40):
    lines = []
    for i in range(arm.n_links):
        s = np.asarray(arm.link_shape(q, i, points))
        lines += ax.plot(s[:, 0], s[:, 1], color=color, lw=lw, alpha=alpha, label=label if i == 0 else None)
    j = np.asarray(arm.joint_positions(q))
    lines += ax.plot(j[:-1, 0], j[:-1, 1], "o", color=color, ms=4, alpha=alpha)
    return lines


def _sample_indices(t: np.ndarray, times, count: int) -> np.ndarray:
    if times is None:
        return np.unique(np.linspace(0, t.size - 1, count).round().astype(int))
    times = np.atleast_1d(np.asarray(times, dtype=float))
    return np.unique(np.clip(np.searchsorted(t, times), 0, t.size - 1))


def plot_snapshots(traj, arm, path=None, times=None, count: int = 8, title: str | None = None,
                   exaggerate: float = 1.0) -> Figure:
    """The deformed arm at several times, coloured from light (early) to dark (late).

    times [s] (default: `count` evenly spaced). exaggerate > 1 scales the
    modal coordinates to make small deflections visible (noted in the title).
    """
    import matplotlib

    tr = _an.as_trajectory(traj)
    idx = _sample_indices(tr.t, times, count)
    cmap = matplotlib.colormaps["viridis"]
    fig, ax = _figure(size=(6, 5.5))
    a = ax[0, 0]
    n = arm.n_links
    for k, i in enumerate(idx):
        q = tr.q[i].copy()
        q[n:] *= exaggerate
        c = cmap(0.15 + 0.8 * k / max(len(idx) - 1, 1))
        _draw_arm(a, arm, q, color=c, lw=1.6, label=f"t = {tr.t[i]:.3g} s")
    a.plot(0, 0, "ks", ms=7)
    a.set_aspect("equal", adjustable="datalim")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    _legend(a, fontsize=8, loc="best")
    extra = f" (deflections ×{exaggerate:g})" if exaggerate != 1.0 else ""
    fig.suptitle((title or "Snapshots of the deformed arm") + extra)
    return _done(fig, path)


def arm_animation(traj, arm, fps: int = 25, duration: float | None = None, exaggerate: float = 1.0,
                  max_frames: int = 400, size=(5.0, 5.0)):
    """A :class:`matplotlib.animation.FuncAnimation` of the deformed arm (not saved).

    One frame every 1/fps seconds of simulated time (at most max_frames, or
    `duration` seconds of wall time if given); modal coordinates scaled by
    `exaggerate`. The end-effector trail and the time are drawn along. Save
    it with :func:`animate`, or show it in a notebook with
    :func:`animation_html`.
    """
    from matplotlib import animation

    if not (int(fps) == fps and fps >= 1):
        raise ValueError(f"fps = {fps!r} is invalid: expected a whole number of frames per second >= 1")
    if not (int(max_frames) == max_frames and max_frames >= 2):
        raise ValueError(f"max_frames = {max_frames!r} is invalid: expected a whole number >= 2")
    tr = _an.as_trajectory(traj)
    frames = int(max(2, min(max_frames, (duration * fps) if duration else (tr.t[-1] - tr.t[0]) * fps)))
    idx = _sample_indices(tr.t, np.linspace(tr.t[0], tr.t[-1], frames), frames)
    n = arm.n_links
    reach = sum(l.length for l in arm.links) * 1.1
    fig, ax = _figure(size=size)
    a = ax[0, 0]
    a.set_xlim(-reach, reach)
    a.set_ylim(-reach, reach)
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    trail = np.array([np.asarray(arm.end_effector(tr.q[i])) for i in idx])
    (trail_line,) = a.plot([], [], color="C1", lw=1.0, alpha=0.7)
    label = a.text(0.02, 0.95, "", transform=a.transAxes)
    drawn: list = []

    def frame(k):
        for art in drawn:
            art.remove()
        drawn.clear()
        q = tr.q[idx[k]].copy()
        q[n:] *= exaggerate
        drawn.extend(_draw_arm(a, arm, q, color="C0", lw=2.0))
        trail_line.set_data(trail[: k + 1, 0], trail[: k + 1, 1])
        label.set_text(f"t = {tr.t[idx[k]]:.3f} s")
        return drawn + [trail_line, label]

    anim = animation.FuncAnimation(fig, frame, frames=len(idx), interval=1000.0 / fps, blit=False)
    anim.figure = fig  # the Figure it draws on (FuncAnimation keeps it private)
    return anim


def animation_html(traj, arm, fps: int = 10, duration: float | None = None, exaggerate: float = 1.0,
                   max_frames: int = 120, dpi: int = 60, size=(4.0, 4.0)) -> str:
    """The arm's animation as self-contained HTML and JavaScript (frames embedded as PNG).

    It plays in a browser or a notebook (``IPython.display.HTML(...)``) with
    no server and no ffmpeg (matplotlib's ``to_jshtml``). The defaults keep
    it small: at most 120 frames at 60 dpi.
    """
    import matplotlib

    anim = arm_animation(traj, arm, fps=fps, duration=duration, exaggerate=exaggerate,
                         max_frames=max_frames, size=size)
    with matplotlib.rc_context({"savefig.dpi": dpi}):
        return anim.to_jshtml(fps=fps, default_mode="loop")


def animate(traj, arm, path, fps: int = 25, duration: float | None = None, exaggerate: float = 1.0,
            dpi: int = 100) -> Figure:
    """Animation of the deformed arm (:func:`arm_animation`) to a GIF (Pillow) or MP4 (ffmpeg) file.

    One frame every 1/fps seconds of simulated time (at most 400 frames, or
    `duration` seconds of wall time if given). Raises RuntimeError naming the
    missing writer when ffmpeg is not installed for .mp4. Returns the Figure.
    """
    from matplotlib import animation

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        writer_name = "pillow"
    elif suffix == ".mp4":
        writer_name = "ffmpeg"
    else:
        raise ValueError(f"path = {str(path)!r}: expected a .gif or .mp4 file name")
    if not animation.writers.is_available(writer_name):
        raise RuntimeError(f"animate: the {writer_name} writer is not available for {suffix}; "
                           + ("install ffmpeg or write a .gif" if writer_name == "ffmpeg" else "install Pillow"))
    anim = arm_animation(traj, arm, fps=fps, duration=duration, exaggerate=exaggerate)
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(str(path), writer=animation.writers[writer_name](fps=fps), dpi=dpi)
    return anim.figure


# ---------------------------------------------------------------------------
# Comparisons and studies
# ---------------------------------------------------------------------------


def plot_rigid_vs_flexible(rigid, flexible, arm_rigid=None, arm_flexible=None, path=None,
                           title: str | None = None, labels=("rigid", "flexible")) -> Figure:
    """Overlay of two runs (rigid and flexible): hub angles, and with the arms the end-effector path."""
    r = _an.as_trajectory(rigid)
    f = _an.as_trajectory(flexible)
    n = r.tau.shape[1] if r.tau is not None else (arm_rigid.n_links if arm_rigid is not None else _n_from(rigid, r))
    with_path = arm_rigid is not None and arm_flexible is not None
    fig, ax = _figure(1, 2 if with_path else 1, size=(11 if with_path else 7, 4.2))
    a = ax[0, 0]
    for i in range(n):
        a.plot(r.t, np.degrees(r.q[:, i]), color=f"C{i}", ls="--", label=f"θ{i} {labels[0]}")
        a.plot(f.t, np.degrees(f.q[:, i]), color=f"C{i}", label=f"θ{i} {labels[1]}")
    a.set(xlabel="time [s]", ylabel="hub angle [deg]", title="Hub angles")
    _legend(a, fontsize=8)
    if with_path:
        b = ax[0, 1]
        pr = _an.end_effector_path(arm_rigid, r)
        pf = _an.end_effector_path(arm_flexible, f)
        b.plot(pr[:, 0], pr[:, 1], "--", color="0.3", label=labels[0])
        b.plot(pf[:, 0], pf[:, 1], color="C0", label=labels[1])
        b.set_aspect("equal", adjustable="datalim")
        b.set(xlabel="x [m]", ylabel="y [m]", title="End-effector path")
        _legend(b)
    fig.suptitle(title or f"{labels[0].capitalize()} vs {labels[1]}")
    return _done(fig, path)


def _table_plot(table, xcol: str, xlabel: str, title: str, path, marker="o") -> Figure:
    fig, ax = _figure(size=(7, 4.2))
    a = ax[0, 0]
    x = table[xcol].to_numpy()
    for c in [c for c in table.columns if c != xcol]:
        a.plot(x, table[c].to_numpy(), marker=marker, label=c.replace(" [Hz]", ""))
    a.set_xlabel(xlabel)
    a.set_ylabel("natural frequency [Hz]")
    a.set_yscale("log")
    _legend(a, fontsize=8, ncols=2)
    fig.suptitle(title)
    return _done(fig, path)


def plot_mode_convergence(table, path=None, title: str | None = None) -> Figure:
    """Arm frequencies against modes per link (table of :func:`flexarm.analysis.mode_convergence`)."""
    fig = _table_plot(table, "modes per link", "modes per link", title or "Mode-count convergence", None)
    fig.axes[0].set_xticks(table["modes per link"].to_numpy())
    return _done(fig, path)


def plot_payload_sweep(table, path=None, title: str | None = None) -> Figure:
    """Arm frequencies against payload mass (table of :func:`flexarm.analysis.payload_sweep`)."""
    return _table_plot(table, "payload [kg]", "payload mass [kg]", title or "Effect of the payload", path)


def plot_sensitivity(shapers, frequencies_hz=None, damping_ratio: float = 0.0, design_hz: float | None = None,
                     tolerance: float | None = None, path=None, title: str | None = None) -> Figure:
    """Sensitivity curves V(f) (residual vibration ratio against frequency, docs/theory.md §9)
    of one or several input shapers, in percent.

    shapers: an :class:`flexarm.InputShaper`, a list of them, or a dict label → shaper.
    frequencies_hz: the frequencies [Hz] (default 0.05–3× design_hz, or 0.05–3 Hz);
    damping_ratio: of the mode; design_hz: marked by a vertical line; tolerance:
    a horizontal line (e.g. EI's V).
    """
    if isinstance(shapers, Mapping):
        items = list(shapers.items())
    elif isinstance(shapers, (list, tuple)):
        items = [(s.description, s) for s in shapers]
    else:
        items = [(shapers.description, shapers)]
    if frequencies_hz is None:
        top = 3.0 * design_hz if design_hz else 3.0
        frequencies_hz = np.linspace(top / 60.0, top, 600)
    f = np.asarray(frequencies_hz, dtype=float)
    fig, ax = _figure(size=(7, 4))
    a = ax[0, 0]
    for label, s in items:
        a.plot(f, 100.0 * np.asarray(s.sensitivity(f, damping_ratio)), label=label)
    if design_hz:
        a.axvline(design_hz, color="k", lw=0.8, ls="--", label="design frequency")
    if tolerance:
        a.axhline(100.0 * tolerance, color="C3", lw=0.8, ls=":", label=f"{100 * tolerance:g} %")
    a.set_xlabel("frequency [Hz]")
    a.set_ylabel("residual vibration [%]")
    a.set_ylim(bottom=0)
    a.legend()
    if title:
        a.set_title(title)
    if path is not None:
        save_figure(fig, path)
    return fig

"""The standard figures of a run, written into a directory (reusable from Python; the CLI's
``--figures`` calls :func:`write_figures`)."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

__all__ = ["FIGURES", "ELASTIC_FIGURES", "write_figures"]

FIGURES = ("hub_angles", "tip_deflections", "end_effector", "torques", "energy", "psd", "snapshots", "mode_shapes")
ELASTIC_FIGURES = ("joint_torsions",)  # written too when the arm has elastic joints (docs/theory.md §21)


def write_figures(traj, arm, directory, fmt: str = "png", psd_signal: str = "tip[0]",
                  progress: Callable[[str], None] | None = None) -> list[Path]:
    """Write the figures of :data:`FIGURES` (and, for an arm with elastic joints, of
    :data:`ELASTIC_FIGURES`) as ``<directory>/<name>.<fmt>``; returns their paths. A run of fewer
    than 8 samples gets every figure but the PSD.

    progress: called with each figure's name after it is written (e.g. to advance a progress bar).
    """
    from . import analysis as an
    from . import plots

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    # a run too short for a spectrum gets every other figure (the PSD needs MIN_SPECTRUM_SAMPLES)
    spectrum = len(an.as_trajectory(traj).t) >= an.MIN_SPECTRUM_SAMPLES
    res = an.resonance_table(traj, arm, psd_signal) if spectrum else None
    predicted = {"joints locked": res["table"]["locked [Hz]"], "joints free": res["table"]["free [Hz]"]} if spectrum \
        else None
    jobs = {
        "hub_angles": lambda p: plots.plot_hub_angles(traj, p),
        "tip_deflections": lambda p: plots.plot_tip_deflections(traj, arm, p),
        "end_effector": lambda p: plots.plot_end_effector_path(traj, arm, p),
        "torques": lambda p: plots.plot_torques(traj, p),
        "energy": lambda p: plots.plot_energy(traj, arm, p),
        "psd": lambda p: plots.plot_psd(res["f"], res["psd"], predicted, res["peaks"], p, unit=res["unit"],
                                        resolution=res["resolution"], label=psd_signal),
        "snapshots": lambda p: plots.plot_snapshots(traj, arm, p),
        "mode_shapes": lambda p: plots.plot_mode_shapes(arm, p),
        "joint_torsions": lambda p: plots.plot_joint_torsions(traj, p),
    }
    names = FIGURES + (ELASTIC_FIGURES if getattr(traj, "elastic_joints", None) else ())
    if not spectrum:
        names = tuple(n for n in names if n != "psd")
    paths = []
    for name in names:
        p = directory / f"{name}.{fmt}"
        jobs[name](p)
        paths.append(p)
        if progress is not None:
            progress(name)
    return paths

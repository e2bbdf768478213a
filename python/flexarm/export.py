"""Writing a trajectory to a file: the flexarm format, .npz arrays or a .csv table.

Reusable from Python; the CLI's ``--out`` calls :func:`export_trajectory`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["export_trajectory"]


def export_trajectory(traj, arm, path, model_toml: str | None = None) -> Path:
    """Write a trajectory to .npz (arrays, plus the model as TOML text) or .csv (one row per sample).

    A :class:`flexarm.Trajectory` is written in its own format (read back by
    ``Trajectory.load``), with the model text in its metadata. ValueError for another suffix.
    """
    from . import analysis as an

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".npz", ".csv"):
        raise ValueError(f"{path}: expected a file name ending in .npz or .csv")
    path.parent.mkdir(parents=True, exist_ok=True)
    if hasattr(traj, "save"):
        if model_toml is not None and hasattr(traj, "metadata"):
            traj.metadata["model_toml"] = model_toml
        return traj.save(path)
    tr = an.as_trajectory(traj)
    w = an.tip_deflections(arm, tr)
    ee = an.end_effector_path(arm, tr)
    e = an.energies(arm, tr)
    if suffix == ".npz":
        arrays = dict(t=tr.t, q=tr.q, qd=tr.qd, tip_deflections=w, end_effector=ee, energy=e)
        if tr.tau is not None:
            arrays["tau"] = tr.tau
        if model_toml is not None:
            arrays["model_toml"] = np.array(model_toml)
        with open(path, "wb") as fh:  # the name as given (np.savez appends .npz to "run.NPZ")
            np.savez(fh, **arrays)
        return path
    import pandas as pd

    cols: dict[str, Any] = {"t [s]": tr.t}
    for k in range(tr.q.shape[1]):
        cols[f"q[{k}]"] = tr.q[:, k]
    for k in range(tr.qd.shape[1]):
        cols[f"qd[{k}]"] = tr.qd[:, k]
    if tr.tau is not None:
        for k in range(tr.tau.shape[1]):
            cols[f"tau[{k}] [N m]"] = tr.tau[:, k]
    for k in range(w.shape[1]):
        cols[f"tip[{k}] [m]"] = w[:, k]
    cols["ee_x [m]"], cols["ee_y [m]"] = ee[:, 0], ee[:, 1]
    cols["T [J]"], cols["U [J]"] = e[:, 0], e[:, 1]
    pd.DataFrame(cols).to_csv(path, index=False, float_format="%.17g")  # round-trip, as Trajectory.save
    return path

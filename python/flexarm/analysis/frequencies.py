"""Natural-frequency tables, mode-count convergence and payload sweeps of an arm."""

from __future__ import annotations

import math
import numbers
from typing import Any, Iterable, Sequence

import numpy as np
import pandas as pd

def natural_frequency_table(arm, q=None, spin: float = 0.0) -> pd.DataFrame:
    """Arm natural frequencies [Hz] at q (default straight), joints locked and free.

    spin [rad/s]: the arm turning rigidly about joint 0 (docs/theory.md §13;
    a negative value marks a divergent mode)."""
    locked = np.asarray(arm.natural_frequencies(q, "locked", spin), dtype=float)
    free = np.asarray(arm.natural_frequencies(q, "free", spin), dtype=float)
    k = max(locked.size, free.size)
    pad = lambda a: np.concatenate([a, np.full(k - a.size, np.nan)])  # noqa: E731
    return pd.DataFrame({"mode": np.arange(1, k + 1), "locked [Hz]": pad(locked), "free [Hz]": pad(free)})



# ---------------------------------------------------------------------------
# Modes, convergence, sweeps
# ---------------------------------------------------------------------------


def mode_table(arm) -> pd.DataFrame:
    """Per-link modes of an arm: λ = βl, f [Hz] and the tip body each link sees."""
    rows = []
    for i in range(arm.n_links):
        lm = arm.modes(i)
        for j in range(lm.count):
            rows.append({"link": i, "mode": j + 1, "λ = βl": float(lm.lam[j]),
                         "ω [rad/s]": float(lm.omega[j]), "f [Hz]": float(lm.frequency_hz[j]),
                         "tip mass [kg]": float(lm.tip_mass), "tip inertia [kg m²]": float(lm.tip_inertia)})
    return pd.DataFrame(rows, columns=["link", "mode", "λ = βl", "ω [rad/s]", "f [Hz]",
                                       "tip mass [kg]", "tip inertia [kg m²]"])


def _with(arm, modify) -> Any:
    from ..model_file import arm_from_dict, arm_to_dict

    d = arm_to_dict(arm)
    modify(d)
    return arm_from_dict(d, source="<analysis>")


def _freq_row(arm, joints: str, count: int, q=None) -> np.ndarray:
    f = np.asarray(arm.natural_frequencies(q, joints), dtype=float)
    out = np.full(count, np.nan)
    out[: min(count, f.size)] = f[:count]
    return out


def _frequency_sweep(arm, variants, label: str, values, joints: str, count: int | None, progress) -> pd.DataFrame:
    """Arm frequencies for each variant (a function editing the arm's dict): one row per value."""
    count = count or 2 * arm.n_links
    rows = []
    for modify in variants:
        rows.append(_freq_row(_with(arm, modify), joints, count))
        if progress:
            progress(1)
    table = pd.DataFrame(np.array(rows), columns=[f"f{k + 1} [Hz]" for k in range(count)])
    table.insert(0, label, values)
    return table


def mode_convergence(arm, modes: Iterable[int] = range(1, 9), joints: str = "locked",
                     count: int | None = None, progress=None) -> pd.DataFrame:
    """Arm natural frequencies as the number of modes per link grows.

    Every flexible link gets m modes (m in `modes`, default 1…8; a rigid link, modes = 0,
    stays rigid, and an arm without flexible links is refused); the first `count`
    frequencies (default: 2n, twice the number of links) of
    the straight arm, joints locked or free, are tabulated: one row per m,
    columns "f1 [Hz]" … plus "modes per link". A frequency the model does not
    have yet (m·n < k) is NaN. progress: optional callable(step) after each m.
    """
    modes = list(modes)
    if not modes or any(isinstance(m, bool) or not isinstance(m, numbers.Integral) or m < 1 for m in modes):
        raise ValueError(f"modes = {modes}: expected whole mode counts >= 1")
    if not any(arm.mode_count(i) for i in range(arm.n_links)):
        raise ValueError("the arm's links are all rigid (modes = 0): there is no mode count to converge; give a "
                         "link modes > 0")
    variants = [lambda d, m=m: _set_modes(d, int(m)) for m in modes]
    return _frequency_sweep(arm, variants, "modes per link", modes, joints, count, progress)


def _set_modes(d: dict, m: int) -> None:
    for ld in d["links"]:
        if ld.get("modes", 0) == 0:  # a rigid link stays rigid
            continue
        ld["modes"] = m
        dr = ld.get("damping_ratio", 0.0)
        if isinstance(dr, list) and len(dr) not in (1, m):  # per-mode ratios: keep the first for all
            ld["damping_ratio"] = dr[0]


def payload_sweep(arm, masses: Sequence[float], joints: str = "locked", count: int | None = None,
                  inertia: float | Sequence[float] | None = None, progress=None) -> pd.DataFrame:
    """Arm natural frequencies (straight arm) as the payload mass varies.

    masses [kg]; inertia [kg m²]: one value or one per mass (default: the
    arm's payload inertia). Tip bodies follow the payload unless a link
    overrides them. Columns "payload [kg]", "f1 [Hz]", … (count default 2n).
    """
    masses = [float(m) for m in masses]
    if not masses or any(not (m >= 0 and math.isfinite(m)) for m in masses):
        raise ValueError(f"masses = {masses}: expected payload masses >= 0 [kg]")
    if inertia is None:
        inertias = [float(arm.payload.inertia)] * len(masses)
    elif np.ndim(inertia) == 0:
        inertias = [float(inertia)] * len(masses)
    else:
        inertias = [float(x) for x in inertia]
        if len(inertias) != len(masses):
            raise ValueError(f"inertia: {len(inertias)} values for {len(masses)} masses; expected one per mass")
    variants = [lambda d, m=m, j=j: d.__setitem__("payload", {"mass": m, "inertia": j})
                for m, j in zip(masses, inertias)]
    return _frequency_sweep(arm, variants, "payload [kg]", masses, joints, count, progress)

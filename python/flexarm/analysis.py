"""Analysis of arms and trajectories on NumPy/SciPy: spectra, resonance tables,
mode-count convergence, payload sweeps, linear state-space models and summary
tables. Every number about the arm itself (frequencies, kinematics, energies,
linearisation) comes from the C++ core through :class:`flexarm.Arm`; this
module only samples, transforms and tabulates.

Tables are :class:`pandas.DataFrame` objects; :func:`format_table` prints them
as text, Markdown, LaTeX, CSV or HTML for a paper or a report.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import signal as _signal

__all__ = [
    "TrajectoryData",
    "as_trajectory",
    "signal_names",
    "get_signal",
    "tip_deflections",
    "end_effector_path",
    "energies",
    "welch_segment",
    "power_spectral_density",
    "spectral_resolution",
    "find_resonance_peaks",
    "match_peaks",
    "resonance_table",
    "natural_frequency_table",
    "mode_table",
    "mode_convergence",
    "payload_sweep",
    "state_space",
    "sensor_matrix",
    "to_control",
    "summary_statistics",
    "format_table",
]


# ---------------------------------------------------------------------------
# Trajectories: anything with t, q, qd (and tau) arrays
# ---------------------------------------------------------------------------


@dataclass
class TrajectoryData:
    """Plain arrays of a run: t (K,), q (K, N), qd (K, N), tau (K, n) or None."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray | None = None
    source: Any = None


_ALIASES = {"t": ("t", "time", "times"), "q": ("q",), "qd": ("qd", "q_dot", "qdot"),
            "tau": ("tau", "torque", "torques")}


def _lookup(obj: Any, name: str):
    for key in _ALIASES[name]:
        if isinstance(obj, Mapping) or hasattr(obj, "files"):  # dict or np.load(...) archive
            try:
                return obj[key]
            except (KeyError, IndexError):
                continue
        elif hasattr(obj, key):
            value = getattr(obj, key)
            return value() if callable(value) else value
    return None


def as_trajectory(traj: Any) -> TrajectoryData:
    """View a :class:`flexarm.Trajectory`, a dict or an ``.npz`` archive as arrays.

    Needs ``t`` (K,), ``q`` (K, N) and ``qd`` (K, N); ``tau`` (K, n) is optional.
    """
    if isinstance(traj, TrajectoryData):
        return traj
    t, q, qd, tau = (_lookup(traj, k) for k in ("t", "q", "qd", "tau"))
    if t is None or q is None or qd is None:
        raise ValueError("trajectory: expected an object or mapping with arrays t (K,), q (K, N) and qd (K, N)")
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    qd = np.atleast_2d(np.asarray(qd, dtype=float))
    if q.shape[0] != t.size or qd.shape != q.shape:
        raise ValueError(f"trajectory: q {q.shape} and qd {qd.shape} must both be (len(t) = {t.size}, N)")
    if tau is not None:
        tau = np.atleast_2d(np.asarray(tau, dtype=float))
        if tau.shape[0] != t.size:
            raise ValueError(f"trajectory: tau {tau.shape} must have len(t) = {t.size} rows")
    return TrajectoryData(t, q, qd, tau, traj)


def _per_sample(fn, q: np.ndarray, *more: np.ndarray) -> np.ndarray:
    return np.array([fn(*row) for row in zip(q, *more)])


def _recorded(tr: TrajectoryData, name: str, shape: tuple[int, int]) -> np.ndarray | None:
    """An array the simulation already recorded (flexarm.Trajectory.<name>), if it fits."""
    src = tr.source
    if src is None:
        return None
    try:
        value = src[name] if isinstance(src, Mapping) or hasattr(src, "files") else getattr(src, name, None)
    except (KeyError, IndexError):
        return None
    if value is None or callable(value):
        return None
    value = np.asarray(value, dtype=float)
    return value if value.shape == shape else None


def tip_deflections(arm, traj) -> np.ndarray:
    """w_i(l_i) of every link along a trajectory [m], shape (K, n) (docs/theory.md §6)."""
    tr = as_trajectory(traj)
    rec = _recorded(tr, "tip_deflections", (tr.t.size, arm.n_links))
    if rec is not None:
        return rec
    return np.column_stack([_per_sample(lambda q, i=i: arm.tip_deflection(q, i), tr.q)
                            for i in range(arm.n_links)])


def end_effector_path(arm, traj) -> np.ndarray:
    """End-effector position p_n(l_n) along a trajectory [m], shape (K, 2)."""
    tr = as_trajectory(traj)
    rec = _recorded(tr, "end_effector", (tr.t.size, 2))
    if rec is not None:
        return rec
    return _per_sample(lambda q: np.asarray(arm.end_effector(q)), tr.q).reshape(-1, 2)


def energies(arm, traj) -> np.ndarray:
    """(kinetic, potential) energy along a trajectory [J], shape (K, 2)."""
    tr = as_trajectory(traj)
    rec = _recorded(tr, "energy", (tr.t.size, 2))
    if rec is not None:
        return rec
    return _per_sample(lambda q, qd: np.asarray(arm.energy(q, qd), dtype=float), tr.q, tr.qd).reshape(-1, 2)


# ---------------------------------------------------------------------------
# Named signals of a trajectory
# ---------------------------------------------------------------------------

_SIGNAL_RE = re.compile(r"^(theta|theta_dot|tip|tau|q|qd)\[(\d+)\]$")


def signal_names(arm) -> list[str]:
    """Names accepted by :func:`get_signal` for this arm (0-based indices).

    ``theta[i]`` hub angle, ``theta_dot[i]`` hub velocity, ``tip[i]`` tip
    deflection of link i, ``tau[i]`` joint torque, ``q[k]`` / ``qd[k]`` any
    generalised coordinate, ``ee_x`` / ``ee_y`` end effector, ``energy`` T + U.
    """
    n, dof = arm.n_links, arm.dof
    names = [f"theta[{i}]" for i in range(n)] + [f"theta_dot[{i}]" for i in range(n)]
    names += [f"tip[{i}]" for i in range(n)] + [f"tau[{i}]" for i in range(n)]
    names += [f"q[{k}]" for k in range(dof)] + [f"qd[{k}]" for k in range(dof)]
    return names + ["ee_x", "ee_y", "energy"]


def get_signal(traj, name: str, arm=None) -> tuple[np.ndarray, str, str]:
    """(values (K,), label, unit) of a named signal (see :func:`signal_names`)."""
    tr = as_trajectory(traj)
    m = _SIGNAL_RE.match(name)
    need_arm = name in ("ee_x", "ee_y", "energy") or (m is not None and m.group(1) == "tip")
    if need_arm and arm is None:
        raise ValueError(f"signal = {name!r} needs the arm: pass arm=")
    if m:
        kind, k = m.group(1), int(m.group(2))
        limit = {"theta": tr.q.shape[1], "theta_dot": tr.q.shape[1], "q": tr.q.shape[1],
                 "qd": tr.q.shape[1], "tip": None, "tau": None}[kind]
        if arm is not None and kind in ("theta", "theta_dot", "tip", "tau"):
            limit = arm.n_links
        if kind == "tau":
            if tr.tau is None:
                raise ValueError(f"signal = {name!r}: this trajectory has no torques (tau)")
            limit = tr.tau.shape[1]
        if limit is not None and k >= limit:
            raise ValueError(f"signal = {name!r}: index {k} out of range; expected 0 to {limit - 1}")
        if kind == "theta":
            return tr.q[:, k], f"θ{k}", "rad"
        if kind == "theta_dot":
            return tr.qd[:, k], f"θ̇{k}", "rad/s"
        if kind == "q":
            return tr.q[:, k], f"q[{k}]", "rad" if arm is not None and k < arm.n_links else ""
        if kind == "qd":
            return tr.qd[:, k], f"q̇[{k}]", "rad/s" if arm is not None and k < arm.n_links else ""
        if kind == "tau":
            return tr.tau[:, k], f"τ{k}", "N m"
        return tip_deflections(arm, tr)[:, k], f"tip deflection {k}", "m"
    if name in ("ee_x", "ee_y"):
        path = end_effector_path(arm, tr)
        return path[:, 0 if name == "ee_x" else 1], f"end effector {name[-1]}", "m"
    if name == "energy":
        return energies(arm, tr).sum(axis=1), "T + U", "J"
    raise ValueError(f"signal = {name!r} is unknown: expected theta[i], theta_dot[i], tip[i], tau[i], "
                     "q[k], qd[k], ee_x, ee_y or energy")


# ---------------------------------------------------------------------------
# Spectra and resonances
# ---------------------------------------------------------------------------


def _sample_rate(t: np.ndarray) -> float:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 8:
        raise ValueError(f"t: expected at least 8 samples, got {t.size}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise ValueError("t: expected strictly increasing sample times")
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) > 1e-6 * h + 1e-12:
        raise ValueError("t: the power spectral density needs uniformly sampled times; "
                         "resample (np.interp) or simulate with a fixed output step")
    return 1.0 / h


def welch_segment(n_samples: int) -> int:
    """Welch segment length chosen from the record: the whole record.

    The signals analysed here are simulation outputs, deterministic and with a
    noise floor many decades down, so averaging segments buys nothing and only
    coarsens the resolution. One Hann-windowed segment of all K samples gives
    the finest resolution the record allows, 1 / (K h) for a sample step h.
    Pass ``nperseg`` explicitly to average shorter segments of a noisy signal.
    """
    n_samples = int(n_samples)
    if n_samples < 8:
        raise ValueError(f"the record has {n_samples} samples: expected at least 8 for a spectrum")
    return n_samples


def power_spectral_density(y, t=None, fs: float | None = None, nperseg: int | None = None,
                           detrend: str = "linear", window: str = "hann", pad: int = 1):
    """One-sided PSD of a signal by Welch's method (scipy.signal.welch).

    y: samples (K,); t: their (uniform) times [s], or fs: the sample rate [Hz].
    nperseg: the segment length (default :func:`welch_segment`: the whole
    record, one Hann-windowed segment); half-overlapping segments when shorter.
    The true frequency resolution is fs / nperseg (1 / segment duration), see
    :func:`spectral_resolution`. pad: zero-padding factor (nfft = pad ×
    nperseg) that only interpolates the curve for display; it does not
    improve the resolution. detrend "linear" removes the rigid-body drift of a
    hub angle. Returns (f [Hz], Pyy [unit²/Hz]).
    """
    y = np.asarray(y, dtype=float).reshape(-1)
    if fs is None:
        if t is None:
            raise ValueError("power_spectral_density: pass the sample times t or the rate fs")
        fs = _sample_rate(t)
        if np.size(t) != y.size:
            raise ValueError(f"t has {np.size(t)} samples and y {y.size}: expected the same number")
    if not fs > 0:
        raise ValueError(f"fs = {fs} is invalid: expected a positive sample rate [Hz]")
    if nperseg is None:
        nperseg = welch_segment(y.size)
    if int(pad) != pad or pad < 1:
        raise ValueError(f"pad = {pad!r} is invalid: expected a whole zero-padding factor >= 1")
    nperseg = min(int(nperseg), y.size)
    f, p = _signal.welch(y, fs=fs, window=window, nperseg=nperseg, nfft=int(pad) * nperseg, detrend=detrend)
    return f, p


def spectral_resolution(fs: float, nperseg: int) -> float:
    """The true frequency resolution of a Welch PSD [Hz]: fs / nperseg = 1 / segment duration."""
    return float(fs) / int(nperseg)


#: Defaults of the peak rule of :func:`find_resonance_peaks` (documented there).
PEAK_RELATIVE_HEIGHT = 1e-10   # PSD >= this × the largest PSD in range (ten decades)
PEAK_FLOOR_DECADES = 1.5       # log10 PSD >= local median floor + this
PEAK_PROMINENCE_DECADES = 1.0  # scipy prominence in log10 PSD within the window
PEAK_WINDOW_BINS = 10          # half-width of the window [resolution bins]
MATCH_TOLERANCE_BINS = 2.0     # |peak − predicted| <= this × the resolution


def find_resonance_peaks(f, p, count: int | None = None, relative_height: float = PEAK_RELATIVE_HEIGHT,
                         floor_decades: float = PEAK_FLOOR_DECADES,
                         prominence_decades: float = PEAK_PROMINENCE_DECADES,
                         window_bins: int = PEAK_WINDOW_BINS, f_min: float = 0.0,
                         f_max: float | None = None) -> pd.DataFrame:
    """Resonance peaks of a PSD: the local maxima that stand out of the spectrum.

    f, p: the spectrum on its native grid (no zero-padding: padding makes the
    side lobes of the window local maxima). With L = log10 PSD, ``b`` the bin
    spacing and a window of ``window_bins`` bins on each side of a bin, a bin
    k with f_min <= f[k] <= f_max is a peak when all of these hold:

    1. it is a local maximum of L (scipy.signal.find_peaks) at bin k >= 2:
       bins 0 and 1 lie in the Hann main lobe of the mean and of the removed
       trend, where a local maximum is no resonance;
    2. p[k] >= relative_height × max p over [f_min, f_max] (default 1e-10, ten
       decades below the largest peak: far above the round-off floor of a
       double-precision simulation, about 16 decades down, and low enough to
       keep a weakly excited higher mode);
    3. L[k] − log10(median of p over the window) >= floor_decades (default
       1.5): the peak stands out of its local floor. A median is robust to the
       peak itself and, unlike the minimum, is not fooled by the comb of nulls
       that a switched (bang-bang) input leaves in the spectrum; for a white
       noise floor the chance that one bin exceeds 10^1.5 × its median is
       about 2^-31.6, i.e. never;
    4. its prominence in L (scipy.signal.find_peaks, ``wlen`` = the window of
       2 window_bins + 1 bins) is >= prominence_decades (default 1): not a
       ripple on the flank of a larger peak.

    count keeps only the most prominent ones. The frequency is refined by a
    parabola through L at the peak bin and its two neighbours (within ±b/2).
    Returns a DataFrame sorted by frequency with columns "frequency [Hz]",
    "PSD", "relative PSD" (to the largest), "above floor [dec]" and
    "prominence [dec]".
    """
    f = np.asarray(f, dtype=float)
    p = np.asarray(p, dtype=float)
    if f.shape != p.shape or f.ndim != 1:
        raise ValueError(f"f {f.shape} and p {p.shape}: expected two 1-D arrays of the same length")
    if not (relative_height >= 0 and floor_decades >= 0 and prominence_decades >= 0):
        raise ValueError("relative_height, floor_decades and prominence_decades: expected values >= 0")
    if int(window_bins) != window_bins or window_bins < 1:
        raise ValueError(f"window_bins = {window_bins!r} is invalid: expected a whole number >= 1")
    window_bins = int(window_bins)
    columns = ["frequency [Hz]", "PSD", "relative PSD", "above floor [dec]", "prominence [dec]"]
    hi = np.inf if f_max is None else float(f_max)
    in_range = (f >= f_min) & (f <= hi)
    if not np.any(in_range) or not np.any(p[in_range] > 0):
        return pd.DataFrame(columns=columns)
    p_max = float(np.max(p[in_range]))
    logp = np.log10(np.maximum(p, np.finfo(float).tiny))
    idx, props = _signal.find_peaks(logp, prominence=0.0, wlen=2 * window_bins + 1)
    prom = props["prominences"]
    floor = np.array([np.log10(max(np.median(p[max(0, k - window_bins):k + window_bins + 1]),
                                   np.finfo(float).tiny)) for k in idx])
    above = logp[idx] - floor if idx.size else np.zeros(0)
    keep = ((idx >= 2) & in_range[idx] & (p[idx] >= relative_height * p_max) & (above >= floor_decades)
            & (prom >= prominence_decades))
    idx, prom, above = idx[keep], prom[keep], above[keep]
    if count is not None:
        order = np.argsort(prom)[::-1][: int(count)]
        idx, prom, above = idx[order], prom[order], above[order]
    df = f[1] - f[0] if f.size > 1 else 0.0
    freqs = []
    for k in idx:
        a, b, c = logp[k - 1], logp[k], logp[k + 1]
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
        freqs.append(f[k] + float(np.clip(shift, -0.5, 0.5)) * df)
    table = pd.DataFrame({"frequency [Hz]": np.asarray(freqs, dtype=float), "PSD": p[idx],
                          "relative PSD": p[idx] / p_max, "above floor [dec]": above,
                          "prominence [dec]": prom}, columns=columns)
    return table.sort_values("frequency [Hz]", ignore_index=True)


def match_peaks(peaks: pd.DataFrame, predicted: Mapping[str, Sequence[float]], tolerance: float) -> pd.DataFrame:
    """Each peak matched to the nearest predicted frequency within ``tolerance`` [Hz].

    predicted: {name: frequencies [Hz]} in order of preference, e.g.
    {"free": ..., "locked": ...}: the first set with a frequency within the
    tolerance of the peak gives the match (its nearest frequency); the later
    sets are tried only when it has none. (Two predictions closer than the
    resolution cannot be told apart by the spectrum, so the preference, not
    a sub-resolution difference, decides.) Adds the columns "nearest
    predicted [Hz]", "predicted mode" (e.g. "free 2": the second free
    frequency) and "Δf [Hz]" (peak − predicted); NaN / "" when no prediction
    lies within the tolerance.
    """
    out = peaks.copy()
    sets = [[(float(x), f"{name} {j + 1}") for j, x in enumerate(np.asarray(fs, dtype=float).ravel())
             if np.isfinite(x)] for name, fs in predicted.items()]
    nearest, mode, delta = [], [], []
    for fp in out["frequency [Hz]"].to_numpy(dtype=float):
        best = None
        for cands in sets:
            c = min(cands, key=lambda c: abs(c[0] - fp), default=None)
            if c is not None and abs(c[0] - fp) <= tolerance:
                best = c
                break
        if best is not None:
            nearest.append(best[0]), mode.append(best[1]), delta.append(fp - best[0])
        else:
            nearest.append(np.nan), mode.append(""), delta.append(np.nan)
    out["nearest predicted [Hz]"] = nearest
    out["predicted mode"] = mode
    out["Δf [Hz]"] = delta
    return out


def natural_frequency_table(arm, q=None, spin: float = 0.0) -> pd.DataFrame:
    """Arm natural frequencies [Hz] at q (default straight), joints locked and free.

    spin [rad/s]: the arm turning rigidly about joint 0 (docs/theory.md §13;
    a negative value marks a divergent mode)."""
    locked = np.asarray(arm.natural_frequencies(q, "locked", spin), dtype=float)
    free = np.asarray(arm.natural_frequencies(q, "free", spin), dtype=float)
    k = max(locked.size, free.size)
    pad = lambda a: np.concatenate([a, np.full(k - a.size, np.nan)])  # noqa: E731
    return pd.DataFrame({"mode": np.arange(1, k + 1), "locked [Hz]": pad(locked), "free [Hz]": pad(free)})


def resonance_table(traj, arm, signal: str = "tip[0]", q=None, count: int | None = None,
                    nperseg: int | None = None, f_min: float | None = None, f_max: float | None = None,
                    tolerance: float | None = None) -> dict[str, Any]:
    """PSD of a trajectory signal, its resonance peaks and the arm's predicted frequencies.

    The PSD is :func:`power_spectral_density` with the segment of
    :func:`welch_segment` (the whole record, one Hann window) unless nperseg
    is given; its true resolution is fs / nperseg. Peaks follow the rule of
    :func:`find_resonance_peaks` over [f_min, f_max]. The predictions are
    ``arm.natural_frequencies`` with the joints free and locked at ``q``
    (default: the final configuration of the trajectory). Matching uses a
    tolerance tied to the resolution: ``tolerance`` [Hz], default
    MATCH_TOLERANCE_BINS = 2 resolution bins (the half-width of the Hann main
    lobe). Each peak is matched to the nearest free frequency within it, else
    to the nearest locked one (:func:`match_peaks`: the joints of a
    torque-driven run are free, so the free frequencies are its modes), and
    each predicted frequency to the nearest peak within it; unmatched
    entries are NaN.

    Returns a dict with "f", "psd", "peaks" (DataFrame, see
    :func:`find_resonance_peaks` and :func:`match_peaks`), "table"
    (DataFrame: mode, locked [Hz], free [Hz], peak near locked [Hz], peak near
    free [Hz]), "resolution" [Hz], "nperseg", "segment_duration" [s], "samples",
    "tolerance" [Hz], "q", "signal", "label", "unit".
    """
    tr = as_trajectory(traj)
    y, label, unit = get_signal(tr, signal, arm)
    fs = _sample_rate(tr.t)
    seg = min(int(nperseg), y.size) if nperseg is not None else welch_segment(y.size)
    f, p = power_spectral_density(y, fs=fs, nperseg=seg)
    resolution = spectral_resolution(fs, seg)
    tol = MATCH_TOLERANCE_BINS * resolution if tolerance is None else float(tolerance)
    if not tol >= 0:
        raise ValueError(f"tolerance = {tolerance!r} is invalid: expected a frequency >= 0 [Hz]")
    q_at = tr.q[-1] if q is None else np.asarray(q, dtype=float)
    table = natural_frequency_table(arm, q_at)
    peaks = find_resonance_peaks(f, p, count=count, f_min=0.0 if f_min is None else f_min, f_max=f_max)
    peaks = match_peaks(peaks, {"free": table["free [Hz]"], "locked": table["locked [Hz]"]}, tol)
    pk = peaks["frequency [Hz]"].to_numpy(dtype=float)
    for which in ("locked", "free"):
        nearest = []
        for ff in table[f"{which} [Hz]"].to_numpy():
            best = np.nan
            if pk.size and np.isfinite(ff):
                k = int(np.argmin(np.abs(pk - ff)))
                if abs(pk[k] - ff) <= tol:
                    best = float(pk[k])
            nearest.append(best)
        table[f"peak near {which} [Hz]"] = nearest
    return {"f": f, "psd": p, "peaks": peaks, "table": table, "resolution": resolution, "nperseg": seg,
            "segment_duration": seg / fs, "samples": int(y.size), "tolerance": tol, "q": q_at, "signal": signal,
            "label": label, "unit": unit}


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
    from .model_file import arm_from_dict, arm_to_dict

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

    Every link gets m modes (m in `modes`, default 1…8); the first `count`
    frequencies (default: 2n, twice the number of links) of
    the straight arm, joints locked or free, are tabulated: one row per m,
    columns "f1 [Hz]" … plus "modes per link". A frequency the model does not
    have yet (m·n < k) is NaN. progress: optional callable(step) after each m.
    """
    modes = list(modes)
    if not modes or any(int(m) < 1 for m in modes):
        raise ValueError(f"modes = {modes}: expected mode counts >= 1")
    variants = [lambda d, m=m: _set_modes(d, int(m)) for m in modes]
    return _frequency_sweep(arm, variants, "modes per link", modes, joints, count, progress)


def _set_modes(d: dict, m: int) -> None:
    for ld in d["links"]:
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


# ---------------------------------------------------------------------------
# Linear state-space model
# ---------------------------------------------------------------------------


def state_space(arm, q=None, tau=None, outputs: str = "state") -> dict[str, np.ndarray]:
    """Linearised model ẋ = A x + B u, y = C x + D u about (q, q̇ = 0, τ).

    x = (q − q0, q̇) (2N), u = τ − τ0 (n) (``arm.linearize``). outputs:
    "state" (C = I), "joints" (hub angles θ) or "tips" (hub angles, then the
    tip deflections w_i(l_i) = Σ_j φ_ij(l_i) δ_ij of docs/theory.md §6, with the
    tip values φ_ij(l_i) of the solved modes).
    Returns {"A", "B", "C", "D", "state_names", "output_names"}.
    """
    A, B = arm.linearize(q=q, tau=tau)
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    N, n = arm.dof, arm.n_links
    names = [f"q[{k}]" for k in range(N)] + [f"qd[{k}]" for k in range(N)]
    if outputs == "state":
        C = np.eye(2 * N)
        out_names = names
    elif outputs == "joints":
        C = np.zeros((n, 2 * N))
        C[:, :n] = np.eye(n)
        out_names = [f"theta[{i}]" for i in range(n)]
    elif outputs == "tips":
        C = np.zeros((2 * n, 2 * N))
        C[:n, :n] = np.eye(n)
        for i in range(n):
            k0 = arm.mode_index(i)
            C[n + i, k0:k0 + arm.mode_count(i)] = np.asarray(arm.modes(i).tip_value)
        out_names = [f"theta[{i}]" for i in range(n)] + [f"tip[{i}]" for i in range(n)]
    else:
        raise ValueError(f"outputs = {outputs!r} is invalid: expected 'state', 'joints' or 'tips'")
    D = np.zeros((C.shape[0], n))
    return {"A": A, "B": B, "C": C, "D": D, "state_names": names, "output_names": out_names}


SENSORS = ("hub_angles", "hub_rates", "tip_deflections", "strain", "end_effector")


def sensor_matrix(arm, sensor: str, q=None, link: int | None = None, x: float | None = None,
                  depth: float | None = None) -> np.ndarray:
    """Output matrix C (rows, 2N) of a sensor in the linear model y = C x, x = (q − q0, q̇)
    of :func:`state_space` (docs/theory.md §13, §15).

    sensor:
      "hub_angles"      θ_i (n rows);
      "hub_rates"       θ̇_i (n rows);
      "tip_deflections" w_i(l_i) = Σ_j φ_ij(l_i) δ_ij (n rows);
      "strain"          bending strain at x [m] from joint ``link`` on the surface at
                        distance depth/2 from the neutral axis (depth [m]: the section
                        dimension in the bending direction): ε = w''(x)·depth/2, with
                        w'' = Σ_j φ_ij''(x) δ_ij (1 row; positive where w'' > 0 stretches
                        the surface on the −y side of the link frame);
      "end_effector"    the end-effector position p_n(l_n) linearised about q:
                        ∂p/∂q = arm.point_jacobian(q, n − 1, l_n) (2 rows, x then y).
    q: configuration (default the straight arm; only "end_effector" depends on it).
    """
    N, n = arm.dof, arm.n_links
    if sensor not in SENSORS:
        raise ValueError(f"sensor = {sensor!r} is invalid: expected one of {', '.join(map(repr, SENSORS))}")
    if sensor == "hub_angles":
        C = np.zeros((n, 2 * N))
        C[:, :n] = np.eye(n)
        return C
    if sensor == "hub_rates":
        C = np.zeros((n, 2 * N))
        C[:, N:N + n] = np.eye(n)
        return C
    if sensor == "tip_deflections":
        C = np.zeros((n, 2 * N))
        for i in range(n):
            k0 = arm.mode_index(i)
            C[i, k0:k0 + arm.mode_count(i)] = np.asarray(arm.modes(i).tip_value)
        return C
    if sensor == "strain":
        if link is None or not isinstance(link, (int, np.integer)) or not 0 <= int(link) < n:
            raise ValueError(f"link = {link!r} is invalid: expected a link index from 0 to {n - 1} for sensor 'strain'")
        length = arm.links[int(link)].length
        if x is None or not np.isfinite(x) or not 0.0 <= float(x) <= length:
            raise ValueError(f"x = {x!r} is invalid: expected a point on link {link}, 0 <= x <= {length:g} m")
        if depth is None or not np.isfinite(depth) or not float(depth) > 0.0:
            raise ValueError(f"depth = {depth!r} is invalid: expected the section depth [m] (> 0) in the bending "
                             "direction")
        C = np.zeros((1, 2 * N))
        m = arm.mode_count(int(link))
        if m:
            k0 = arm.mode_index(int(link))
            curvature = np.asarray(arm.modes(int(link)).shape(np.array([float(x)]), 2))[:, 0]
            C[0, k0:k0 + m] = 0.5 * float(depth) * curvature
        return C
    # end_effector
    qv = np.zeros(N) if q is None else np.asarray(q, dtype=float)
    if qv.shape != (N,):
        raise ValueError(f"q has shape {qv.shape}: expected ({N},)")
    J = np.asarray(arm.point_jacobian(qv, n - 1, arm.links[n - 1].length), dtype=float)
    C = np.zeros((2, 2 * N))
    C[:, :N] = J
    return C


def to_control(ss: Mapping[str, np.ndarray]):
    """A :class:`control.StateSpace` from :func:`state_space` (needs the control package)."""
    try:
        import control
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError("to_control needs the python-control package: pip install 'flexarm[control]'") from err
    return control.StateSpace(ss["A"], ss["B"], ss["C"], ss["D"])


# ---------------------------------------------------------------------------
# Summary statistics and table formatting
# ---------------------------------------------------------------------------


def accuracy_line(traj) -> str | None:
    """One line on a tolerance-driven run's accuracy: the estimate, the method and the steps."""
    est = getattr(traj, "error_estimate", None)
    if not est:
        return None
    worst = max(est, key=est.get)
    meta = traj.metadata
    return (f"# accuracy: estimated error at most {est[worst]:.2g} of the range ({worst}; tolerance "
            f"{meta['tolerance']:g}), {meta['method']} at dt = {meta['dt']:.3g} s, {meta['steps']} steps "
            f"({meta['total_steps']} over {len(meta['run_steps'])} runs with the {meta['error_estimator']} estimate)")


def summary_statistics(traj, arm=None, signals: Sequence[str] | None = None) -> pd.DataFrame:
    """min / max / mean / RMS / final value of each signal of a trajectory.

    signals: names of :func:`get_signal` (default: hub angles, hub velocities,
    torques, and with the arm, tip deflections and the end effector).
    """
    tr = as_trajectory(traj)
    if signals is None:
        n = arm.n_links if arm is not None else (tr.tau.shape[1] if tr.tau is not None else tr.q.shape[1])
        signals = [f"theta[{i}]" for i in range(n)] + [f"theta_dot[{i}]" for i in range(n)]
        if tr.tau is not None:
            signals += [f"tau[{i}]" for i in range(tr.tau.shape[1])]
        if arm is not None:
            signals += [f"tip[{i}]" for i in range(n)] + ["ee_x", "ee_y"]
    rows = []
    for s in signals:
        y, label, unit = get_signal(tr, s, arm)
        rows.append({"signal": s, "unit": unit, "min": float(np.min(y)), "max": float(np.max(y)),
                     "mean": float(np.mean(y)), "rms": float(np.sqrt(np.mean(y * y))), "final": float(y[-1])})
    columns = ["signal", "unit", "min", "max", "mean", "rms", "final"]
    estimate = getattr(traj, "error_estimate", None)
    if estimate:  # a tolerance-driven run: its estimated error per signal (relative to the range)
        names = {"tip": "tip_deflection", "ee_x": "end_effector_x", "ee_y": "end_effector_y"}
        for row in rows:
            base, _, index = row["signal"].partition("[")
            key = names.get(base, base) + ("[" + index if index else "")
            row["error_estimate"] = float(estimate.get(key, np.nan))
        columns.append("error_estimate")
    return pd.DataFrame(rows, columns=columns)


def _fmt(v: Any, digits: int) -> str:
    if isinstance(v, (float, np.floating)):
        if not np.isfinite(v):
            return "—" if np.isnan(v) else str(v)
        return f"{float(v) + 0.0:.{digits}g}"
    return str(v)


def format_table(table: pd.DataFrame, fmt: str = "text", digits: int = 6) -> str:
    """A table as "text" (aligned columns), "markdown", "latex", "csv" or "html"."""
    cols = [str(c) for c in table.columns]
    rows = [[_fmt(v, digits) for v in r] for r in table.itertuples(index=False)]
    if fmt == "csv":
        return table.to_csv(index=False)
    if fmt == "html":
        return table.to_html(index=False, float_format=lambda v: _fmt(v, digits), na_rep="—", border=0)
    if fmt == "markdown":
        esc = lambda s: s.replace("|", r"\|")  # noqa: E731  (a literal | would split the column)
        lines = ["| " + " | ".join(esc(c) for c in cols) + " |", "|" + "|".join("---:" for _ in cols) + "|"]
        lines += ["| " + " | ".join(esc(v) for v in r) + " |" for r in rows]
        return "\n".join(lines) + "\n"
    if fmt == "latex":
        esc = lambda s: (s.replace("\\", r"\textbackslash{}").replace("&", r"\&").replace("%", r"\%")  # noqa: E731
                         .replace("_", r"\_").replace("#", r"\#").replace("—", "--"))
        lines = [r"\begin{tabular}{" + "r" * len(cols) + "}", r"\hline",
                 " & ".join(esc(c) for c in cols) + r" \\", r"\hline"]
        lines += [" & ".join(esc(v) for v in r) + r" \\" for r in rows]
        lines += [r"\hline", r"\end{tabular}"]
        return "\n".join(lines) + "\n"
    if fmt == "text":
        widths = [max(len(c), *(len(r[k]) for r in rows)) if rows else len(c) for k, c in enumerate(cols)]
        lines = ["  ".join(c.rjust(w) for c, w in zip(cols, widths))]
        lines += ["  ".join(v.rjust(w) for v, w in zip(r, widths)) for r in rows]
        return "\n".join(lines) + "\n"
    raise ValueError(f"fmt = {fmt!r} is invalid: expected 'text', 'markdown', 'latex', 'csv' or 'html'")

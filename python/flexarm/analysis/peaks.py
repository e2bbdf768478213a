"""Resonance peaks of a spectrum, matched against the predicted natural frequencies."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import signal as _signal
from .signals import as_trajectory, get_signal
from .spectra import _sample_rate, power_spectral_density, spectral_resolution, welch_segment
from .frequencies import natural_frequency_table
from .._checks import whole_number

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
    if count is not None:
        whole_number("count", count, expected="a whole number of peaks >= 1, or None for all")
    if f_min is None:  # as resonance_table takes it
        f_min = 0.0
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

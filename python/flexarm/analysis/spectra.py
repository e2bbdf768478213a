"""Power spectral densities of sampled signals (Welch) and their resolution."""

from __future__ import annotations


import numbers

import numpy as np
from .._checks import positive_number, whole_number
from scipy import signal as _signal

# ---------------------------------------------------------------------------
# Spectra and resonances
# ---------------------------------------------------------------------------


MIN_SPECTRUM_SAMPLES = 8  # the fewest samples of a record whose spectrum is computed


def _sample_rate(t: np.ndarray) -> float:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < MIN_SPECTRUM_SAMPLES:
        raise ValueError(f"the record has {t.size} samples: a spectrum needs at least {MIN_SPECTRUM_SAMPLES}; "
                         "simulate longer or record more often")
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
    try:
        y = np.asarray(y, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"y = {y!r} is invalid: expected the signal's samples (numbers)") from None
    if not np.all(np.isfinite(y)):
        raise ValueError(f"y has a non-finite sample at {int(np.argmin(np.isfinite(y)))}: a spectrum needs finite "
                         "samples")
    if fs is None:
        if t is None:
            raise ValueError("power_spectral_density: pass the sample times t or the rate fs")
        fs = _sample_rate(t)
        if np.size(t) != y.size:
            raise ValueError(f"t has {np.size(t)} samples and y {y.size}: expected the same number")
    positive_number("fs", fs, "a positive sample rate [Hz]")
    if nperseg is None:
        nperseg = welch_segment(y.size)
    whole_number("nperseg", nperseg, MIN_SPECTRUM_SAMPLES,
                 f"a whole segment length >= {MIN_SPECTRUM_SAMPLES} samples (default: the whole record)")
    if detrend not in ("linear", "constant", False):
        raise ValueError(f"detrend = {detrend!r} is invalid: expected 'linear', 'constant' or False")
    if isinstance(pad, bool) or not isinstance(pad, numbers.Real) or int(pad) != pad or pad < 1:
        raise ValueError(f"pad = {pad!r} is invalid: expected a whole zero-padding factor >= 1")
    nperseg = min(int(nperseg), y.size)
    f, p = _signal.welch(y, fs=fs, window=window, nperseg=nperseg, nfft=int(pad) * nperseg, detrend=detrend)
    return f, p


def spectral_resolution(fs: float, nperseg: int) -> float:
    """The true frequency resolution of a Welch PSD [Hz]: fs / nperseg = 1 / segment duration."""
    return float(fs) / int(nperseg)


#: Defaults of the peak rule of :func:`find_resonance_peaks` (documented there).

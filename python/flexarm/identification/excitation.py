"""Excitation torques for identification: multisines with Schroeder phases.

A multisine puts equal power on chosen harmonics of one period; Schroeder's phases
φ_k = −π k(k−1)/K (Schroeder 1970) keep its crest factor (peak over RMS) low, so that the
most power fits within a torque limit. With several joints each joint gets its own
harmonics (interleaved lines), so the joints' inputs are uncorrelated and their effects can
be told apart.
"""

from __future__ import annotations

import numpy as np

__all__ = ["multisine"]


def multisine(duration: float, rate: float, band: tuple[float, float], torque_limit, periods: int = 1):
    """Multisine joint torques: (times (K+1,), torques (K+1, n)).

    duration [s] of the experiment, rate [Hz] of the samples (K = duration·rate intervals), band
    (f_lo, f_hi) [Hz] with 0 < f_lo < f_hi below the Nyquist frequency rate/2, torque_limit [N m]:
    one value per joint (its length sets n), each joint's peak |τ| equals it. The period is
    duration/periods, so the frequency lines are multiples of periods/duration; each joint gets
    every n-th line in the band. No constant part (mean zero over a period).
    """
    limits = np.atleast_1d(np.asarray(torque_limit, dtype=float))
    if limits.ndim != 1 or not np.all(np.isfinite(limits)) or np.any(limits <= 0):
        raise ValueError(f"torque_limit = {torque_limit!r} is invalid: expected one positive peak torque per joint [N m]")
    if not (np.isfinite(duration) and duration > 0 and np.isfinite(rate) and rate > 0):
        raise ValueError(f"duration = {duration!r} s and rate = {rate!r} Hz must be positive")
    f_lo, f_hi = (float(b) for b in band)
    if not (0 < f_lo < f_hi < rate / 2):
        raise ValueError(f"band = ({f_lo:g}, {f_hi:g}) Hz is invalid: expected 0 < f_lo < f_hi < rate/2 = {rate / 2:g} Hz")
    if int(periods) < 1:
        raise ValueError(f"periods = {periods!r} is invalid: expected an integer >= 1")
    K = int(round(duration * rate))
    t = np.arange(K + 1) / rate
    f0 = periods / duration
    k_all = np.arange(int(np.ceil(f_lo / f0)), int(np.floor(f_hi / f0)) + 1)
    n = limits.size
    if k_all.size < n:
        raise ValueError(f"band ({f_lo:g}, {f_hi:g}) Hz holds {k_all.size} lines of {f0:g} Hz: expected at least "
                         f"one per joint ({n}); widen the band or lengthen the experiment")
    tau = np.zeros((K + 1, n))
    for j in range(n):
        k = k_all[j::n]
        F = k.size
        phase = -np.pi * np.arange(1, F + 1) * np.arange(0, F) / F
        u = np.sin(2 * np.pi * f0 * np.outer(t, k) + phase).sum(axis=1)
        tau[:, j] = limits[j] * u / np.max(np.abs(u))
    return t, tau

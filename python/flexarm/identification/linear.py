"""Linear least squares on the regressor (docs/theory.md §17), with filtered derivatives.

Usable when every generalised coordinate is observable from the sensors: every joint angle
(and every elastic joint's motor angle q_m) measured and, for every flexible link, at least as many independent linear sensors (tip
deflections, strains) as it has modes. The modal coordinates are then the weighted
least-squares solution of the sensor equations for the arm's current basis; q̇ and q̈ are
derivatives of q low-passed by a zero-phase Butterworth filter (cutoff just above the band the
torques excite), and the torques get the same filter (the two sides of Y π = B τ filtered alike). The unknowns solve
    Y_free π_free = B τ − Y_fixed π_fixed
over the (decimated) samples, each row weighted by the inverse residual scatter of its
coordinate (two passes). The standard deviations assume independent rows: the filtering
correlates neighbouring samples, so they are indicative; output error gives the final ones.
"""

from __future__ import annotations

import numpy as np

from .data import Measurements, _linear_rows, _parse_signal

__all__ = ["observable_coordinates", "reconstruct_coordinates", "linear_fit"]


def observable_coordinates(arm, data: Measurements) -> str | None:
    """None when q can be reconstructed from the linear sensors, else the reason why not."""
    for i in range(arm.n_links):
        if f"theta[{i}]" not in data.signals:
            return f"joint angle theta[{i}] is not measured"
    for i in arm.elastic_joints:
        if f"q_m[{i}]" not in data.signals:
            return f"motor angle q_m[{i}] of elastic joint {i} is not measured"
    for i in range(arm.n_links):
        m = arm.mode_count(i)
        if m == 0:
            continue
        rows = [_linear_rows(arm, s)[1] for s in data.signals
                if _parse_signal(s)[0] in ("tip", "strain") and _parse_signal(s)[1] == i]
        if len(rows) < m or np.linalg.matrix_rank(np.array(rows), tol=1e-8 * max(np.abs(rows).max(), 1e-300)) < m:
            return (f"link {i} has {m} modes but {len(rows)} independent deflection/strain sensors "
                    f"(need {m} to observe its modal coordinates)")
    return None


def reconstruct_coordinates(arm, data: Measurements) -> np.ndarray:
    """q (K+1, N) from the sensors: θ and the motor angles q_m measured, δ of each link by weighted
    least squares."""
    N, n = arm.dof, arm.n_links
    q = np.zeros((data.times.size, N))
    for i in arm.elastic_joints:
        q[:, arm.motor_index(i)] = data.signals[f"q_m[{i}]"]
    for i in range(n):
        q[:, i] = data.signals[f"theta[{i}]"]
        m = arm.mode_count(i)
        if m == 0:
            continue
        names = [s for s in data.signals if _parse_signal(s)[0] in ("tip", "strain") and _parse_signal(s)[1] == i]
        C = np.array([_linear_rows(arm, s)[1] / data.noise[s] for s in names])
        Yv = np.column_stack([data.signals[s] / data.noise[s] for s in names])
        k0 = arm.mode_index(i)
        q[:, k0:k0 + m] = np.linalg.lstsq(C, Yv.T, rcond=None)[0].T
    return q


def _cutoff(arm, data: Measurements, cutoff: float | None) -> float:
    """Low-pass cutoff [Hz]: given, or 1.5 times the highest natural frequency of the arm (joints
    free, straight) inside the band the torques excite (99.9 % of their power), or that band's top
    when no mode lies in it. Above the excited modes the response falls off and the filtered
    derivatives would be mostly noise, which biases the equation error (errors in variables)."""
    fs = 1.0 / data.dt
    if cutoff is None:
        tau = data.torques - data.torques.mean(axis=0)
        P = np.sum(np.abs(np.fft.rfft(tau, axis=0)) ** 2, axis=1)
        f = np.fft.rfftfreq(tau.shape[0], data.dt)
        c = np.cumsum(P) / max(P.sum(), 1e-300)
        top = float(f[min(np.searchsorted(c, 0.999), f.size - 1)])
        modes = np.asarray(arm.natural_frequencies(joints="free")) if arm.dof > arm.n_links else np.zeros(0)
        inside = modes[(modes > 0) & (modes <= top)]
        cutoff = 1.5 * float(inside.max()) if inside.size else top
    if not (np.isfinite(cutoff) and 0 < cutoff < 0.5 * fs):
        raise ValueError(f"cutoff = {cutoff!r} Hz is invalid: expected 0 < cutoff < half the sample rate ({0.5 * fs:g} Hz)")
    return min(cutoff, 0.4 * fs)


def linear_fit(arm, data: Measurements, index: list[int], cutoff: float | None = None, max_rows: int = 4000):
    """One weighted least-squares solve at the arm's basis.

    index: positions in π of the unknowns. Returns (values, covariance, info) with values in π
    units relative to `arm` (scales relative to its ρ, EI).
    """
    from scipy.signal import butter, sosfiltfilt

    N, n = arm.dof, arm.n_links
    inputs = [int(arm.input_index(i)) for i in range(n)]
    dt = data.dt
    q = reconstruct_coordinates(arm, data)
    fc = _cutoff(arm, data, cutoff)
    sos = butter(4, fc, fs=1.0 / dt, output="sos")
    pad = min(q.shape[0] - 1, int(3 / (fc * dt)))
    qf = sosfiltfilt(sos, q, axis=0, padlen=pad)
    qd = np.gradient(qf, dt, axis=0, edge_order=2)
    qdd = np.gradient(qd, dt, axis=0, edge_order=2)
    # torque row k acts over [t_k, t_k+1), so the held signal's samples sit half an interval late:
    # at t_k it is the mean of rows k−1 and k; then the same low-pass as q (both sides alike).
    tau = data.torques.copy()
    tau[1:] = 0.5 * (data.torques[1:] + data.torques[:-1])
    tau = sosfiltfilt(sos, tau, axis=0, padlen=pad)
    w = max(2, int(round(1.0 / (fc * dt))))  # edge samples left out (filter transients)
    keep = np.arange(w, q.shape[0] - w)
    step = max(1, keep.size // max(1, max_rows // N))
    keep = keep[::step]
    pi = np.asarray(arm.parameters(), dtype=float)
    fixed = np.ones(pi.size, bool)
    fixed[index] = False
    A_rows, b_rows = [], []
    for k in keep:
        Y = arm.regressor(qf[k], qd[k], qdd[k])[0]
        rhs = np.zeros(N)
        rhs[inputs] = tau[k]  # B τ: an elastic joint's torque acts on its motor coordinate
        A_rows.append(Y[:, index])
        b_rows.append(rhs - Y[:, fixed] @ pi[fixed])
    A = np.vstack(A_rows)
    b = np.concatenate(b_rows)
    coord = np.tile(np.arange(N), keep.size)
    weight = np.ones(A.shape[0])
    for _ in range(2):
        sol = np.linalg.lstsq(A * weight[:, None], b * weight, rcond=None)[0]
        r = b - A @ sol
        for c in range(N):
            s = np.sqrt(np.mean(r[coord == c] ** 2))
            weight[coord == c] = 1.0 / max(s, 1e-300)
    Aw = A * weight[:, None]
    rw = (b - A @ sol) * weight
    dof = max(1, A.shape[0] - len(index))
    s2 = float(rw @ rw) / dof
    cov = s2 * np.linalg.pinv(Aw.T @ Aw)
    return sol, cov, {"rows": A.shape[0], "cutoff_hz": fc, "reduced_chi2": s2, "regressor": Aw}

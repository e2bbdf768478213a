"""A state estimator for sampled controllers: the extended Kalman filter on the arm's model
(docs/optimal_control.md). Modal coordinates are not measured on a real arm; the filter recovers
the full state x = (q, q̇) from linear outputs y = C x + v (hub angles, strain: ``sensor_matrix``).

Prediction over one sample dt with the held torque: x⁻ = Φ(x̂, u) (``substeps`` RK4 steps, the C++
rollout) and P⁻ = A P Aᵀ + W with A = ∂Φ/∂x exact (docs/theory.md §14); correction with the
measurement: K = P⁻Cᵀ(C P⁻ Cᵀ + V)⁻¹, x̂ = x⁻ + K (y − C x⁻), P = (I − KC) P⁻ (I − KC)ᵀ + K V Kᵀ.
"""

from __future__ import annotations

import math

import numpy as np

from ._common import check_arm, positive_float, positive_int, rk4_stable_step


def _covariance(name, value, size):
    try:
        W = np.asarray(value, dtype=float)
        if W.ndim <= 1:
            W = np.diag(np.broadcast_to(W, (size,)))
    except (TypeError, ValueError):
        W = None
    if W is None or W.shape != (size, size) or not np.all(np.isfinite(W)) or \
            np.min(np.linalg.eigvalsh(0.5 * (W + W.T))) < -1e-15:
        raise ValueError(f"{name} is invalid: expected {size} variances >= 0 or a ({size}, {size}) positive "
                         "semidefinite covariance")
    return 0.5 * (W + W.T)


def _vector(name, value, size, what):
    """A finite vector of `size` entries (one number when size is 1)."""
    try:
        v = np.asarray(value, dtype=float).reshape(-1).copy()
    except (TypeError, ValueError):
        v = None
    if v is None or v.shape != (size,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} = {value!r} is invalid: expected {size} finite numbers, {what}")
    return v


class EKF:
    """Extended Kalman filter on the arm's model, sampled at dt [s] with the torque held.

    C: (p, 2N) output matrix (e.g. ``np.vstack([fa.sensor_matrix(arm, "hub_angles"), ...])``).
    process_noise W (2N variances or a matrix, per sample), measurement_noise V (p or a matrix).
    x0, P0: the initial estimate and its covariance (default the straight arm at rest, 1e-4 I).
    ``update(y, u)``: the estimate after the measurement y (p) of the sample, u the torque held over
    the previous sample (None on the first call: no prediction). ``x`` and ``P``: the current estimate.
    """

    def __init__(self, arm, dt: float, C, process_noise, measurement_noise, x0=None, P0=None,
                 substeps: int | None = None):
        check_arm(arm)
        self.arm, self.dt = arm, positive_float("dt", dt)
        nx = 2 * arm.dof
        C = np.atleast_2d(np.asarray(C, dtype=float))
        if C.ndim != 2 or C.shape[1] != nx or not np.all(np.isfinite(C)):
            raise ValueError(f"C has shape {C.shape}, expected (outputs, 2N = {nx}) finite entries")
        self.C = C
        self.W = _covariance("process_noise", process_noise, nx)
        self.V = _covariance("measurement_noise", measurement_noise, C.shape[0])
        self.x = np.zeros(nx) if x0 is None else _vector("x0", x0, nx, "the initial state estimate (q, q̇)")
        self.P = 1e-4 * np.eye(nx) if P0 is None else _covariance("P0", P0, nx)
        stable = rk4_stable_step(arm)
        self.m = int(math.ceil(self.dt / (0.5 * stable))) if substeps is None else positive_int("substeps", substeps)

    def predict(self, u):
        u = _vector("u", u, self.arm.n_links, "the joint torques held over the previous sample [N m]")
        states, A, _ = self.arm.rollout(self.x, u[None, :], self.dt, "rk4", self.m, True, False)
        self.x = states[-1]
        self.P = A @ self.P @ A.T + self.W

    def update(self, y, u=None) -> np.ndarray:
        y = np.asarray(y, dtype=float).ravel()
        if y.shape != (self.C.shape[0],) or not np.all(np.isfinite(y)):
            raise ValueError(f"y has shape {y.shape} or is not finite: expected {self.C.shape[0]} measurements")
        if u is not None:
            self.predict(u)
        C, P = self.C, self.P
        S = C @ P @ C.T + self.V
        try:
            K = np.linalg.solve(S, C @ P).T
        except np.linalg.LinAlgError:
            raise ValueError("the innovation covariance C P Cᵀ + V is singular: give measurement_noise positive "
                             "variances (or P0 and process_noise that make every output uncertain)") from None
        self.x = self.x + K @ (y - C @ self.x)
        IKC = np.eye(P.shape[0]) - K @ C
        self.P = IKC @ P @ IKC.T + K @ self.V @ K.T
        return self.x.copy()

"""Output error: simulate the experiment with candidate parameters and compare the signals.

Every candidate π builds its own arm (modes recomputed: the basis follows the parameters) and
simulates the measured torques (held over each sample interval) with the RK4 rollout at a fixed
number of substeps chosen once from the starting arm, so the simulated signals are a smooth
function of π. The residuals (simulated − measured)/σ of every signal and sample are minimised by
scipy.optimize.least_squares (trust region reflective, bounds keeping scales positive and masses,
inertias and damping non-negative). Sensitivities: central differences of the whole simulation
with steps of 1e-5 of each parameter's scale — accurate to about 1e-9 relative, since the rollout
is a smooth map at fixed substeps — recomputing the modes at every perturbed π as well.
"""

from __future__ import annotations

import numpy as np

from .data import Measurements, predict_signals
from .parameters import arm_with_parameters

__all__ = ["Experiment", "choose_substeps", "initial_state"]


def choose_substeps(arm, dt: float, phase: float = 0.5) -> int:
    """Substeps per sample interval so that ω_max · dt/substeps ≤ phase (RK4 accurate, not just stable)."""
    return max(1, int(np.ceil(arm.max_angular_frequency * dt / phase)))


def initial_state(arm, data: Measurements | None, theta=None) -> np.ndarray:
    """(q, q̇) at the first sample: data.initial_state, or at rest with the joint angles `theta`
    (default: the first sample of the measured ones) and the modal coordinates at their static
    deflection under gravity (Newton on K δ + G_δ = 0); an elastic joint's motor angle holds its
    link through the spring (q_m = θ without gravity)."""
    N, n = arm.dof, arm.n_links
    if data is not None and data.initial_state is not None:
        return np.asarray(data.initial_state, dtype=float)
    q = np.zeros(N)
    for i in range(n):
        name = f"theta[{i}]"
        if theta is not None:
            q[i] = theta[i]
        elif name not in data.signals:
            raise ValueError(f"{name} is not measured: give Measurements.initial_state (q, q̇ at the first sample)")
        else:
            q[i] = data.signals[name][0]
    elastic = [int(i) for i in arm.elastic_joints]
    for i in elastic:  # the motor at the link's angle (spring unstretched) ...
        q[arm.motor_index(i)] = q[i]
    if N > n and np.any(arm.gravity):
        # ... and under gravity δ and q_m at rest: the modal rows and the elastic joints' link rows
        # (the spring holds the link, docs/theory.md §21) vanish
        rows = list(range(n, int(arm.link_dof))) + elastic
        z = np.zeros(N)
        for _ in range(20):
            f = arm.inverse_dynamics(q, z, z)[rows]
            J = arm.inverse_dynamics_derivatives(q, z, z)[0][np.ix_(rows, range(n, N))]
            step = np.linalg.solve(J, f)
            q[n:] -= step
            if np.max(np.abs(step)) < 1e-15 * max(1.0, np.max(np.abs(q[n:]))):
                break
    return np.concatenate([q, np.zeros(N)])


class Experiment:
    """The residual function of one data set for a chosen list of π names relative to `arm`.

    Unless the data give the initial state, the initial joint angles are fitted too (nuisance
    parameters after the physical ones, offsets from the first measured sample): a noisy first
    sample would otherwise offset every simulated angle for the whole run.
    """

    def __init__(self, arm, data: Measurements, names: list[str], substeps: int | None = None):
        self.arm0 = arm
        self.data = data
        self.names = list(names)
        self.signals = list(data.signals)
        self.sigma = np.array([data.noise[s] for s in self.signals])
        self.measured = np.concatenate([data.signals[s] for s in self.signals])
        self.weights = np.repeat(1.0 / self.sigma, data.times.size)
        self.substeps = substeps if substeps is not None else choose_substeps(arm, data.dt)
        self.evaluations = 0
        self._last = (None, None)  # (values, residuals) of the last evaluation
        self._jac = None  # (values, Jacobian) of the last Jacobian
        self.p = len(self.names)
        self.extra = 0 if data.initial_state is not None else arm.n_links
        self.theta0 = None
        if self.extra:
            self.theta0 = np.array([data.signals[f"theta[{i}]"][0] if f"theta[{i}]" in data.signals else 0.0
                                    for i in range(arm.n_links)])

    def arm(self, values) -> object:
        return arm_with_parameters(self.arm0, dict(zip(self.names, values[:self.p])))

    def simulate(self, arm, offsets=None) -> dict[str, np.ndarray]:
        theta = None
        if self.extra:
            theta = self.theta0 + (np.zeros(self.extra) if offsets is None else offsets)
        x0 = initial_state(arm, self.data, theta)
        states = arm.rollout(x0, self.data.torques[:-1], self.data.dt, method="rk4", substeps=self.substeps,
                             sensitivities=False, check_stability=False)
        if not np.all(np.isfinite(states)):
            raise FloatingPointError("the simulation diverged")
        self.evaluations += 1
        return predict_signals(arm, states, self.data.torques, self.signals)

    def residuals(self, values) -> np.ndarray:
        """(simulated − measured)/σ, every signal's samples in turn (the last one is remembered)."""
        values = np.asarray(values, dtype=float)
        if self._last[0] is not None and np.array_equal(self._last[0], values):
            return self._last[1]
        try:
            pred = self.simulate(self.arm(values), values[self.p:])
            r = (np.concatenate([pred[s] for s in self.signals]) - self.measured) * self.weights
        except FloatingPointError:
            r = np.full(self.measured.size, 1e6)
        self._last = (values.copy(), r)
        return r

    def jacobian(self, values, scales) -> np.ndarray:
        """∂residuals/∂values by central differences of the whole simulation (modes recomputed)."""
        values = np.asarray(values, dtype=float)
        if self._jac is not None and np.array_equal(self._jac[0], values):
            return self._jac[1]
        base = self._last
        cols = []
        for k in range(values.size):
            h = 1e-5 * scales[k]
            up, dn = values.copy(), values.copy()
            up[k] += h
            dn[k] -= h
            if dn[k] < 0 and values[k] >= 0:  # stay in the valid domain: one-sided second-order
                up2 = values.copy()
                up2[k] += 2 * h
                cols.append((-3 * self.residuals(values) + 4 * self.residuals(up) - self.residuals(up2)) / (2 * h))
            else:
                cols.append((self.residuals(up) - self.residuals(dn)) / (2 * h))
        self._last = base
        self._jac = (values.copy(), np.column_stack(cols))
        return self._jac[1]

    def start(self, start, scales, lower) -> np.ndarray:
        """The starting point inside the bounds (as least_squares needs it)."""
        return np.maximum(np.asarray(start, dtype=float), lower + 1e-12 * scales)

    def fit(self, start, scales, lower, max_nfev: int = 30):
        from scipy.optimize import least_squares

        start = self.start(start, scales, lower)
        sol = least_squares(self.residuals, start, jac=lambda v: self.jacobian(v, scales), bounds=(lower, np.inf),
                            x_scale=scales, method="trf", max_nfev=max_nfev, xtol=1e-8, ftol=1e-10, gtol=1e-10)
        return sol

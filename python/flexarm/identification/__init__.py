"""Parameter identification: the regressor form and fits with uncertainty (docs/identification.md).

- :func:`identify` fits chosen entries of π (docs/theory.md §17) to measured time series;
- :class:`Measurements` holds them (times, torques, signals with noise levels; CSV I/O);
- :func:`multisine` makes excitation torques;
- :func:`base_parameters`, :func:`stacked_regressor`, :func:`zero_columns`,
  :func:`arm_with_parameters` work with the regressor ``Arm.regressor`` itself.
"""

from __future__ import annotations

import warnings

import numpy as np

from .. import _core
from .data import Measurements, predict_signals, read_csv, signal_names, write_csv
from .excitation import multisine
from .linear import linear_fit, observable_coordinates
from .output_error import Experiment, choose_substeps, initial_state
from .parameters import (BaseParameters, arm_with_parameters, base_parameters, check_parameter_names,
                         damping_ratios, parameter_names, stacked_regressor, zero_columns)
from .result import IdentifiabilityWarning, IdentificationResult
from .._checks import positive_number, whole_number

__all__ = [
    "identify", "IdentificationResult", "IdentifiabilityWarning", "Measurements", "read_csv", "write_csv",
    "signal_names", "predict_signals", "multisine", "base_parameters", "BaseParameters", "stacked_regressor",
    "zero_columns", "arm_with_parameters", "parameter_names", "damping_ratios", "simulate_measurements",
]

METHODS = ("auto", "linear", "output-error")


def _scales_and_bounds(arm, names, start):
    """Typical size of each parameter (for step sizes and scaling) and its lower bound."""
    total_mass = sum(l.mass_per_length * l.length for l in arm.links) + sum(h.mass for h in arm.hubs) + arm.payload.mass
    reach = sum(l.length for l in arm.links)
    flexible = [arm.modes(i).omega[0] for i in range(arm.n_links) if arm.mode_count(i)]
    w1 = min(flexible) if flexible else 1.0
    scales, lower = [], []
    for name, v in zip(names, start):
        if name.endswith("_scale"):
            s, lo = 1.0, 1e-3
        elif ".modal_damping" in name:
            s, lo = 0.02 * w1, 0.0
        elif name.endswith(".mass"):
            s, lo = 0.1 * total_mass, 0.0
        elif name.endswith(".inertia"):
            s, lo = 0.01 * total_mass * reach ** 2, 0.0
        elif name.endswith(".stiffness"):  # an elastic joint's k (> 0)
            s, lo = 0.01 * total_mass * reach ** 2 * w1 ** 2, 1e-12
        elif name.endswith(".reflected_inertia"):  # J_m r² (> 0)
            s, lo = 0.01 * total_mass * reach ** 2, 1e-15
        else:  # friction, joint damping, motor friction
            s, lo = 0.01 * total_mass * reach ** 2 * w1, 0.0
        scales.append(max(abs(v), s) if v != 0 else s)
        lower.append(lo)
    return np.array(scales), np.array(lower)


def _relative_to(arm_k, names, values_abs, rel):
    """Absolute values from π relative to arm_k (whose scales are the current absolute scales)."""
    out = np.array(values_abs, dtype=float)
    for a, name in enumerate(names):
        out[a] = values_abs[a] * rel[a] if name.endswith("_scale") else rel[a]
    return out


def _linear_stage(arm, data, names, index, start, lower, cutoff, max_iterations, stages):
    """Linear least squares at the arm's basis, the basis recomputed from the result, repeated until
    π changes less than its σ. Returns (values, covariance, problem): problem is None, or the reason
    the values cannot be used (non-physical: noise in the regressor biases the equation error)."""
    values = np.array(start, dtype=float)
    cov = None
    for it in range(max_iterations):
        arm_k = arm_with_parameters(arm, dict(zip(names, values)))
        rel, cov_rel, info = linear_fit(arm_k, data, index, cutoff)
        new = _relative_to(arm_k, names, values, rel)
        J = np.diag([values[a] if n.endswith("_scale") else 1.0 for a, n in enumerate(names)])
        cov = J @ cov_rel @ J
        std = np.sqrt(np.diag(cov))
        stages.append({"stage": "linear", "iteration": it, "values": new.copy(), "std": std.copy(),
                       "rows": info["rows"], "cutoff_hz": info["cutoff_hz"]})
        bad = [f"{n} = {v:.4g}" for n, v, lo in zip(names, new, lower) if not (np.isfinite(v) and v >= lo)]
        if bad:
            return values, cov, ("the linear (equation-error) fit gave non-physical values " + ", ".join(bad) +
                                 ": the regressor is too noisy (see docs/identification.md)")
        change = np.abs(new - values)
        values = new
        if np.all(change < std):
            break
    return values, cov, None


def _warnings(names, values, std, corr, threshold: float = 0.99):
    out = []
    p = len(names)
    for a in range(p):
        for b in range(a + 1, p):
            if abs(corr[a, b]) > threshold:
                out.append(f"the data cannot separate {names[a]} and {names[b]} (correlation {corr[a, b]:+.4f}): "
                           "fix one of them or add an experiment that moves them differently")
        if std[a] > abs(values[a]):
            out.append(f"{names[a]} is not determined by the data: σ = {std[a]:.3g} exceeds its value {values[a]:.3g}")
    return out


def _fit_quality(data, predicted, dof_fitted):
    fit = {}
    chi2 = 0.0
    m = 0
    for s, meas in data.signals.items():
        r = meas - predicted[s]
        rng = float(np.ptp(meas)) or 1.0
        fit[s] = {"rms/noise": float(np.sqrt(np.mean(r ** 2)) / data.noise[s]),
                  "nrmse": float(np.sqrt(np.mean(r ** 2)) / rng),
                  "r2": float(1 - np.var(r) / max(np.var(meas), 1e-300))}
        chi2 += float(np.sum((r / data.noise[s]) ** 2))
        m += r.size
    fit["reduced_chi2"] = chi2 / max(1, m - dof_fitted)
    return fit


def identify(arm, data: Measurements, params, method: str = "auto", start=None, cutoff: float | None = None,
             substeps: int | None = None, max_iterations: int = 8, max_nfev: int = 30) -> IdentificationResult:
    """Fit the π entries `params` of `arm` to the measured `data` (docs/identification.md).

    arm: the model with its current (nominal) parameters, which also fix every entry not fitted;
    data: :class:`Measurements`; params: names from ``arm.parameter_names()`` (scales relative to
    this arm's ρ, EI; modal damping as c = 2ζω [1/s]; hub and payload values in SI units).
    method: 'linear' (least squares on the regressor with filtered derivatives; needs every
    coordinate observable: all joint angles and per flexible link as many tip/strain sensors as
    modes; the basis is recomputed and the solve repeated until π changes less than its σ),
    'output-error' (simulate and compare, nonlinear least squares, modes recomputed at every
    iterate) or 'auto' (the linear fit, when possible, as the output error's start).
    start: starting values (default the arm's own); cutoff: low-pass cutoff [Hz] of the linear
    method's derivatives (default just above the band the torques excite); substeps: RK4 steps per sample
    interval of the output error (default: ω_max·h ≤ 0.5 for the starting arm).
    Raises ValueError naming bad data, unknown names or a parameter the data cannot see; issues
    IdentifiabilityWarning for parameters the data cannot separate.
    """
    if method not in METHODS:
        raise ValueError(f"method = {method!r} is invalid: expected one of {', '.join(METHODS)}")
    if not isinstance(arm, _core.Arm):
        raise TypeError(f"arm is a {type(arm).__name__}: expected the flexarm.Arm whose parameters are fitted")
    positive_number("cutoff", cutoff, "a positive low-pass cutoff [Hz], or None for the default (just above "
                    "the band the torques excite)", allow_none=True)
    if substeps is not None:
        whole_number("substeps", substeps)
    whole_number("max_iterations", max_iterations)
    whole_number("max_nfev", max_nfev)
    if not isinstance(data, Measurements):
        raise TypeError("data must be a flexarm.identification.Measurements")
    data.validate(arm)
    names = list([params] if isinstance(params, str) else params)
    index = check_parameter_names(arm, names)
    invisible = sorted(set(names) & set(zero_columns(arm)))
    if invisible:
        raise ValueError(f"{', '.join(invisible)} never enter(s) the equations of motion (the regressor's column is "
                         "identically zero, e.g. hub 0's mass on the fixed base): no data can identify it; remove it "
                         "from params")
    pi = np.asarray(arm.parameters(), dtype=float)
    start = pi[index].copy() if start is None else np.asarray(start, dtype=float)
    if start.shape != (len(names),) or not np.all(np.isfinite(start)):
        raise ValueError(f"start has shape {start.shape}: expected ({len(names)},) finite values, one per parameter")
    scales, lower = _scales_and_bounds(arm, names, start)
    stages: list[dict] = []
    why_not = observable_coordinates(arm, data)
    if method == "linear" and why_not:
        raise ValueError(f"method 'linear' needs every coordinate observable, but {why_not}; use 'output-error'")
    values, cov = start, None
    if method in ("auto", "linear") and not why_not:
        lin_values, lin_cov, problem = _linear_stage(arm, data, names, index, start, lower, cutoff, max_iterations,
                                                     stages)
        if problem is None:
            values, cov = lin_values, lin_cov
        elif method == "linear":
            raise ValueError(problem + "; use method 'output-error'")
        else:
            stages[-1]["rejected"] = problem
    exp = Experiment(arm, data, names, substeps)
    J = None
    offsets = None
    if method in ("auto", "output-error"):
        theta_scale = max([data.noise.get(f"theta[{i}]", 1e-3) for i in range(arm.n_links)])
        full_scales = np.concatenate([scales, np.full(exp.extra, theta_scale)])
        full_lower = np.concatenate([lower, np.full(exp.extra, -np.inf)])
        full = exp.start(np.concatenate([values, np.zeros(exp.extra)]), full_scales, full_lower)
        J0 = exp.jacobian(full, full_scales)[:, :len(names)]
        seen = np.linalg.norm(J0, axis=0) * scales
        blind = [names[a] for a in range(len(names)) if not seen[a] > 1.0]
        if blind:
            raise ValueError(f"the data cannot see {', '.join(blind)}: changing it by its whole size changes the "
                             "measured signals by less than their noise; remove it from params or measure a signal "
                             "it moves")
        sol = exp.fit(full, full_scales, full_lower, max_nfev=max_nfev)
        values, offsets, J = sol.x[:len(names)], sol.x[len(names):], sol.jac
        chi2_red = 2 * sol.cost / max(1, sol.fun.size - sol.x.size)
        cov = (chi2_red * np.linalg.pinv(J.T @ J))[:len(names), :len(names)]
        stages.append({"stage": "output-error", "values": values.copy(), "nfev": sol.nfev, "status": sol.message,
                       "simulations": exp.evaluations, "substeps": exp.substeps})
    fitted = arm_with_parameters(arm, dict(zip(names, values)))
    predicted = exp.simulate(fitted, offsets)
    residuals = {s: data.signals[s] - predicted[s] for s in data.signals}
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    corr = np.nan_to_num(corr)
    messages = _warnings(names, values, std, corr)
    for w in messages:
        warnings.warn(w, IdentifiabilityWarning, stacklevel=2)
    zeta = {}
    for a, name in enumerate(names):
        if ".modal_damping[" in name:
            i = int(name[name.index("[") + 1:name.index("]")])
            j = int(name[name.rindex("[") + 1:-1])
            om = float(fitted.modes(i).omega[j])
            zeta[name] = (values[a] / (2 * om), std[a] / (2 * om))
    return IdentificationResult(names, values, std, corr, cov, start, "output-error" if J is not None else "linear",
                                fitted, residuals, predicted, _fit_quality(data, predicted, len(names)), messages,
                                zeta, stages)


def simulate_measurements(arm, times, torques, signals, noise, seed=None, substeps: int | None = None,
                          initial=None) -> Measurements:
    """Synthetic data: simulate `arm` under torques (K+1, n) held over each sample interval, record the
    signals, add Gaussian noise of standard deviation noise[name] (seeded by `seed`; 0 gives the
    noise-free signal, e.g. to set noise levels from the signals' ranges — such data need noise
    levels > 0 before they can be fitted)."""
    times = np.asarray(times, dtype=float)
    torques = np.atleast_2d(np.asarray(torques, dtype=float))
    if torques.shape[0] != times.size and torques.shape[1] == times.size:
        torques = torques.T
    if substeps is not None:
        whole_number("substeps", substeps)
    for s in signals:
        if s not in noise or not (np.isfinite(noise[s]) and noise[s] >= 0):
            raise ValueError(f"noise[{s!r}] = {noise.get(s)!r} is invalid: expected a standard deviation >= 0")
    clean = Measurements(times, torques, {s: np.zeros(times.size) for s in signals},
                         {s: 1.0 for s in signals}, initial_state=initial)
    clean.validate(arm)
    dt = float(times[1] - times[0])
    x0 = initial_state(arm, None, np.zeros(arm.n_links)) if initial is None else np.asarray(initial, dtype=float)
    states = arm.rollout(x0, torques[:-1], dt, method="rk4",
                         substeps=substeps if substeps is not None else choose_substeps(arm, dt, 0.25),
                         sensitivities=False)
    pred = predict_signals(arm, states, torques, signals)
    rng = np.random.default_rng(seed)
    noisy = {s: pred[s] + (rng.normal(0.0, noise[s], times.size) if noise[s] > 0 else 0.0) for s in signals}
    return Measurements(times, torques, noisy, dict(noise), initial_state=initial,
                        meta={"true_states": states})

"""The result of an identification: values, uncertainty, residuals, fit quality, the fitted arm."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["IdentificationResult", "IdentifiabilityWarning"]


class IdentifiabilityWarning(UserWarning):
    """The data cannot separate some parameters (strong correlation or σ larger than the value)."""


@dataclass
class IdentificationResult:
    """names: the fitted π entries; values, std: estimates and standard deviations (π units:
    scales relative to the starting arm's ρ and EI, c = 2ζω in 1/s, hub and payload values in SI);
    correlation, covariance (p, p); initial: the starting values; method: 'linear' or
    'output-error'; arm: the fitted Arm (modes recomputed for the fitted values); residuals:
    {signal: measured − predicted by that arm}; fit: per signal {'rms/noise', 'nrmse', 'r2'} plus
    'reduced_chi2'; warnings: texts (also issued as IdentifiabilityWarning); damping_ratios:
    {name: (ζ, σ_ζ)} of the fitted modal damping coefficients; stages: what each stage gave
    (linear least squares per basis iteration, output error)."""

    names: list[str]
    values: np.ndarray
    std: np.ndarray
    correlation: np.ndarray
    covariance: np.ndarray
    initial: np.ndarray
    method: str
    arm: object
    residuals: dict[str, np.ndarray]
    predicted: dict[str, np.ndarray]
    fit: dict
    warnings: list[str] = field(default_factory=list)
    damping_ratios: dict[str, tuple[float, float]] = field(default_factory=dict)
    stages: list[dict] = field(default_factory=list)

    def __getitem__(self, name: str) -> float:
        return float(self.values[self.names.index(name)])

    def sigma(self, name: str) -> float:
        return float(self.std[self.names.index(name)])

    def table(self, level: float = 0.95):
        """pandas DataFrame: parameter, initial, value, std, relative std, confidence interval at `level`."""
        import pandas as pd
        from scipy.stats import norm

        z = float(norm.ppf(0.5 + level / 2))
        return pd.DataFrame({
            "parameter": self.names,
            "initial": self.initial,
            "value": self.values,
            "std": self.std,
            "rel_std": self.std / np.maximum(np.abs(self.values), 1e-300),
            f"ci{int(round(level * 100))}_low": self.values - z * self.std,
            f"ci{int(round(level * 100))}_high": self.values + z * self.std,
        })

    def summary(self) -> str:
        """A text table of the fit (values with 95 % intervals, fit quality, warnings)."""
        lines = [f"identification ({self.method}), reduced chi2 = {self.fit['reduced_chi2']:.4g}"]
        for row in self.table().itertuples(index=False):
            lines.append(f"  {row[0]:<32s} {row[2]: .6g} ± {row[3]:.2g}  (95 %: {row[5]:.6g} … {row[6]:.6g}; "
                         f"start {row[1]:.6g})")
        for name, (z, s) in self.damping_ratios.items():
            lines.append(f"  ζ of {name:<25s} {z:.4g} ± {s:.2g}")
        for s, q in self.fit.items():
            if isinstance(q, dict):
                lines.append(f"  {s:<20s} rms/noise {q['rms/noise']:.3g}, nrmse {q['nrmse']:.3g}, R² {q['r2']:.6f}")
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return self.summary()

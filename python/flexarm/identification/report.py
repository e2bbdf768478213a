"""A report of a fit: the parameter table with confidence intervals (Markdown and CSV) and a
figure of the measured against the fitted signals."""

from __future__ import annotations

from pathlib import Path

__all__ = ["plot_fit", "write_report"]


def plot_fit(result, data, path, max_signals: int = 6):
    """Measured (grey) and fitted (line) signals, with the residuals below each, to `path` (PNG)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    names = list(data.signals)[:max_signals]
    fig, axes = plt.subplots(2, len(names), figsize=(3.6 * len(names), 5.2), squeeze=False, sharex=True,
                             gridspec_kw={"height_ratios": [3, 1]})
    t = data.times
    for c, s in enumerate(names):
        ax, ar = axes[0, c], axes[1, c]
        ax.plot(t, data.signals[s], ".", ms=1.5, color="0.6", label="measured")
        ax.plot(t, result.predicted[s], "-", lw=1.0, color="C0", label="fitted model")
        ax.set_title(s, fontsize=9)
        ar.plot(t, result.residuals[s] / data.noise[s], lw=0.5, color="C3")
        ar.set_ylabel("residual / σ", fontsize=8)
        ar.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(result, data, markdown_path, figure_path=None, model_name: str = "model") -> None:
    """Markdown report (table with 95 % intervals, damping ratios, fit quality, warnings), the table
    as CSV beside it, and the figure when figure_path is given."""
    markdown_path = Path(markdown_path)
    table = result.table()
    table.to_csv(markdown_path.with_suffix(".csv"), index=False)
    lines = [f"# Identification of {model_name}", "",
             f"Method: {result.method}; {data.times.size} samples at {1 / data.dt:g} Hz; "
             f"reduced χ² = {result.fit['reduced_chi2']:.4g} (1 when the residuals are the stated noise).", "",
             "| parameter | start | fitted | σ | 95 % interval |", "|---|---|---|---|---|"]
    for r in table.itertuples(index=False):
        lines.append(f"| `{r[0]}` | {r[1]:.6g} | {r[2]:.6g} | {r[3]:.3g} | {r[5]:.6g} … {r[6]:.6g} |")
    if result.damping_ratios:
        lines += ["", "| damping coefficient | ζ = c/(2ω) | σ |", "|---|---|---|"]
        lines += [f"| `{k}` | {z:.5g} | {s:.2g} |" for k, (z, s) in result.damping_ratios.items()]
    lines += ["", "| signal | rms residual / noise | rms residual / range | R² |", "|---|---|---|---|"]
    for s, q in result.fit.items():
        if isinstance(q, dict):
            lines.append(f"| `{s}` | {q['rms/noise']:.3g} | {q['nrmse']:.3g} | {q['r2']:.6f} |")
    if len(result.names) > 1:
        lines += ["", "Correlation of the estimates:", "", "| | " + " | ".join(f"`{n}`" for n in result.names) + " |",
                  "|---" * (len(result.names) + 1) + "|"]
        for a, n in enumerate(result.names):
            lines.append(f"| `{n}` | " + " | ".join(f"{result.correlation[a, b]:+.3f}" for b in range(len(result.names)))
                         + " |")
    if result.warnings:
        lines += ["", "Warnings:", ""] + [f"- {w}" for w in result.warnings]
    if figure_path is not None:
        plot_fit(result, data, figure_path)
        lines += ["", f"![measured and fitted signals]({Path(figure_path).name})"]
    markdown_path.write_text("\n".join(lines) + "\n", encoding="utf-8")

"""Payload sweep on the De Luca & Siciliano (1991) two-link flexible arm.

The payload mass goes from 0 to 0.5 kg (its rotary inertia stays at the
preset's 0.0005 kg m²); every variant is simulated under the preset's
bang-bang torques (0.1 and 0.02 N m, switching at 1 s, off at 2 s, RK4 with
dt = 1 ms for 6 s) and reduced to its natural frequencies (straight arm,
joints locked and free), its peak tip deflection and its residual vibration
after the torques end. Writes a PNG with the frequencies and the deflections
against the payload.

    python examples/payload_sweep.py [payload_sweep.png]

Regression number (checked by tests/python/test_sweep.py): the peak tip
deflection at 0.5 kg, 0.027576 m (to 1e-4 relative).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import flexarm

PRESET = "deluca-siciliano-1991"
METRICS = ["peak_tip_deflection", "residual_vibration", "locked_frequencies", "free_frequencies"]


def run(points: int = 26, progress: bool = True):
    """The sweep: one row per payload mass in linspace(0, 0.5, points) [kg]."""
    return flexarm.sweep(PRESET, {"payload.mass": np.linspace(0.0, 0.5, points)}, metrics=METRICS,
                         progress=progress)


def plot(table, path: str | Path) -> Path:
    """Frequencies (left) and tip deflections (right) against the payload mass, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = table["payload.mass"].to_numpy()
    fig, (ax_f, ax_d) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for k in range(2):
        ax_f.plot(m, table[f"free_frequencies[{k}]"], "o-", ms=3, label=f"joints free, mode {k + 1}")
        ax_f.plot(m, table[f"locked_frequencies[{k}]"], "s--", ms=3, label=f"joints locked, mode {k + 1}")
    ax_f.set_xlabel("payload mass [kg]")
    ax_f.set_ylabel("natural frequency [Hz]")
    ax_f.set_title("Natural frequencies (straight arm)")
    ax_f.legend(fontsize=8)
    ax_f.grid(alpha=0.3)
    ax_d.plot(m, 1e3 * table["peak_tip_deflection"], "o-", ms=3, label="peak, whole manoeuvre")
    ax_d.plot(m, 1e3 * table["residual_vibration"], "s--", ms=3, label="residual, after t = 2 s")
    ax_d.set_xlabel("payload mass [kg]")
    ax_d.set_ylabel("max |tip deflection| over both links [mm]")
    ax_d.set_title("Tip deflection, bang-bang manoeuvre")
    ax_d.legend(fontsize=8)
    ax_d.grid(alpha=0.3)
    fig.suptitle("De Luca & Siciliano (1991) arm: payload sweep")
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> float:
    argv = sys.argv[1:] if argv is None else argv
    output = Path(argv[0]) if argv else Path("payload_sweep.png")
    table = run()
    failed = table[table["error"].notna()]
    if len(failed):
        raise SystemExit(f"{len(failed)} variants failed:\n{failed[['payload.mass', 'error']]}")
    columns = ["payload.mass", "free_frequencies[0]", "free_frequencies[1]", "locked_frequencies[0]",
               "peak_tip_deflection", "residual_vibration"]
    print(table[columns].to_string(index=False, float_format=lambda v: f"{v:.6g}"))
    print(f"wrote {plot(table, output)}")
    peak = float(table["peak_tip_deflection"].iloc[-1])
    print(f"peak tip deflection at 0.5 kg: {peak:.6f} m")
    return peak


if __name__ == "__main__":
    main()

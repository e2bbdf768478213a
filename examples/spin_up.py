"""The spin-up benchmark of flexible-arm dynamics (Kane, Ryan & Banerjee 1987):
a 10 m link (ρ = 1.2 kg/m, EI = 1.4e4 N m², no hub) driven along

    Ω(t) = (Ωs/Ts)(t − (Ts/2π) sin(2πt/Ts)) for t < Ts, then Ωs,

with Ωs = 6 rad/s and Ts = 15 s, faster than the link's first bending
frequency (3.8 rad/s). The classical linear assumed-mode model loses its
bending stiffness once Ω passes that frequency and diverges; with geometric
stiffening (docs/theory.md §8, flexarm's default) the tip deflection stays
bounded (about half a metre at the worst moment) and settles to millimetres at
constant speed, converging with the mode count.

    python examples/spin_up.py [OUT_DIR]

writes spin_up.png (tip deflection of both models and the spin rate) and
prints the peak deflection for 1–4 modes. Ends by checking one number: the
peak tip deflection with 4 modes, 0.5758 m.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import flexarm


def run(modes: int, stiffening: bool, t_end: float = 30.0):
    arm = flexarm.Arm([flexarm.Link(10.0, 1.2, 1.4e4, modes=modes)], [flexarm.Hub()],
                      geometric_stiffening=stiffening)
    motion = flexarm.spin_up(final_rate=6.0, spin_up_time=15.0, t_end=t_end)
    return flexarm.track(arm, motion, dt=0.01, initial_modes="zero")


def main(out_dir: str = "out") -> float:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    peaks = {}
    for m in (1, 2, 3, 4):
        r = run(m, True)
        peaks[m] = float(np.abs(r.tip_deflections[:, 0]).max())
        print(f"geometric stiffening, {m} mode(s): peak tip deflection {peaks[m]:.4f} m, "
              f"after 20 s {np.abs(r.tip_deflections[r.t > 20, 0]).max() * 1e3:.2f} mm")
    stiff, linear = run(4, True), run(4, False, t_end=12.0)
    print(f"linear model, 4 modes: tip deflection {linear.tip_deflections[-1, 0]:.3g} m at t = {linear.t[-1]:g} s")

    fig, (ax0, ax1) = plt.subplots(2, 1, sharex=True, figsize=(7, 5.5), constrained_layout=True)
    ax0.plot(stiff.t, stiff.tip_deflections[:, 0], label="geometric stiffening (flexarm default)")
    ax0.plot(linear.t, linear.tip_deflections[:, 0], "--", label="linear assumed modes (diverges)")
    ax0.set_ylim(-1.5, 1.0)
    ax0.set_ylabel("tip deflection w(l) [m]")
    ax0.legend(loc="lower right")
    ax0.set_title("Spin-up of a 10 m link to 6 rad/s in 15 s (4 modes)")
    ax1.plot(stiff.t, stiff.qd[:, 0], color="k")
    ax1.axhline(flexarm.Arm([flexarm.Link(10.0, 1.2, 1.4e4, modes=1)], [flexarm.Hub()]).modes(0).omega[0],
                color="gray", ls=":", label="first bending frequency [rad/s]")
    ax1.set_ylabel("spin rate Ω [rad/s]")
    ax1.set_xlabel("time [s]")
    ax1.legend(loc="lower right")
    fig.savefig(out / "spin_up.png", dpi=120)
    print(f"wrote {out / 'spin_up.png'}")
    return peaks[4]


if __name__ == "__main__":
    peak = main(sys.argv[1] if len(sys.argv) > 1 else "out")
    assert abs(peak - 0.5758) < 5e-4, peak  # the example's regression number

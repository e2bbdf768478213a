"""flexarm in ten steps: model file → modes → frequencies → simulation → spectrum → tables → figures.

Run:  python examples/tutorial.py [output-directory]     (default: ./tutorial-output)
Ends with one regression number (the first free natural frequency of the
De Luca–Siciliano arm, checked against the resonance peak of the simulation).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no window needed: every figure is saved

import numpy as np

import flexarm
from flexarm import analysis, plots

out = Path(sys.argv[1] if len(sys.argv) > 1 else "tutorial-output")
out.mkdir(parents=True, exist_ok=True)

# 1. An arm from a preset (or any TOML model file: flexarm.load_model("my-arm.toml")).
model = flexarm.load_model("deluca-siciliano-1991")
arm = model.arm
print(arm)

# 2. The same arm as a dict and as TOML: edit, rebuild. Here: 4 modes per link.
d = arm.to_dict()
for link in d["links"]:
    link["modes"] = 4
arm4 = flexarm.Arm.from_dict(d)
(out / "deluca-4-modes.toml").write_text(arm4.to_toml())

# 3. Modes of each link and the natural frequencies of the assembled arm.
print(analysis.format_table(analysis.mode_table(arm)))
print(analysis.format_table(analysis.natural_frequency_table(arm), "markdown"))
plots.plot_mode_shapes(arm, out / "mode_shapes.png")

# 4. Simulate the bang-bang manoeuvre stored in the model file.
run = flexarm.simulate(arm, model.make_torques(), **model.simulation)
print(run)

# 5. Response figures.
plots.plot_response(run, arm, out / "response.png", title="De Luca–Siciliano arm, bang-bang torques")
plots.plot_energy(run, arm, out / "energy.png")
plots.plot_snapshots(run, arm, out / "snapshots.png", count=6)

# 6. Spectrum of the tip deflection of link 0 with the predicted frequencies.
res = analysis.resonance_table(run, arm, "tip[0]")
plots.plot_psd(res["f"], res["psd"], {"joints locked": res["table"]["locked [Hz]"],
                                      "joints free": res["table"]["free [Hz]"]},
               res["peaks"], out / "psd.png", unit="m", label="tip[0]")
print(analysis.format_table(res["table"]))

# 7. Summary statistics, as LaTeX for a paper.
(out / "summary.tex").write_text(analysis.format_table(analysis.summary_statistics(run, arm), "latex"))

# 8. How many modes are enough? And what does the payload do?
conv = analysis.mode_convergence(arm, range(1, 9))
plots.plot_mode_convergence(conv, out / "convergence.png")
sweep = analysis.payload_sweep(arm, [0.0, 0.1, 0.5, 1.0])
plots.plot_payload_sweep(sweep, out / "payload.png")
print(analysis.format_table(conv))

# 9. A linear model for control design (a control.StateSpace if python-control is installed).
ss = analysis.state_space(arm, outputs="tips")
np.savez(out / "state_space.npz", A=ss["A"], B=ss["B"], C=ss["C"], D=ss["D"])
try:
    sys_ = analysis.to_control(ss)
    print(f"control.StateSpace: {sys_.nstates} states, {sys_.ninputs} inputs, {sys_.noutputs} outputs")
except ImportError:
    print("python-control not installed: A, B, C, D saved as arrays")

# 10. Rigid vs flexible: the same torques on the arm with rigid links.
rigid_dict = arm.to_dict()
for link in rigid_dict["links"]:
    link["modes"] = 0
rigid = flexarm.Arm.from_dict(rigid_dict)
rigid_run = flexarm.simulate(rigid, model.make_torques(), **model.simulation)
plots.plot_rigid_vs_flexible(rigid_run, run, rigid, arm, out / "rigid_vs_flexible.png")

# Regression number: the first free frequency [Hz] of the straight arm, and the
# peak the simulation shows near it (the table is at the final configuration).
first_free = float(arm.natural_frequencies(None, "free")[0])
peak = float(res["table"]["peak near free [Hz]"].iloc[0])
print(f"first free frequency {first_free:.6f} Hz (straight arm), PSD peak {peak:.3f} Hz")
assert abs(first_free - 1.41987) < 1e-4, first_free
assert abs(peak - first_free) < 0.05 * first_free, (peak, first_free)
print(f"figures and tables in {out}/")

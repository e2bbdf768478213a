"""Writes examples/tutorial.ipynb (without outputs) from the cells below.

    python examples/make_tutorial_notebook.py

Edit the cells here, not in the notebook; tests/python/test_notebook.py checks
that the stored notebook is what this script writes, and executes it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

CELLS = [
    ("md", """# flexarm tutorial

A two-link flexible arm from start to finish: the model, its natural frequencies, a bang-bang
manoeuvre, the spectrum of the tip vibration, labelled results for your own analysis, and an
animation that plays right here in the browser. The physics is described in `docs/theory.md`."""),
    ("code", """%matplotlib inline
import matplotlib.pyplot as plt
from IPython.display import HTML

import flexarm
from flexarm import analysis, plots"""),
    ("md", """## The De Luca–Siciliano arm

The preset of De Luca & Siciliano (1991): two 0.5 m links with two assumed modes each, in the
horizontal plane. Each link's modes are clamped at its joint, with the tip body it carries."""),
    ("code", """model = flexarm.load_model("deluca-siciliano-1991")
arm = model.arm
print(model.description)
analysis.mode_table(arm)"""),
    ("md", """## Natural frequencies

Of the straight arm, with the joints locked and free (docs/theory.md §13)."""),
    ("code", """analysis.natural_frequency_table(arm)"""),
    ("md", """## A bang-bang manoeuvre

The model file holds the torques (positive, then negative, then zero, ending at 2 s) and the
run settings (6 s, RK4, 1 ms)."""),
    ("code", """run = flexarm.simulate(arm, model.make_torques(), **model.simulation)
run"""),
    ("code", """plots.plot_response(run, arm, title="De Luca–Siciliano arm, bang-bang torques")"""),
    ("md", """## Spectrum of the tip vibration

One Hann-windowed segment of the whole record, so the resolution is 1 / record length. Only the
peaks that stand out of the spectrum are listed, each matched to the nearest predicted frequency
within two resolution bins."""),
    ("code", """res = analysis.resonance_table(run, arm, "tip[0]")
print(f"resolution {res['resolution']:.4f} Hz, matching tolerance {res['tolerance']:.3f} Hz")
plots.plot_psd(res["f"], res["psd"], {"joints locked": res["table"]["locked [Hz]"],
                                      "joints free": res["table"]["free [Hz]"]},
               res["peaks"], unit=res["unit"], resolution=res["resolution"], label="tip[0]")"""),
    ("code", """res["peaks"]"""),
    ("md", """## Labelled results

`to_xarray()` names the dimensions (time, joint, link, mode) and carries the units and the run's
settings; `to_pandas()` gives one wide table indexed by time."""),
    ("code", """ds = run.to_xarray()
ds"""),
    ("code", """ds["delta"].sel(link=0).plot.line(x="time", figsize=(6, 3))
plt.title("modal amplitudes of link 0")
plt.show()"""),
    ("code", """df = run.to_pandas()
df[["theta[0]", "theta[1]", "tip_deflection[0]", "tip_deflection[1]"]].describe()"""),
    ("md", """## Animation

HTML and JavaScript with the frames embedded: no server and no ffmpeg. The deflections are drawn
five times larger."""),
    ("code", """HTML(plots.animation_html(run, arm, fps=8, exaggerate=5.0))"""),
]


def build() -> nbformat.NotebookNode:
    nb = new_notebook()
    nb.cells = [new_markdown_cell(src) if kind == "md" else new_code_cell(src) for kind, src in CELLS]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    for k, cell in enumerate(nb.cells):  # stable ids: the file does not change between runs
        cell["id"] = f"cell-{k:02d}"
    return nb


def main(path: str | None = None) -> Path:
    out = Path(path) if path else Path(__file__).with_name("tutorial.ipynb")
    nbformat.write(build(), str(out))
    return out


if __name__ == "__main__":
    print(main(sys.argv[1] if len(sys.argv) > 1 else None))

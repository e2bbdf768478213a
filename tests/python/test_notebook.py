"""The tutorial notebook runs top to bottom in a Jupyter kernel of this very
interpreter, and its outputs hold an inline figure and the HTML animation."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

import flexarm  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "examples" / "tutorial.ipynb"


def kernel_env() -> dict[str, str]:
    """This process's environment for the kernel, so that it imports the same flexarm.

    Installed (also editable: an import hook finds it), the environment is enough. In a build
    tree flexarm is found through sys.path; its directory then goes first on the kernel's
    PYTHONPATH, even when this process put it on sys.path some other way than PYTHONPATH.
    """
    env = dict(os.environ)
    here = Path(flexarm.__file__).resolve().parent.parent
    if any(p and Path(p).resolve() == here for p in sys.path):
        env["PYTHONPATH"] = os.pathsep.join(p for p in [str(here), env.get("PYTHONPATH", "")] if p)
    env.pop("MPLBACKEND", None)  # the notebook chooses `%matplotlib inline`
    return env


def test_stored_notebook_is_the_generated_one(tmp_path):
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import make_tutorial_notebook as gen
    finally:
        sys.path.pop(0)
    generated = gen.main(str(tmp_path / "tutorial.ipynb"))
    assert nbformat.read(str(generated), as_version=4) == nbformat.read(str(NOTEBOOK), as_version=4), (
        "examples/tutorial.ipynb is out of date: run python examples/make_tutorial_notebook.py")


def test_tutorial_notebook_executes(tmp_path):
    nb = nbformat.read(str(NOTEBOOK), as_version=4)
    # a last cell, only in this copy: which interpreter and which flexarm did the kernel use?
    nb.cells.append(nbformat.v4.new_code_cell("import sys, flexarm\nprint(sys.executable)\nprint(flexarm.__file__)"))
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=120, allow_errors=False,
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute(env=kernel_env())  # raises CellExecutionError on the first failing cell

    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 3  # response, PSD and the xarray line plot
    html = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    animations = [h for h in html if "<script" in h and "anim" in h and "data:image/png;base64" in h]
    assert len(animations) == 1
    assert animations[0].count("data:image/png;base64") >= 10  # frames embedded, nothing to fetch
    printed = "".join(o.get("text", "") for o in nb.cells[-1].outputs).split("\n")
    assert Path(printed[0]).resolve() == Path(sys.executable).resolve()
    assert Path(printed[1]).resolve() == Path(flexarm.__file__).resolve()
    # the peaks table of the tip deflection: real resonances only, each matched
    # to a natural frequency, the fundamental first
    peaks_cell = next(c for c in nb.cells if c.cell_type == "code" and c.source.strip() == 'res["peaks"]')
    table = peaks_cell.outputs[0]["data"]["text/html"]
    body = table[table.index("<tbody>"):table.index("</tbody>")]
    rows = body.count("<tr>")
    assert 1 <= rows <= 4 and body.count("free ") == rows and "free 1" in body

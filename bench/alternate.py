"""Child runs of a benchmark script under two builds of flexarm, alternating (shared by the
``--compare`` options of bench/envs.py and bench/nmpc.py).

Each round runs the script once under the other build's python directory and once under this
one (the current PYTHONPATH), in that order, with ``--json FILE`` appended to its arguments; the
child writes its figures there, including ``"load"``: the load average (at its start, and at its
end if it has one). On a shared machine only figures taken in the same round compare."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile


def alternate(script: str, args: list[str], other: str, rounds: int) -> tuple[dict[str, list[dict]], list[float]]:
    """{"other": [figures of each round], "this": [...]} and every load average seen."""
    here = os.environ.get("PYTHONPATH", "")
    runs: dict[str, list[dict]] = {"other": [], "this": []}
    loads: list[float] = []
    for r in range(rounds):
        for label, path in (("other", other), ("this", here)):
            with tempfile.NamedTemporaryFile(suffix=".json") as f:
                subprocess.run([sys.executable, script, *args, "--json", f.name], check=True,
                               env=dict(os.environ, PYTHONPATH=path), stdout=subprocess.DEVNULL)
                with open(f.name, encoding="utf-8") as g:
                    data = json.load(g)
            runs[label].append(data)
            load = [float(x) for x in data["load"]]
            loads += load
            print(f"round {r + 1} {label}: load {' -> '.join(f'{x:.2f}' for x in load)}", file=sys.stderr)
    return runs, loads

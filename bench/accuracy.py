#!/usr/bin/env python3
"""Cost at equal accuracy (docs/theory.md §11.1): the tolerance mode against fixed-step RK4,
DOPRI5 and generalized-α, on the benchmark cases of bench/accuracy_cases.py, against the
converged references of bench/accuracy_references.py (the data folder beside the benchmark scripts, written with --bench).

For each case, in one process:
- the tolerance mode at 1e-3 (with --bases, on each named base method): wall time (the estimate's runs included), true error (largest over
  the signals of max |s − r| / max(range(r), floor)), its estimate, the steps of every run;
- RK4 at its stable step (on the output grid: the largest limit/k dividing 1 ms) and at
  limit/2^k until it meets 1e-3 (the largest such step);
- with --dopri: DOPRI5 at rtol 1e-3, 1e-4, … until one meets 1e-3 (the loosest that does);
- with --genalpha: generalized-α with ρ∞ = 1 at 1, 0.5, 0.25 ms (Newton failures reported).
Ratios are wall-time ratios within this run; each row also counts its forward-dynamics evaluations
(the estimate's runs included), and a last line per case gives them per millisecond of the run against
the runs the cost goals name (the same ratios, free of the machine's load).

Usage: PYTHONPATH=build/dev/python python bench/accuracy.py [--cases NAME ...] [--dopri] [--genalpha]
       [--short] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import accuracy_cases as ac  # noqa: E402
import accuracy_references as refs  # noqa: E402

import flexarm  # noqa: E402

TOL = 1e-3


def timed(fn):
    t0 = time.perf_counter()
    try:
        out = fn()
    except ValueError as err:
        return None, time.perf_counter() - t0, str(err)[:120]
    return out, time.perf_counter() - t0, None


def worst(errors: dict) -> tuple[str, float]:
    k = max(errors, key=errors.get)
    return k, errors[k]


def measure(name: str, t_end: float, dopri: bool, genalpha: bool, short: bool = False,
            bases: tuple[str, ...] = ("default",)) -> dict:
    path = (refs.TEST_DIR if short else refs.BENCH_DIR) / f"{name}-{t_end:g}s.npz"
    _, ref, ref_err, how = refs.load(path)
    arm, torques, t_end = ac.case(name, t_end)
    rows = []

    def row(label, tr, seconds, failure=None, extra=None):
        if tr is None:
            rows.append({"run": label, "seconds": seconds, "failed": failure})
            print(f"  {label:38s} {seconds:9.2f} s  failed: {failure}", flush=True)
            return None
        sig, err = worst(ac.relative_errors(ac.signals(tr), ref))
        evaluations = int(tr.metadata.get("total_evaluations", tr.metadata.get("evaluations", 0)))
        r = {"run": label, "seconds": seconds, "error": err, "worst_signal": sig, "evaluations": evaluations,
             **(extra or {})}
        rows.append(r)
        print(f"  {label:38s} {seconds:9.2f} s  {evaluations:9d} evaluations  error {err:9.2e} ({sig})" +
              (f"  estimate {extra['estimate']:.2e}" if extra and "estimate" in extra else ""), flush=True)
        return err

    print(f"{name}, {t_end:g} s (reference: {how}, its error {max(ref_err.values()):.1e})", flush=True)
    for base in bases:
        kw = {} if base == "default" else {"method": base}
        if base == "generalized_alpha":
            kw["rho_inf"] = 1.0
        tr, s, fail = timed(lambda: flexarm.simulate(arm, torques, t_end, tolerance=TOL, **kw))
        row(f"tolerance 1e-3 ({base})", tr, s, fail, None if tr is None else {
            "estimate": tr.max_error_estimate, "dt": tr.dt, "run_steps": tr.metadata["run_steps"],
            "total_steps": tr.metadata["total_steps"], "method": tr.method})
    limit = flexarm.stable_step(arm, "rk4", torques)
    k0 = math.ceil(ac.OUTPUT_DT / limit)
    for j in range(0, 8):
        k = k0 * 2 ** j
        tr, s, fail = timed(lambda: flexarm.simulate(arm, torques, t_end, ac.OUTPUT_DT / k, record_every=k))
        err = row(f"rk4 dt = 1 ms/{k} (limit/{2 ** j})", tr, s, fail, {"dt": ac.OUTPUT_DT / k})
        if err is not None and err <= TOL:
            break
    if genalpha:
        for dt in (1e-3, 5e-4, 2.5e-4):
            k = round(ac.OUTPUT_DT / dt)
            tr, s, fail = timed(lambda: flexarm.simulate(arm, torques, t_end, dt, record_every=k,
                                                         method="generalized_alpha", rho_inf=1.0))
            row(f"generalized-alpha rho 1, dt = {dt:g}", tr, s, fail, {"dt": dt})
    if dopri:
        for e in range(3, 13):
            rtol = 10.0 ** -e
            tr, s, fail = timed(lambda: flexarm.simulate(arm, torques, t_end, ac.OUTPUT_DT, method="dopri5",
                                                         rtol=rtol, atol=rtol * 1e-3))
            err = row(f"dopri5 rtol 1e-{e}", tr, s, fail, {"rtol": rtol})
            if err is not None and err <= TOL:
                break
    budget(rows, t_end)
    return {"case": name, "t_end": t_end, "reference": how, "rows": rows}


def budget(rows: list[dict], t_end: float) -> None:
    """The cost goals of the tolerance mode in forward-dynamics evaluations (independent of the
    machine's load), per millisecond of the run: RK4 at its stable step (the 6-mode arm B's goal: at
    most that, the steel preset's: at most 3×), the largest fixed RK4 step that meets 1e-3 (the
    12-mode arms': at most a fifth of it) and the loosest DOPRI5 that does (at most a hundredth)."""
    ms = t_end * 1e3
    tolerance = next((r for r in rows if r["run"].startswith("tolerance") and "evaluations" in r), None)
    rk4 = [r for r in rows if r["run"].startswith("rk4") and "evaluations" in r]
    met = [r for r in rk4 if r["error"] <= TOL]
    dopri = [r for r in rows if r["run"].startswith("dopri5") and "evaluations" in r and r["error"] <= TOL]
    if tolerance is None or not rk4:
        return
    have = tolerance["evaluations"]
    goals = [("RK4 at its stable step", rk4[0]["evaluations"])]
    if met:
        goals.append(("largest RK4 step that meets 1e-3", met[-1]["evaluations"]))
    if dopri:
        goals.append(("loosest DOPRI5 that meets 1e-3", dopri[0]["evaluations"]))
    print(f"  evaluations per ms: tolerance mode {have / ms:.1f}" +
          "".join(f"; {label} {n / ms:.1f} (tolerance mode / it: {have / n:.2f})" for label, n in goals),
          flush=True)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", nargs="*")
    p.add_argument("--dopri", action="store_true")
    p.add_argument("--genalpha", action="store_true")
    p.add_argument("--short", action="store_true",
                   help="the short cases of the tests (references in tests/python/data/accuracy/)")
    p.add_argument("--bases", nargs="*", default=["default"],
                   help="base methods of the tolerance mode to time: default (chosen by simulate), rk4, rk8, "
                        "exponential_rosenbrock, generalized_alpha (with rho_inf 1)")
    p.add_argument("--json")
    a = p.parse_args(argv)
    cases = refs.TEST_CASES if a.short else refs.BENCH_CASES
    out = [measure(n, t, a.dopri, a.genalpha, a.short, tuple(a.bases)) for n, t in cases
           if not a.cases or n in a.cases]
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

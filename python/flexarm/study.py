"""The rigid-vs-flexible torque study (docs/study.md).

A published study moved the end effector of a steel two-link arm along a
horizontal straight line from (0.5, 0) m to (0.7, 0) m and back in 2 s
(200 output steps) and compared rigid–rigid, flexible–rigid and
flexible–flexible links for payloads of 1 kg and 5 kg. :func:`study`
reproduces it with :func:`flexarm.track` for every combination of
case × payload × plane and tabulates MIN / MAX / AVG (and RMS) of the joint
torques, joint reaction-force magnitudes and the position, velocity and
acceleration magnitudes of both link centres of mass and of the end effector.

The far end of the published line, (0.7, 0), is exactly at full reach
(0.3 + 0.4 m): there the Jacobian is singular and a straight-line path with
any rest-to-rest time scaling asks for unbounded elbow acceleration. The
default ``reach_margin`` of 1 mm stops the line that far inside the reach;
docs/study.md shows how the results depend on it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from . import _core
from ._core import Hub, Link, Payload
from .arm import Arm
from .tracking import TrackingResult, track, tracking_step_limit
from .trajectories import TIME_SCALINGS, joint_trajectory_from_path, out_and_back

#: The published arm: steel bars 40 mm wide, 20 mm deep in the bending direction.
STEEL_TWO_LINK = {
    "lengths": (0.3, 0.4),
    "width": 0.04,
    "depth": 0.02,
    "youngs_modulus": 200e9,
    "density": 7800.0,
}

PLANES = ("horizontal", "vertical")
STAT_COLUMNS = ("MIN", "MAX", "AVG", "RMS")


def steel_links(modes: Sequence[int] = (2, 2)) -> list[Link]:
    """The two steel links of the published study with the given mode counts."""
    p = STEEL_TWO_LINK
    return [Link.rectangular(length, p["width"], p["depth"], p["youngs_modulus"], p["density"], int(m))
            for length, m in zip(p["lengths"], modes)]


def _with_modes(link: Link, modes: int, damping_ratio: float | None, i: int = 0) -> Link:
    damping = list(link.damping_ratio) if damping_ratio is None else ([float(damping_ratio)] if modes else [])
    if modes == 0:
        damping = []
    if len(damping) > 1 and len(damping) != modes:
        raise ValueError(f"links[{i}].damping_ratio has {len(damping)} values (one per mode of the link given) and "
                         f"study's modes = {modes} for it: give one ratio for all its modes, e.g. "
                         f"damping_ratio={damping[0]:g}, or modes={len(damping)}")
    return Link(link.length, link.mass_per_length, link.flexural_rigidity, modes, damping, link.tip_mass, link.tip_inertia)


def _parse_case(case: str, n: int) -> tuple[bool, ...]:
    parts = case.split("-")
    if len(parts) != n or any(p not in ("rigid", "flexible") for p in parts):
        raise ValueError(f"case = {case!r} is invalid: expected {n} words 'rigid' or 'flexible' joined by '-', "
                         f"e.g. {'-'.join(['flexible'] * n)!r}")
    return tuple(p == "flexible" for p in parts)


def case_label(case: str, payload: float, plane: str) -> str:
    """File-name-safe label of one case, e.g. 'flexible-rigid_1kg_horizontal'."""
    return f"{case}_{payload:g}kg_{plane}"


@dataclass
class StudyResult:
    """Output of :func:`study`. Keys are (case, payload [kg], plane).

    - ``tables[key]``: DataFrame, rows = quantities (published layout), columns MIN, MAX, AVG, RMS;
    - ``percent_change[key]``: the same, 100 (value − rigid-rigid) / |rigid-rigid| (NaN where the
      rigid-rigid value is ~0 or not in the study);
    - ``summary``: one row per case (peak and RMS torques, largest deflections and deviation, first frequency);
    - ``results[key]``: the :class:`TrackingResult`; ``frequencies[key]``: joints-locked natural
      frequencies [Hz] of the straight arm; ``files``: everything written to out_dir;
      ``settings``: the parameters used (path end points actually used, dt, ...).
    """

    tables: dict
    percent_change: dict
    summary: Any
    results: dict
    frequencies: dict
    settings: dict
    files: list = field(default_factory=list)

    def table(self, case: str, payload: float, plane: str):
        return self.tables[(case, float(payload), plane)]


def _magnitude_stats(x: np.ndarray) -> list[float]:
    return [float(np.min(x)), float(np.max(x)), float(np.mean(x)), float(np.sqrt(np.mean(x**2)))]


def quantity_table(result: TrackingResult):
    """MIN / MAX / AVG / RMS of the study's quantities for one tracking result (DataFrame)."""
    import pandas as pd

    rows: dict[str, list[float]] = {}
    n = result.n_links
    for i in range(n):
        rows[f"Joint {i + 1} torque [N m]"] = _magnitude_stats(result.tau[:, i])
    for i in range(n):
        rows[f"Joint {i + 1} reaction force [N]"] = _magnitude_stats(np.linalg.norm(result.reaction_forces[:, i], axis=1))
    for i in range(n):
        for name, arr, unit in (("position", result.com_position, "m"), ("velocity", result.com_velocity, "m/s"),
                                ("acceleration", result.com_acceleration, "m/s²")):
            rows[f"Link {i + 1} CoM {name} [{unit}]"] = _magnitude_stats(np.linalg.norm(arr[:, i], axis=1))
    for name, arr, unit in (("position", result.end_effector, "m"), ("velocity", result.end_effector_velocity, "m/s"),
                            ("acceleration", result.end_effector_acceleration, "m/s²")):
        rows[f"End effector {name} [{unit}]"] = _magnitude_stats(np.linalg.norm(arr, axis=1))
    for i in range(n):
        rows[f"Link {i + 1} tip deflection [mm]"] = _magnitude_stats(1e3 * result.tip_deflections[:, i])
    rows["End-effector deviation [mm]"] = _magnitude_stats(1e3 * result.deviation_norm)
    return pd.DataFrame.from_dict(rows, orient="index", columns=list(STAT_COLUMNS))


def _percent(table, reference):
    ref = reference.to_numpy()
    val = table.to_numpy()
    scale = np.max(np.abs(ref), axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        pct = 100.0 * (val - ref) / np.abs(ref)
    # A statistic that is ~0 for the rigid arm (the mean torque of an
    # out-and-back move in the horizontal plane) has no meaningful ratio.
    pct[(np.abs(ref) <= 1e-2 * scale) | (scale == 0)] = np.nan
    out = table.copy()
    out[:] = pct
    return out


def _checked_run_arguments(payloads, planes, time_scaling, steps, duration, reach_margin, gravity):
    """(payloads as floats, planes as a list), or ValueError naming the bad argument of study()."""
    payloads = [float(p) for p in payloads]
    if not payloads or any(not np.isfinite(p) or p < 0 for p in payloads):
        raise ValueError(f"payloads = {payloads!r} is invalid: expected payload masses >= 0 [kg]")
    planes = list(planes)
    for plane in planes:
        if plane not in PLANES:
            raise ValueError(f"planes contains {plane!r}: expected 'horizontal' or 'vertical'")
    if time_scaling not in TIME_SCALINGS:
        raise ValueError(f"time_scaling = {time_scaling!r} is invalid: expected one of {', '.join(TIME_SCALINGS)}")
    if isinstance(steps, bool) or int(steps) != steps or steps < 1:
        raise ValueError(f"steps = {steps!r} is invalid: expected a whole number of output steps >= 1")
    if not np.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration = {duration!r} is invalid: expected a positive time [s]")
    if not np.isfinite(reach_margin) or reach_margin < 0:
        raise ValueError(f"reach_margin = {reach_margin!r} is invalid: expected a distance >= 0 [m]")
    if not np.isfinite(gravity) or gravity < 0:
        raise ValueError(f"gravity = {gravity!r} is invalid: expected the magnitude of g >= 0 [m/s²]")
    return payloads, planes


def _summary_row(key, res, ref, frequencies: np.ndarray, n: int) -> dict:
    """The summary line of one (case, payload, plane): torques and their change against the rigid
    case `ref` (None: no rigid case), tip deflections, path deviation."""
    row = {"case": key[0], "payload [kg]": key[1], "plane": key[2],
           "first frequency [Hz]": float(frequencies[0]) if frequencies.size else np.nan}
    for i in range(n):
        peak = float(np.max(np.abs(res.tau[:, i])))
        rms = float(np.sqrt(np.mean(res.tau[:, i] ** 2)))
        row[f"peak |tau_{i + 1}| [N m]"] = peak
        row[f"rms tau_{i + 1} [N m]"] = rms
        if ref is not None:
            ref_peak = float(np.max(np.abs(ref.tau[:, i])))
            ref_rms = float(np.sqrt(np.mean(ref.tau[:, i] ** 2)))
            row[f"peak |tau_{i + 1}| change [%]"] = 100 * (peak - ref_peak) / ref_peak if ref_peak > 0 else np.nan
            row[f"rms tau_{i + 1} change [%]"] = 100 * (rms - ref_rms) / ref_rms if ref_rms > 0 else np.nan
    for i in range(n):
        row[f"max |w_{i + 1}(l)| [mm]"] = float(1e3 * np.max(np.abs(res.tip_deflections[:, i])))
    row["max deviation [mm]"] = float(1e3 * np.max(res.deviation_norm))
    return row


def study(links: Sequence[Link] | None = None, payloads: Sequence[float] = (1.0, 5.0),
          planes: Sequence[str] = ("horizontal", "vertical"),
          cases: Sequence[str] | str = ("rigid-rigid", "flexible-rigid", "flexible-flexible"),
          out_dir: str | Path | None = None, *, modes: int | Sequence[int] = 2, damping_ratio: float | None = None,
          hubs: Sequence[Hub] | None = None, start=(0.5, 0.0), end=(0.7, 0.0), duration: float = 2.0,
          steps: int = 200, time_scaling: str = "quintic", elbow: str = "down", reach_margin: float = 1e-3,
          gravity: float = 9.81, initial_modes: str = "static", dt: float | None = None,
          plots: bool = True, geometry: str = "stiffened") -> StudyResult:
    """Run the rigid-vs-flexible torque study (see the module docstring and docs/study.md).

    links: the links (default: :func:`steel_links`); their mode counts are
    replaced per case — "flexible" uses `modes` (one count for all links or
    one per link), "rigid" 0. damping_ratio: modal damping of the flexible
    links (None: as given in `links`, 0 for the steel defaults).
    cases: names like "flexible-rigid" (one word per link), or "all" for
    every combination. planes: "horizontal" (no gravity) and/or "vertical"
    (gravity −`gravity` along y). The end effector goes from `start` to `end`
    and back in `duration` [s] with `time_scaling` per leg; `end` (or `start`)
    is pulled in radially to reach − `reach_margin` [m] if it lies beyond.
    Output every duration/steps seconds; dt: RK4 step (default: the largest
    stable step for every case that divides the output interval, times 0.9).
    out_dir: if given, writes per-case CSV tables, percent changes,
    study.md, summary.csv and (plots=True) PNG plots there. geometry: the
    flexible links' model, "linear", "stiffened" (default) or "exact"
    (docs/theory.md §8, §19).
    """
    import pandas as pd

    if isinstance(links, _core.Arm):
        raise ValueError("links = an Arm is invalid: study builds its own arms from links and hubs; pass "
                         "links=arm.links, hubs=arm.hubs (the payloads and planes are study's own)")
    links = steel_links() if links is None else list(links)
    n = len(links)
    if n < 1 or not all(isinstance(l, Link) for l in links):
        raise ValueError("links is invalid: expected a sequence of flexarm.Link")
    hubs = [Hub() for _ in links] if hubs is None else list(hubs)
    if len(hubs) != n:
        raise ValueError(f"hubs has {len(hubs)} entries, expected {n} (one per link)")
    elastic = [i for i, h in enumerate(hubs) if getattr(h, "joint", None) is not None]
    if elastic:
        raise ValueError(f"hubs {elastic} have elastic joints: the study tracks an end-effector path, whose sampled "
                         "joint motion is only C² (any time_scaling), and the motor torques of an elastic joint "
                         "need C⁴; study an arm with rigid joints, or track a JointTrajectory with "
                         "profile='nonic' (flexarm.track)")
    if geometry not in ("linear", "stiffened", "exact"):
        raise ValueError(f"geometry = {geometry!r} is invalid: expected 'linear', 'stiffened' or 'exact'")
    modes_per_link = [int(modes)] * n if np.ndim(modes) == 0 else [int(m) for m in modes]
    if len(modes_per_link) != n or any(m < 1 for m in modes_per_link):
        raise ValueError(f"modes = {modes!r} is invalid: expected a whole number >= 1 or {n} of them (modes of a flexible link)")
    if isinstance(cases, str):
        if cases != "all":
            raise ValueError(f"cases = {cases!r} is invalid: expected 'all' or a sequence of case names")
        cases = ["-".join(c) for c in itertools.product(("rigid", "flexible"), repeat=n)]
    cases = list(cases)
    if not cases:
        raise ValueError("cases is empty: give at least one case, e.g. ('rigid-rigid', 'flexible-flexible')")
    flags = {c: _parse_case(c, n) for c in cases}
    payloads, planes = _checked_run_arguments(payloads, planes, time_scaling, steps, duration, reach_margin, gravity)

    reach = sum(l.length for l in links)
    points = []
    for name, p in (("start", start), ("end", end)):
        p = np.asarray(p, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise ValueError(f"{name} = {p!r} is invalid: expected a point (x, y) [m]")
        r = float(np.linalg.norm(p))
        if r > reach - reach_margin:
            p = p * (reach - reach_margin) / r
        points.append(p)
    path = out_and_back(points[0], points[1], duration, time_scaling)
    output_dt = duration / int(steps)

    # One arm per (case, payload, plane); a common RK4 step for all of them.
    arms = {}
    for case, payload, plane in itertools.product(cases, payloads, planes):
        case_links = [_with_modes(l, m if f else 0, damping_ratio, i)
                      for i, (l, m, f) in enumerate(zip(links, modes_per_link, flags[case]))]
        g = (0.0, -gravity) if plane == "vertical" else (0.0, 0.0)
        arms[(case, payload, plane)] = Arm(case_links, hubs, Payload(payload), g, geometry=geometry)
    if dt is None:
        rigid_traj = joint_trajectory_from_path(path, [l.length for l in links], output_dt, elbow)
        limit = min(tracking_step_limit(a, rigid_traj) for a in arms.values())
        per_output = 1 if not np.isfinite(limit) else int(np.ceil(output_dt / (0.9 * limit)))
        dt = output_dt / per_output
    else:
        dt = float(dt)
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt = {dt!r} is invalid: expected a positive RK4 step [s]")
        per_output = int(round(output_dt / dt))
        if per_output < 1 or abs(per_output * dt - output_dt) > 1e-9 * output_dt:
            raise ValueError(f"dt = {dt!r} is invalid: expected a step that divides the output interval duration/steps = {output_dt} s")
    joint_traj = joint_trajectory_from_path(path, [l.length for l in links], dt, elbow)

    results, tables, frequencies = {}, {}, {}
    for key, arm in arms.items():
        res = track(arm, joint_traj, dt, record_every=per_output, initial_modes=initial_modes)
        results[key] = res
        tables[key] = quantity_table(res)
        frequencies[key] = np.asarray(arm.natural_frequencies(), dtype=float) if arm.dof > n else np.zeros(0)

    reference_case = "-".join(["rigid"] * n)
    percent = {}
    for key, table in tables.items():
        ref = tables.get((reference_case, key[1], key[2]))
        percent[key] = _percent(table, ref) if ref is not None else table * np.nan

    summary = pd.DataFrame([_summary_row(key, res, results.get((reference_case, key[1], key[2])), frequencies[key], n)
                            for key, res in results.items()])

    settings = {
        "start": points[0].tolist(), "end": points[1].tolist(), "requested_start": list(map(float, start)),
        "requested_end": list(map(float, end)), "reach": reach, "reach_margin": reach_margin, "duration": duration,
        "steps": int(steps), "output_dt": output_dt, "dt": dt, "time_scaling": time_scaling, "elbow": elbow,
        "modes": modes_per_link, "damping_ratio": damping_ratio, "gravity": gravity, "initial_modes": initial_modes,
        "payloads": payloads, "planes": planes, "cases": cases,
    }
    out = StudyResult(tables, percent, summary, results, frequencies, settings)
    if out_dir is not None:
        _write(out, Path(out_dir), plots)
    return out


def _markdown_cell(value) -> str:
    """Text of a table cell with Markdown's column separator escaped (|τ| → \\|τ\\|)."""
    if isinstance(value, tuple):
        value = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    return str(value).replace("|", "\\|")


def _markdown_table(df, float_format: str = "{:.6g}") -> str:
    header = "| quantity | " + " | ".join(_markdown_cell(c) for c in df.columns) + " |"
    sep = "|---|" + "---|" * len(df.columns)
    lines = [header, sep]
    for name, row in df.iterrows():
        cells = ["" if (isinstance(v, float) and np.isnan(v)) else float_format.format(v) for v in row.to_numpy()]
        lines.append(f"| {_markdown_cell(name)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _write(out: StudyResult, directory: Path, plots: bool) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    files = []
    s = out.settings
    md = ["# Rigid vs flexible torque study", "",
          f"Path: {s['start']} m to {s['end']} m and back in {s['duration']} s ({s['time_scaling']} time scaling per leg, "
          f"elbow {s['elbow']}); requested end {s['requested_end']} m, reach {s['reach']} m, margin {s['reach_margin']} m. "
          f"Output every {s['output_dt']:g} s, RK4 step {s['dt']:.6g} s, modes per flexible link {s['modes']}.", "",
          "## Summary", "", _markdown_table(out.summary.set_index(["case", "payload [kg]", "plane"])), ""]
    for key, table in out.tables.items():
        label = case_label(*key)
        path = directory / f"{label}.csv"
        table.to_csv(path, index_label="quantity")
        files.append(path)
        pct_path = directory / f"{label}_percent_change.csv"
        out.percent_change[key].to_csv(pct_path, index_label="quantity")
        files.append(pct_path)
        freqs = out.frequencies[key]
        md += [f"## {key[0]}, payload {key[1]:g} kg, {key[2]} plane", "",
               "Joints-locked natural frequencies [Hz]: " + (", ".join(f"{f:.4g}" for f in freqs) if freqs.size else "none (rigid)"),
               "", _markdown_table(table), "", "Change from rigid-rigid [%]:", "",
               _markdown_table(out.percent_change[key], "{:+.3g}"), ""]
    summary_path = directory / "summary.csv"
    out.summary.to_csv(summary_path, index=False)
    files.append(summary_path)
    md_path = directory / "study.md"
    md_path.write_text("\n".join(md) + "\n")
    files.append(md_path)
    if plots:
        files += _plots(out, directory)
    out.files = files


def _save(fig, path: Path) -> Path:
    """Lay out, write at 110 dpi and close a study figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plots(out: StudyResult, directory: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    files = []
    groups: dict[tuple, list] = {}
    for key in out.results:
        groups.setdefault((key[1], key[2]), []).append(key)
    for (payload, plane), keys in groups.items():
        n = out.results[keys[0]].n_links
        fig, axes = plt.subplots(n, 1, sharex=True, figsize=(7, 2.6 * n), squeeze=False)
        for key in keys:
            r = out.results[key]
            for i in range(n):
                axes[i, 0].plot(r.t, r.tau[:, i], label=key[0])
        for i in range(n):
            axes[i, 0].set_ylabel(f"τ_{i + 1} [N m]")
            axes[i, 0].grid(True, alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        axes[-1, 0].set_xlabel("t [s]")
        fig.suptitle(f"Joint torques, payload {payload:g} kg, {plane} plane")
        files.append(_save(fig, directory / f"torques_{payload:g}kg_{plane}.png"))
    for key, r in out.results.items():
        if not np.any(r.tip_deflections) and not np.any(r.deviation_norm):
            continue
        fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
        for i in range(r.n_links):
            axes[0].plot(r.t, 1e3 * r.tip_deflections[:, i], label=f"link {i + 1}")
        axes[0].set_ylabel("tip deflection [mm]")
        axes[0].legend(fontsize=8)
        axes[1].plot(r.t, 1e3 * r.deviation_norm)
        axes[1].set_ylabel("|deviation| [mm]")
        axes[1].set_xlabel("t [s]")
        for ax in axes:
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"Deflections: {key[0]}, payload {key[1]:g} kg, {key[2]} plane")
        files.append(_save(fig, directory / f"deflections_{case_label(*key)}.png"))
    return files


__all__ = ["STEEL_TWO_LINK", "StudyResult", "case_label", "quantity_table", "steel_links", "study"]

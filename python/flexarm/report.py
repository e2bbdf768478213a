"""Self-contained HTML report of a model and one simulation run.

One file, no external resources: figures are embedded as base64 PNG (or
inline SVG), tables are HTML. Contents: model parameters, link modes, arm
natural frequencies (joints locked and free), the response to the model's
torques (the bang-bang manoeuvre of the presets), its PSD with the predicted
frequencies and the resonance table, summary statistics, mode shapes and,
optionally, mode-count convergence.
"""

from __future__ import annotations

import base64
import html
import io
from datetime import datetime, timezone
from typing import Any, Sequence

import pandas as pd

from ._core import __version__
from . import analysis as an
from . import plots

__all__ = ["build_report", "figure_html"]

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 1100px; margin: 2em auto;
       padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.25em; margin-top: 1.8em;
     border-bottom: 1px solid #ddd; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { padding: 0.25em 0.7em; border-bottom: 1px solid #e5e5e5; text-align: right; }
th { background: #f5f5f5; } figure { margin: 1em 0; } figure img, figure svg { max-width: 100%; height: auto; }
figcaption { font-size: 0.9em; color: #555; } .meta { color: #666; font-size: 0.9em; }
code, pre { background: #f6f6f6; padding: 0.1em 0.3em; } pre { padding: 0.6em; overflow-x: auto; }
"""


def figure_html(fig, caption: str = "", fmt: str = "png", dpi: int = 110) -> str:
    """A <figure> with the figure embedded (base64 PNG or inline SVG)."""
    buf = io.BytesIO()
    if fmt == "svg":
        fig.savefig(buf, format="svg")
        svg = buf.getvalue().decode("utf-8")
        body = svg[svg.index("<svg"):]  # drop the XML prolog and DOCTYPE
    elif fmt == "png":
        fig.savefig(buf, format="png", dpi=dpi)
        data = base64.b64encode(buf.getvalue()).decode("ascii")
        body = f'<img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
    else:
        raise ValueError(f"fmt = {fmt!r} is invalid: expected 'png' or 'svg'")
    cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
    return f"<figure>{body}{cap}</figure>"


def _table(df: pd.DataFrame, digits: int = 6) -> str:
    return an.format_table(df, "html", digits)


def _parameters(model) -> str:
    arm = model.arm
    links = pd.DataFrame([{
        "link": i, "length [m]": l.length, "ρ [kg/m]": l.mass_per_length, "EI [N m²]": l.flexural_rigidity,
        "modes": l.modes, "ζ": ", ".join(f"{z:g}" for z in l.damping_ratio) or "0",
        "tip mass [kg]": arm.modes(i).tip_mass, "tip inertia [kg m²]": arm.modes(i).tip_inertia,
        "override": "yes" if (l.tip_mass is not None or l.tip_inertia is not None) else "no",
    } for i, l in enumerate(arm.links)])
    hubs = pd.DataFrame([{"hub": i, "mass [kg]": h.mass, "inertia [kg m²]": h.inertia,
                          "friction [N m s/rad]": h.friction} for i, h in enumerate(arm.hubs)])
    p = arm.payload
    g = arm.gravity
    joints = ""
    if arm.n_elastic:  # elastic joints only (docs/theory.md §21)
        joints = "<h3>Elastic joints</h3>" + _table(pd.DataFrame([{
            "joint": i, "k [N m/rad]": arm.hubs[i].joint.stiffness, "d [N m s/rad]": arm.hubs[i].joint.damping,
            "J_m [kg m²]": arm.hubs[i].joint.rotor_inertia, "r": arm.hubs[i].joint.gear_ratio,
            "J_m r² [kg m²]": arm.hubs[i].joint.reflected_inertia,
            "b_m [N m s/rad]": arm.hubs[i].joint.motor_friction, "rotor": arm.hubs[i].joint.rotor,
        } for i in arm.elastic_joints])) + ("<p>The motor angle q<sub>m</sub> of each drives its link through the "
                                            f"joint spring ({_theory('21')}).</p>")
    return (f"<h3>Links</h3>{_table(links)}<h3>Hubs</h3>{_table(hubs)}{joints}"
            f"<p>Payload: {p.mass:g} kg, {p.inertia:g} kg m². Gravity: ({g[0]:g}, {g[1]:g}) m/s². "
            f"Degrees of freedom N = {arm.dof}. Model: "
            + {"linear": "linear assumed modes (geometry = 'linear')",
               "stiffened": "geometric stiffening (inextensible links, docs/theory.md §8)",
               "exact": "exact geometry (geometric stiffening with the exact tip rotation and curvature, "
                        "docs/theory.md §19)"}[arm.geometry]
            + ".</p>")


def _torque_text(specs: Sequence[dict]) -> str:
    items = []
    for i, s in enumerate(specs):
        params = ", ".join(f"{k} = {v}" for k, v in s.items() if k != "type")
        items.append(f"<li>joint {i}: <code>{html.escape(s['type'])}</code> ({html.escape(params)})</li>")
    return "<ul>" + "".join(items) + "</ul>"


def _simulation_text(traj, settings: dict[str, Any]) -> str:
    """The run's settings, each once: method first (the trajectory's own when it has one)."""
    method = getattr(traj, "method", None) or settings.get("method")
    items = [f"method {method}"] if method else []
    items += [f"{k} = {v}" for k, v in settings.items() if k not in ("q0", "qd0", "method")]
    return ", ".join(items) or "defaults"


def _spectrum_text(res: dict[str, Any]) -> str:
    whole = res["nperseg"] >= res["samples"]
    segs = ("one Hann-windowed segment of" if whole else "half-overlapping Hann-windowed segments of")
    return (f"Welch PSD, {segs} {res['nperseg']} samples ({res['segment_duration']:.4g} s"
            f"{', the whole record' if whole else ''}), linear trend removed; "
            f"frequency resolution {res['resolution']:.4g} Hz (1 / segment duration).")


def _peak_rule_text(res: dict[str, Any]) -> str:
    return (f"A peak is a local maximum of log10 PSD at least {an.PEAK_RELATIVE_HEIGHT:g} × the largest PSD, "
            f"at least {an.PEAK_FLOOR_DECADES:g} decades above the median PSD within "
            f"±{an.PEAK_WINDOW_BINS} bins, and with a prominence of at least {an.PEAK_PROMINENCE_DECADES:g} "
            f"decade within that window. Each peak is matched to the nearest natural frequency (joints free, "
            f"else locked) within {res['tolerance']:.3g} Hz ({an.MATCH_TOLERANCE_BINS:g} resolution bins).")


def _theory(section: str) -> str:
    """docs/theory.md §section, as text: a report is shared, and a link to this machine's copy
    (file:///...) would break there and show the path; the meta line says where the document is."""
    return f"<span class='theory'>{html.escape(f'docs/theory.md §{section}')}</span>"


def build_report(model, traj, torque_specs: Sequence[dict], settings: dict[str, Any], signal: str = "tip[0]",
                 convergence: bool = True, figure_format: str = "png", quiet: bool = True) -> str:
    """HTML text of the report for a loaded model (:class:`flexarm.ModelFile`) and its trajectory."""
    from tqdm.auto import tqdm

    arm = model.arm
    steps = ["modes", "frequencies", "response", "spectrum", "statistics", "convergence"]
    bar = tqdm(total=len(steps), desc="report", disable=quiet, leave=False, delay=1.0)
    parts: list[str] = []
    fig = lambda f, cap: figure_html(f, cap, figure_format)  # noqa: E731

    parts.append(f"<h2>Model</h2><p>{html.escape(model.description or '')} Theory: {_theory('1')}–{_theory('4')}"
                 f"{', ' + _theory('8') if arm.geometric_stiffening else ''}"
                 f"{', ' + _theory('19') if arm.geometry == 'exact' else ''}.</p>"
                 f"<p class='meta'>Source: {html.escape(str(model.source))}</p>{_parameters(model)}")

    parts.append("<h2>Link modes</h2><p>Each link clamped at its joint, with the tip body it sees "
                 f"({_theory('5')}).</p>" + _table(an.mode_table(arm)))
    parts.append(fig(plots.plot_mode_shapes(arm), "Mode shapes of each link, unit modal mass."))
    bar.update()

    held = (" With elastic joints, locked holds the motors (the links restrained by the joint springs) and "
            f"free releases them too ({_theory('21')}).") if arm.n_elastic else ""
    parts.append("<h2>Natural frequencies of the arm</h2><p>Straight arm (q = 0): joints locked "
                 f"(M<sub>δδ</sub>, K<sub>δδ</sub>) and free (full M and K), {_theory('13')}.{held}</p>"
                 + _table(an.natural_frequency_table(arm)))
    bar.update()

    t_end = float(traj.t[-1]) if hasattr(traj, "t") else float(an.as_trajectory(traj).t[-1])
    parts.append(f"<h2>Response</h2><p>Torques:</p>{_torque_text(torque_specs)}"
                 f"<p>Simulation: {html.escape(_simulation_text(traj, settings))}; t = 0 … {t_end:g} s "
                 f"({_theory('11')}).</p>")
    accuracy = an.accuracy_line(traj)
    if accuracy is not None:
        parts.append(f"<p>Accuracy ({_theory('11.1')}): {html.escape(accuracy.lstrip('# ').removeprefix('accuracy: '))}."
                     " The summary statistics give the estimate of every signal.</p>")
    parts.append(fig(plots.plot_response(traj, arm), "Hub angles, tip deflections, torques and end-effector path."))
    if getattr(traj, "elastic_joints", None):
        parts.append(fig(plots.plot_joint_torsions(traj), "Elastic joints: torsion k (q_m − θ) and motor minus "
                                                          "link angle."))
    parts.append(fig(plots.plot_energy(traj, arm), "Kinetic, potential and total energy."))
    parts.append(fig(plots.plot_snapshots(traj, arm), "The deformed arm at evenly spaced times."))
    bar.update()

    samples = len(an.as_trajectory(traj).t)
    if samples < an.MIN_SPECTRUM_SAMPLES:
        parts.append(f"<h2>Spectrum of {html.escape(signal)}</h2><p>The run has {samples} samples: a spectrum "
                     f"needs at least {an.MIN_SPECTRUM_SAMPLES}; simulate longer or record more often.</p>")
    else:
        res = an.resonance_table(traj, arm, signal)
        parts.append(f"<h2>Spectrum of {html.escape(res['label'])}</h2>"
                     f"<p>{html.escape(_spectrum_text(res))} Dashed and dotted lines: natural frequencies at the "
                     "final configuration with the joints locked and free; triangles: resonance peaks found.</p>")
        parts.append(fig(plots.plot_psd(res["f"], res["psd"], {"joints locked": res["table"]["locked [Hz]"],
                                                                "joints free": res["table"]["free [Hz]"]},
                                        res["peaks"], unit=res["unit"], resolution=res["resolution"], label=signal),
                         f"PSD of {signal} [{res['unit']}²/Hz]."))
        parts.append("<h3>Predicted frequencies and the nearest peaks</h3>" + _table(res["table"]))
        parts.append("<h3>Peaks found</h3><p>" + html.escape(_peak_rule_text(res)) + "</p>" + _table(res["peaks"]))
    bar.update()

    parts.append(f"<h2>Summary statistics</h2><p>Quantities of {_theory('6')}.</p>"
                 + _table(an.summary_statistics(traj, arm)))
    bar.update()

    if convergence and any(arm.mode_count(i) for i in range(arm.n_links)):
        conv = an.mode_convergence(arm, range(1, 9), "locked")
        rigid = [i for i in range(arm.n_links) if arm.mode_count(i) == 0]
        note = f" (rigid links {rigid} stay rigid)" if rigid else ""
        parts.append("<h2>Mode-count convergence</h2><p>Arm frequencies (straight arm, joints locked) "
                     f"with 1 … 8 modes per flexible link{note}.</p>" + _table(conv))
        parts.append(fig(plots.plot_mode_convergence(conv), "Frequencies against modes per link."))
    bar.update()
    bar.close()

    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    title = html.escape(f"flexarm report: {model.name}")
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<title>{title}</title><style>{_CSS}</style></head><body>"
            f"<h1>{title}</h1><p class='meta'>flexarm {__version__}, {stamp}; the sections named "
            "docs/theory.md § are those of flexarm's theory document (in its source and installed "
            "with the package as flexarm/theory.md)</p>"
            + "\n".join(parts) + "</body></html>\n")

"""The ``flexarm`` command line (click). Also runs as ``python -m flexarm``.

MODEL is a model file (.toml) or a preset name (``flexarm presets``). Tables
go to standard output (``--format text|markdown|latex|csv``); progress bars,
notes and errors to standard error. Exit status: 0 on success, 2 with a
one-line message on bad input (a missing or malformed model file, a bad
option, an output path that cannot be written: output paths are checked
before any work, see :class:`OutputPath`).
"""

from __future__ import annotations
from pathlib import Path
import click
import numpy as np
from ._core import __version__
from .model_file import TORQUE_TYPES, ModelFileError
from .settings import default as settings_default
from .settings import method_names
from .cli_plan import plan as _plan_command
from .cli_support import (  # noqa: F401  (save_trajectory, write_figures, run_simulation: public)
    CommandError,
    InputError,
    METHOD_NAMES,
    OutputPath,
    _Cli,
    _Progress,
    _echo_accuracy,
    _echo_table,
    _figure_suffixes,
    _format_option,
    _input_errors,
    _is_quiet,
    _load,
    _model_kind,
    _note,
    _numbers,
    _extra_keywords,
    _quiet_option,
    _torques_for,
    run_simulation,
    save_trajectory,
    write_figures,
    DEFAULT_T_END,
)


# ---------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------


@click.group(name="flexarm", cls=_Cli, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("-q", "--quiet", is_flag=True, help="No progress bars or notes, for every command.")
@click.option("--geometry", type=click.Choice(["linear", "stiffened", "exact"]), default=None,
              help="Override the model file's geometry for every command: linear (the classical assumed-mode "
                   "model), stiffened (geometric stiffening, docs/theory.md §8) or exact (exact tip rotation "
                   "and curvature, docs/theory.md §19).")
@click.option("--geometric-stiffening/--linear", "stiffening", default=None,
              help="The earlier spelling of --geometry stiffened / --geometry linear.")
@click.version_option(version=__version__, prog_name="flexarm", message="%(prog)s %(version)s")
@click.pass_context
def cli(ctx, quiet, geometry, stiffening):
    """Dynamics of planar robot arms with flexible links.

    MODEL is a TOML model file or a preset name (see `flexarm presets`).
    """
    if stiffening is not None:
        spelled = "stiffened" if stiffening else "linear"
        if geometry is not None and geometry != spelled:
            raise click.UsageError(f"--{'geometric-stiffening' if stiffening else 'linear'} contradicts "
                                   f"--geometry {geometry}: give only --geometry")
        geometry = spelled
    ctx.obj = {"quiet": quiet, "geometry": geometry}


@cli.command()
@_format_option
@_quiet_option
def presets(fmt, quiet):
    """List the built-in model presets."""
    import pandas as pd

    from .presets import list_presets, preset_path

    rows = []
    for name in list_presets():
        model = _load(name)
        arm = model.arm
        rows.append({"name": name, "links": arm.n_links,
                     "modes": "+".join(str(arm.mode_count(i)) for i in range(arm.n_links)),
                     "description": model.description, "file": preset_path(name).name})
    _echo_table(pd.DataFrame(rows, columns=["name", "links", "modes", "description", "file"]), fmt)


@cli.command()
@click.argument("model")
@_format_option
@click.option("--plot", "plot_path", type=OutputPath("file", _figure_suffixes),
              help="Also save the mode shapes figure (.png, .svg or .pdf).")
@_quiet_option
@_input_errors
def modes(model, fmt, plot_path, quiet):
    """Modes of each link: λ = βl, frequencies and the tip body each link sees."""
    from .analysis import mode_table

    quiet = _is_quiet(quiet)
    m = _load(model)
    _echo_table(mode_table(m.arm), fmt, f"# {m.name}: link modes (clamped, with tip body)", quiet)
    if plot_path is not None:
        from .plots import plot_mode_shapes

        plot_mode_shapes(m.arm, plot_path)
        _note(quiet, f"wrote {plot_path}")


@cli.command()
@click.argument("model")
@click.option("--joints", type=click.Choice(["locked", "free", "both"]), default="both", show_default=True,
              help="Joints locked (M_δδ, K_δδ) or free (full M, K); elastic joints: motors held or free.")
@click.option("--q", "q_values", help="Configuration q as comma-separated numbers (default: straight arm).")
@click.option("--spin", type=float, default=0.0, show_default=True,
              help="The arm turning rigidly about joint 1 at this rate [rad/s] (joint angles held at --q); "
                   "a negative frequency marks a divergent mode.")
@_format_option
@_quiet_option
@_input_errors
def frequencies(model, joints, q_values, spin, fmt, quiet):
    """Natural frequencies [Hz] of the assembled arm at a configuration, optionally spinning."""
    import pandas as pd

    from .analysis import natural_frequency_table

    quiet = _is_quiet(quiet)
    m = _load(model)
    q = None
    if q_values:
        try:
            q = np.array([float(x) for x in q_values.split(",")])
        except ValueError:
            raise InputError(f"--q {q_values!r}: expected {m.arm.dof} comma-separated numbers") from None
        if q.size != m.arm.dof:
            raise InputError(f"--q has {q.size} values: expected arm.dof = {m.arm.dof} (joint angles, then modes, then motor angles)")
    if not np.isfinite(spin):
        raise InputError(f"--spin {spin!r}: expected a finite rate [rad/s]")
    table = natural_frequency_table(m.arm, q, spin)  # ValueError when no steady deflection exists
    if joints != "both":
        table = pd.DataFrame({"mode": table["mode"], f"{joints} [Hz]": table[f"{joints} [Hz]"]})
    where = "straight arm" if q is None else "q = (" + ", ".join(f"{x:g}" for x in q) + ")"
    if spin:
        where += f", spinning at {spin:g} rad/s"
    where += ", " + _model_kind(m.arm)
    _echo_table(table, fmt, f"# {m.name}: natural frequencies, {where}", quiet)


torque_help = ("Torque of one joint, once per joint in order: TYPE[:key=value,...] with TYPE one of "
               + ", ".join(TORQUE_TYPES) + "; e.g. bang-bang:amplitude=0.5,switch_time=0.5,end_time=1. "
               "Default: the model's [[torques]].")


@cli.command()
@click.argument("model")
@click.option("--torque", "torque_options", multiple=True, metavar="SPEC", help=torque_help)
@click.option("--t-end", type=float, help="End time [s] (default: the model's [simulation] t_end).")
@click.option("--dt", type=float, help="Fixed time step [s] (output spacing for dopri5).")
@click.option("--tolerance", type=float,
              help="Accuracy target: the step is chosen so that every signal's estimated error is at most this "
                   "fraction of its range (default 1e-3 when neither --dt nor the model gives a step).")
@click.option("--output-dt", type=float, help="Output spacing [s] of the tolerance mode (default 1 ms).")
@click.option("--method", type=click.Choice(METHOD_NAMES),
              help="Integrator (default: the model's; else rk4 with --dt, and with a tolerance the one chosen for "
                   "the arm: rk4, rk8 for modes faster than the output grid, generalized_alpha for damped stiff ones).")
@click.option("--rho-inf", type=float, default=None,
              help="generalized_alpha's spectral radius at infinite frequency, in [0, 1] "
                   f"(default {settings_default('rho_inf')}).")
@click.option("--tangent", type=click.Choice(["exact", "modified"]), default=None,
              help="generalized_alpha's Newton matrix: exact (every term, the default) or modified (the "
                   "inertial forces' tangent left out).")
@click.option("--clip-torques/--no-clip-torques", default=None,
              help="Clip every joint torque to its hub's torque_limit during the run (default: the model's "
                   "[simulation] clip_torques, else no clipping).")
@click.option("--record-every", type=int, help="Record every k-th step.")
@click.option("--out", "out_path", type=OutputPath("file", (".npz", ".csv")),
              help="Save the trajectory (.npz or .csv).")
@click.option("--plot", "plot_path", type=OutputPath("file", _figure_suffixes),
              help="Save the response figure (.png, .svg or .pdf).")
@click.option("--figures", "figures_dir", type=OutputPath("dir"),
              help="Write all standard figures (angles, deflections, path, torques, energy, PSD, snapshots).")
@click.option("--animate", "anim_path", type=OutputPath("file", (".gif", ".mp4")),
              help="Write an animation (.gif; .mp4 needs ffmpeg).")
@_format_option
@_quiet_option
@_input_errors
def simulate(model, torque_options, t_end, dt, tolerance, output_dt, method, rho_inf, tangent, clip_torques,
             record_every,
             out_path, plot_path, figures_dir, anim_path, fmt, quiet):
    """Simulate the arm under joint torques and print summary statistics."""
    from .analysis import summary_statistics
    from .model_file import dumps_toml

    quiet = _is_quiet(quiet)
    m = _load(model)
    specs, torques = _torques_for(m, torque_options, quiet)
    traj, settings = run_simulation(m, torques, t_end, dt, method, record_every, quiet, rho_inf=rho_inf,
                                    tolerance=tolerance, output_dt=output_dt, clip_torques=clip_torques,
                                    tangent=tangent)
    _echo_table(summary_statistics(traj, m.arm), fmt, f"# {m.name}: simulation summary ({_model_kind(m.arm)})", quiet)
    _echo_accuracy(traj, quiet, fmt)
    if out_path is not None:
        data = m.to_dict()
        data["torques"] = specs
        data["simulation"] = {k: v for k, v in settings.items()}
        save_trajectory(traj, m.arm, out_path, dumps_toml(data))
        _note(quiet, f"wrote {out_path}")
    if plot_path is not None:
        from .plots import plot_response

        plot_response(traj, m.arm, plot_path, title=f"{m.name}: response")
        _note(quiet, f"wrote {plot_path}")
    if figures_dir is not None:
        paths = write_figures(traj, m.arm, figures_dir, quiet=quiet)
        _note(quiet, f"wrote {len(paths)} figures to {figures_dir}")
    if anim_path is not None:
        from .plots import animate

        try:
            with _Progress(quiet, "animating"):
                animate(traj, m.arm, anim_path)
        except RuntimeError as err:
            raise InputError(str(err)) from err
        _note(quiet, f"wrote {anim_path}")


def _frequency_table_options(fn):
    """The options of the frequency-table commands (convergence, payload-sweep): joints, count, the
    figure, the table format and the quiet flag, with the input errors as usage errors."""
    for option in reversed([
            click.option("--joints", type=click.Choice(["locked", "free"]), default="locked", show_default=True),
            click.option("--count", type=click.IntRange(1, 40), help="Frequencies to tabulate (default 2 × links)."),
            click.option("--plot", "plot_path", type=OutputPath("file", _figure_suffixes), help="Save the figure."),
            _format_option, _quiet_option, _input_errors]):
        fn = option(fn)
    return fn


@cli.command()
@click.argument("model")
@click.option("--max-modes", type=click.IntRange(1, 20), default=8, show_default=True,
              help="Largest number of modes per link.")
@_frequency_table_options
def convergence(model, max_modes, joints, count, plot_path, fmt, quiet):
    """Arm frequencies as the modes per link grow from 1 to --max-modes."""
    from .analysis import mode_convergence

    quiet = _is_quiet(quiet)
    m = _load(model)
    with _Progress(quiet, "mode counts", total=max_modes, unit="count") as bar:
        table = mode_convergence(m.arm, range(1, max_modes + 1), joints, count, progress=bar.update)
    _echo_table(table, fmt, f"# {m.name}: frequencies vs modes per link (joints {joints}, straight arm)", quiet)
    if plot_path is not None:
        from .plots import plot_mode_convergence

        plot_mode_convergence(table, plot_path)
        _note(quiet, f"wrote {plot_path}")


@cli.command("payload-sweep")
@click.argument("model")
@click.option("--masses", default="0,0.05,0.1,0.2,0.5,1,2", show_default=True,
              help="Payload masses [kg], comma-separated.")
@_frequency_table_options
def payload_sweep(model, masses, joints, count, plot_path, fmt, quiet):
    """Arm frequencies against the payload mass (payload inertia kept)."""
    from .analysis import payload_sweep as sweep

    quiet = _is_quiet(quiet)
    m = _load(model)
    try:
        values = [float(x) for x in masses.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"--masses {masses!r}: expected comma-separated numbers [kg]") from None
    with _Progress(quiet, "payloads", total=len(values), unit="mass") as bar:
        table = sweep(m.arm, values, joints, count, progress=bar.update)
    _echo_table(table, fmt, f"# {m.name}: frequencies vs payload (joints {joints}, straight arm)", quiet)
    if plot_path is not None:
        from .plots import plot_payload_sweep

        plot_payload_sweep(table, plot_path)
        _note(quiet, f"wrote {plot_path}")


@cli.command()
@click.argument("model")
@click.option("--outputs", type=click.Choice(["state", "joints", "tips"]), default="tips", show_default=True,
              help="Rows of C: the full state, the hub angles, or hub angles and tip deflections.")
@click.option("--out", "out_path", type=OutputPath("file", (".npz",)), required=True,
              help="Write A, B, C, D (.npz).")
@_quiet_option
@_input_errors
def linearize(model, outputs, out_path, quiet):
    """Linear state-space model about the straight arm at rest (A, B, C, D to .npz)."""
    from .analysis import state_space

    quiet = _is_quiet(quiet)
    if out_path.suffix.lower() != ".npz":
        raise InputError(f"--out {out_path}: expected a file name ending in .npz")
    m = _load(model)
    ss = state_space(m.arm, outputs=outputs)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    with open(out_path, "wb") as fh:  # the name as given (np.savez appends .npz to "ss.NPZ")
        np.savez(fh, A=ss["A"], B=ss["B"], C=ss["C"], D=ss["D"], state_names=np.array(ss["state_names"]),
                 output_names=np.array(ss["output_names"]))
    eig = np.linalg.eigvals(ss["A"])
    click.echo(f"states {ss['A'].shape[0]}, inputs {ss['B'].shape[1]}, outputs {ss['C'].shape[0]}, "
               f"max |Re λ| {np.max(np.abs(eig.real)):.6g} 1/s, max |Im λ|/2π {np.max(np.abs(eig.imag)) / (2 * np.pi):.6g} Hz")
    _note(quiet, f"wrote {out_path}")


@cli.command(context_settings={"ignore_unknown_options": True, "allow_extra_args": True})
@click.argument("model")
@click.option("--payloads", help="Payload masses [kg], comma-separated (default: flexarm.study's).")
@click.option("--planes", type=click.Choice(["horizontal", "vertical", "both"]), default="both", show_default=True)
@click.option("--cases", help="Comma-separated cases such as rigid-rigid,flexible-rigid, or 'all' "
              "(default: flexarm.study's).")
@click.option("--out", "out_dir", type=OutputPath("dir"),
              help="Directory for the study's tables, study.md and plots.")
@click.option("--no-plots", is_flag=True, help="Tables only (with --out).")
@_format_option
@_quiet_option
@click.pass_context
@_input_errors
def study(ctx, model, payloads, planes, cases, out_dir, no_plots, fmt, quiet):
    """Rigid vs flexible study of the model's links and hubs (runs flexarm.study).

    Links are made rigid or flexible per case; flexible links keep the
    model's mode counts. Extra --key value options are passed to
    flexarm.study as keywords, values read as TOML (numbers, "strings",
    [lists]), e.g. --duration 1.0 --steps 100.
    """
    from .study import study as run_study

    quiet = _is_quiet(quiet)
    m = _load(model)
    arm = m.arm
    kwargs = _extra_keywords(ctx.args)
    # the model's hubs, mode counts and geometric level unless an extra --key gives them
    kwargs.setdefault("hubs", list(arm.hubs))
    kwargs.setdefault("modes", [max(1, arm.mode_count(i)) for i in range(arm.n_links)])
    kwargs.setdefault("geometry", arm.geometry)
    kwargs["planes"] = ["horizontal", "vertical"] if planes == "both" else [planes]
    if payloads:
        try:
            kwargs["payloads"] = [float(x) for x in payloads.split(",") if x.strip()]
        except ValueError:
            raise InputError(f"--payloads {payloads!r}: expected comma-separated numbers [kg]") from None
    if cases:
        kwargs["cases"] = "all" if cases == "all" else [c.strip() for c in cases.split(",") if c.strip()]
    if out_dir is not None:
        kwargs["out_dir"] = out_dir
        kwargs["plots"] = not no_plots
    with _Progress(quiet, "study"):
        try:
            result = run_study(list(arm.links), **kwargs)
        except TypeError as err:  # an unknown extra --key
            raise InputError(f"flexarm.study: {err}") from err
    _echo_table(result.summary, fmt, f"# {m.name}: rigid vs flexible (summary; flexible: {_model_kind(m.arm)})", quiet)
    if out_dir is not None:
        _note(quiet, f"wrote {len(result.files)} files to {out_dir}")


@cli.command()
@click.argument("model")
@click.option("-o", "--output", "out_path", type=OutputPath("file", (".html", ".htm")), required=True,
              help="The HTML file to write.")
@click.option("--torque", "torque_options", multiple=True, metavar="SPEC", help=torque_help)
@click.option("--t-end", type=float, help="End time [s].")
@click.option("--dt", type=float, help="Fixed time step [s].")
@click.option("--tolerance", type=float, help="Accuracy target (fraction of each signal's range; default 1e-3).")
@click.option("--output-dt", type=float, help="Output spacing [s] of the tolerance mode (default 1 ms).")
@click.option("--method", type=click.Choice(METHOD_NAMES))
@click.option("--rho-inf", type=float, default=None,
              help="generalized_alpha's spectral radius at infinite frequency, in [0, 1] "
                   f"(default {settings_default('rho_inf')}).")
@click.option("--tangent", type=click.Choice(["exact", "modified"]), default=None,
              help="generalized_alpha's Newton matrix (default exact).")
@click.option("--clip-torques/--no-clip-torques", default=None,
              help="Clip every joint torque to its hub's torque_limit (default: the model's, else no clipping).")
@click.option("--signal", default="tip[0]", show_default=True, help="Signal whose PSD is shown.")
@click.option("--convergence/--no-convergence", default=True, show_default=True,
              help="Include the mode-count convergence table (1…8 modes per link).")
@click.option("--svg", is_flag=True, help="Embed SVG figures instead of PNG.")
@_quiet_option
@_input_errors
def report(model, out_path, torque_options, t_end, dt, tolerance, output_dt, method, rho_inf, tangent, clip_torques,
           signal, convergence, svg, quiet):
    """A self-contained HTML report: modes, frequencies, bang-bang response, PSD."""
    from .report import build_report

    quiet = _is_quiet(quiet)
    if out_path.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"-o {out_path}: expected a file name ending in .html")
    m = _load(model)
    specs, torques = _torques_for(m, torque_options, quiet)
    traj, settings = run_simulation(m, torques, t_end, dt, method, None, quiet, rho_inf=rho_inf, tolerance=tolerance,
                                    output_dt=output_dt, clip_torques=clip_torques, tangent=tangent)
    html = build_report(m, traj, specs, settings, signal=signal, convergence=convergence,
                        figure_format="svg" if svg else "png", quiet=quiet)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out_path.write_text(html, encoding="utf-8")
    _note(quiet, f"wrote {out_path}")


@cli.command()
@click.argument("model")
@click.option("--move", "move_text", required=True, metavar="θ1,θ2,...",
              help="Target joint angles [rad] of the rest-to-rest move from the straight arm.")
@click.option("--shaper", "kind", type=click.Choice(["zv", "zvd", "zvdd", "ei"]), default="zvd", show_default=True,
              help="Input shaper designed on the closed loop's lightly damped modes at the target.")
@click.option("--kp", "kp_text", metavar="KP[,KP...]",
              help="Joint PD stiffness [N m/rad], one value or one per joint (default: bandwidth a quarter of "
                   "the first free-arm frequency).")
@click.option("--kd", "kd_text", metavar="KD[,KD...]", help="Joint PD damping [N m s/rad], one or one per joint.")
@click.option("--lqr", "with_lqr", is_flag=True, help="Also run an LQR state feedback on the linearisation.")
@click.option("--duration", type=float, default=20.0, show_default=True, help="Simulated time [s].")
@click.option("--settle-band", type=float, default=0.02, show_default=True,
              help="Move time: every joint within this fraction of the largest |move| of its target.")
@click.option("--out", "out_dir", type=OutputPath("dir"),
              help="Directory for the figure shape.png and the table shape.csv.")
@_format_option
@_quiet_option
@_input_errors
def shape(model, move_text, kind, kp_text, kd_text, with_lqr, duration, settle_band, out_dir, fmt, quiet):
    """Unshaped step vs shaped (and LQR) rest-to-rest moves under joint PD: move time, peak torque,
    peak and residual tip deflection."""
    from .control import compare_moves, plot_moves

    quiet = _is_quiet(quiet)
    m = _load(model)
    n = m.arm.n_links
    move = _numbers("--move", move_text, n, "target joint angles [rad]")
    kp = _numbers("--kp", kp_text, n, "N m/rad")
    kd = _numbers("--kd", kd_text, n, "N m s/rad")
    if kp is not None and np.any(kp < 0) or kd is not None and np.any(kd < 0):
        raise InputError("--kp/--kd: expected gains >= 0")
    with _Progress(quiet, "simulating"):
        table, trajectories, shaper = compare_moves(m.arm, move, kind, kp, kd, with_lqr, duration, settle_band)
    _note(quiet, f"shaper: {shaper!r}")
    _echo_table(table, fmt, f"# {m.name}: rest-to-rest move to ({', '.join(f'{x:g}' for x in move)}) rad", quiet)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        plot_moves(trajectories, move, out_dir / "shape.png")
        table.to_csv(out_dir / "shape.csv", index=False)
        _note(quiet, f"wrote {out_dir / 'shape.png'} and {out_dir / 'shape.csv'}")


@cli.command()
@click.argument("model")
@click.argument("data", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--params", "params_text", required=True, metavar="NAME[,NAME...]",
              help="Parameters to fit, names of Arm.parameter_names(), e.g. links[0].rigidity_scale,payload.mass.")
@click.option("--method", type=click.Choice(["auto", "linear", "output-error"]), default="auto", show_default=True,
              help="Least squares on the regressor, output error, or the first as the second's start.")
@click.option("--noise", "noise_text", metavar="SIGNAL=SIGMA[,...]",
              help="Noise levels (standard deviations) of the signals, overriding the file's '# noise:' line.")
@click.option("--out", "out_path", required=True, type=OutputPath("file", (".toml",)),
              help="Fitted model file (.toml); the report (.md, .csv, .png) goes beside it.")
@_quiet_option
@_input_errors
def identify(model, data, params_text, method, noise_text, out_path, quiet):
    """Fit model parameters to measured data (DATA.csv: t, tau[i] and signals; docs/identification.md)."""
    from .identification import identify as fit, read_csv
    from .identification.report import write_report

    quiet = _is_quiet(quiet)
    m = _load(model)
    noise = {}
    for item in (noise_text or "").split(","):
        if item.strip():
            k, _, v = item.partition("=")
            try:
                noise[k.strip()] = float(v)
            except ValueError:
                raise InputError(f"--noise item {item!r} is invalid: expected SIGNAL=SIGMA") from None
    measurements = read_csv(data, noise)
    names = [p.strip() for p in params_text.split(",") if p.strip()]
    with _Progress(quiet, "identifying"):
        result = fit(m.arm, measurements, names, method=method)
    from .model_file.writer import _write_text, dumps_toml

    fitted = m.to_dict()
    fitted.update(result.arm.to_dict())
    fitted["description"] = (f"{m.description} " if m.description else "") + f"Fitted to {data.name}: {', '.join(names)}."
    out_path.parent.mkdir(parents=True, exist_ok=True)
    _write_text(dumps_toml(fitted), out_path)
    report = out_path.with_name(out_path.stem + "-report.md")
    write_report(result, measurements, report, out_path.with_name(out_path.stem + "-signals.png"), m.name)
    click.echo(result.summary())
    _note(quiet, f"wrote {out_path}, {report} (table also as .csv) and {out_path.stem}-signals.png")


cli.add_command(_plan_command)


def main(argv: list[str] | None = None) -> None:
    """Console script entry point ``flexarm``."""
    cli.main(args=argv, prog_name="flexarm")


if __name__ == "__main__":  # pragma: no cover
    main()

"""Support of the ``flexarm`` command line: errors and exit codes, output paths checked before
any work, progress bars, model loading, and the run helper that applies the command-line settings
over a model file's ``[simulation]`` table. The commands themselves are in :mod:`flexarm.cli`."""

from __future__ import annotations

import inspect
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Any

import click
import numpy as np

from . import _core
from ._core import __version__
from .model_file import TORQUE_TYPES, ModelFileError
from .settings import default as settings_default
from .settings import method_names

TABLE_FORMATS = ["text", "markdown", "latex", "csv"]
DEFAULT_T_END = 2.0  # [s] when neither the model nor the command line gives one
METHOD_NAMES = list(method_names())  # canonical names and aliases, from the library's one list


class InputError(click.ClickException):
    """Bad input from the user: exit status 2, one line."""

    exit_code = 2

    def __init__(self, message: str):
        super().__init__(message)
        self.ctx = click.get_current_context(silent=True)


class CommandError(click.ClickException):
    """A command that cannot run (not the user's input): exit status 1, one line."""

    def __init__(self, message: str):
        super().__init__(message)
        self.ctx = click.get_current_context(silent=True)


# click >= 8.2 raises this (a UsageError) for a group called without a command; 8.1 prints the help itself.
_NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", None)


class _Cli(click.Group):
    """A group whose errors are one line on stderr: ``flexarm <command>: error: ...``."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("default")
                warnings.showwarning = _show_warning_once({})
                rv = super().main(args, prog_name or "flexarm", complete_var, standalone_mode=False, **extra)
        except click.ClickException as err:
            if _NO_ARGS_IS_HELP is not None and isinstance(err, _NO_ARGS_IS_HELP):
                click.echo(err.format_message(), err=True)  # the help as click lays it out, not one line
                sys.exit(err.exit_code)
            ctx = getattr(err, "ctx", None)
            where = ctx.command_path if ctx is not None else "flexarm"
            message = " ".join(err.format_message().split())
            hint = f" (see {where} --help)" if isinstance(err, click.UsageError) else ""
            click.echo(f"{where}: error: {message}{hint}", err=True)
            sys.exit(err.exit_code)
        except click.exceptions.Abort:
            click.echo("flexarm: aborted", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)


def _show_warning_once(seen: dict):
    """warnings.showwarning for the command line: ``flexarm: warning: <message>`` on one line, each
    message once (not Python's source line, and not once per place that warns)."""
    def show(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if text not in seen:
            seen[text] = True
            click.echo(f"flexarm: warning: {text}", err=True)

    return show


def _input_errors(fn):
    """Turn ModelFileError / ValueError (bad input, named by the core) and OSError (a path that
    cannot be read or written) into exit status 2 with one line."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (ModelFileError, ValueError) as err:
            raise InputError(" ".join(str(err).split())) from err
        except OSError as err:
            raise InputError(_os_error_text(err)) from err

    return wrapper


def _os_error_text(err: OSError) -> str:
    reason = err.strerror or type(err).__name__
    where = err.filename if err.filename is not None else None
    if where is None:
        return f"cannot write the output: {' '.join(str(err).split()) or reason}"
    return f"cannot write {where}: {reason}; expected a path in a writable directory"


def _blocking_ancestor(path: Path) -> tuple[Path, str] | None:
    """The first existing ancestor of path when it is not a writable directory: (it, why).

    Writability is probed by creating (and at once removing) a temporary file there: permission
    bits do not tell for root, read-only mounts or pseudo file systems.
    """
    import os
    import tempfile

    for parent in [path.parent, *path.parent.parents]:
        if parent.exists():
            if not parent.is_dir():
                return parent, "is a file, not a directory"
            try:
                fd, probe = tempfile.mkstemp(prefix=".flexarm-probe-", dir=parent)
            except OSError as err:
                return parent, f"is a directory that cannot be written ({err.strerror or err})"
            os.close(fd)
            os.unlink(probe)
            return None
    return None


class OutputPath(click.Path):
    """A path to write: checked before any work (no directory where a file goes and the reverse,
    no regular file among its parents, a writable directory, a known suffix).

    kind "file" or "dir"; suffixes: the accepted file name endings (lower case), or a callable
    returning them (read when an option is given, so the plotting module loads only then).
    """

    def __init__(self, kind: str = "file", suffixes=None):
        super().__init__(dir_okay=kind == "dir", file_okay=kind == "file", path_type=Path)
        self.kind = kind
        self.suffixes = suffixes

    def convert(self, value, param, ctx):
        import os

        path = super().convert(value, param, ctx)
        suffixes = self.suffixes() if callable(self.suffixes) else self.suffixes
        if suffixes and path.suffix.lower() not in suffixes:
            names = list(suffixes)
            ending = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
            self.fail(f"{path}: expected a file name ending in {ending}", param, ctx)
        blocked = _blocking_ancestor(path)
        if blocked is not None:
            self.fail(f"{path}: {blocked[0]} {blocked[1]}", param, ctx)
        if path.exists() and not os.access(path, os.W_OK):
            self.fail(f"{path}: exists and cannot be written", param, ctx)
        return path


def _figure_suffixes():
    from .plots import FIGURE_FORMATS

    return tuple(FIGURE_FORMATS)


def _quiet_option(fn):
    return click.option("-q", "--quiet", is_flag=True, help="No progress bars or notes (tables and files only).")(fn)


def _is_quiet(quiet: bool) -> bool:
    ctx = click.get_current_context()
    root = ctx.find_root()
    return bool(quiet or (root.obj or {}).get("quiet"))


def _note(quiet: bool, text: str) -> None:
    if not quiet:
        click.echo(text, err=True)


def _format_option(fn):
    return click.option("--format", "fmt", type=click.Choice(TABLE_FORMATS), default="text", show_default=True,
                        help="Table format on standard output.")(fn)


def _load(model: str):
    """The model file or preset, with the group's --geometry (or --geometric-stiffening/--linear) applied."""
    from .model_file import load_model, model_from_dict

    m = load_model(model)
    root = click.get_current_context().find_root()
    override = (root.obj or {}).get("geometry")
    if override is not None and override != m.arm.geometry:
        data = m.to_dict()
        data.pop("geometric_stiffening", None)
        data["geometry"] = override
        m = model_from_dict(data, source=str(m.source), name=m.name)
    return m


def _model_kind(arm) -> str:
    """How the summaries name the model (docs/theory.md §8, §19, §21)."""
    kind = {"linear": "linear model (no geometric stiffening)", "stiffened": "geometric stiffening",
            "exact": "exact geometry (geometric stiffening, exact tip rotation and curvature)"}[arm.geometry]
    if arm.n_elastic:  # rigid-joint arms: the text as before
        ids = ", ".join(str(i) for i in arm.elastic_joints)
        kind += f"; elastic joint{'s' if arm.n_elastic > 1 else ''} {ids} (locked: motors held)"
    return kind


def _echo_table(table, fmt: str, title: str | None = None, quiet: bool = False) -> None:
    from .analysis import format_table

    if title and fmt == "text" and not quiet:
        click.echo(title)
    click.echo(format_table(table, fmt), nl=False)


class _Progress:
    """tqdm bar on stderr, shown only for work that lasts over a second.

    With ``total`` it counts steps; without, it shows the elapsed time of one
    long call (updated from a thread while the C++ core runs).
    """

    def __init__(self, quiet: bool, desc: str, total: int | None = None, unit: str = "step"):
        from tqdm.auto import tqdm

        if total is None:  # an elapsed-time line only makes sense on a terminal
            quiet = quiet or not sys.stderr.isatty()
        self._bar = tqdm(total=total, desc=desc, unit=unit, disable=quiet, file=sys.stderr, leave=False,
                         delay=1.0, bar_format=None if total else "{desc}: {elapsed}")
        self._stop = threading.Event()
        self._thread = None
        if total is None and not quiet:
            self._thread = threading.Thread(target=self._tick, daemon=True)

    def _tick(self):
        while not self._stop.wait(0.25):
            self._bar.refresh()

    def update(self, k: int = 1):
        self._bar.update(k)

    def __enter__(self):
        if self._thread is not None:
            self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self._bar.close()
        return False


# ---------------------------------------------------------------------------
# Simulation glue (flexarm.simulate is the C++ loop; this only gathers settings)
# ---------------------------------------------------------------------------


def _torques_for(model, torque_options: tuple[str, ...], quiet: bool):
    from .model_file import make_torques, parse_torque_option

    n = model.arm.n_links
    if torque_options:
        if len(torque_options) != n:
            raise InputError(f"--torque given {len(torque_options)} times for {n} joints: "
                             f"give one --torque per joint, in joint order")
        specs = [parse_torque_option(t, "--torque", f"torques[{i}]") for i, t in enumerate(torque_options)]
        return specs, make_torques(specs, "--torque")
    if model.torques is not None:
        return model.torques, model.make_torques()
    _note(quiet, "note: no --torque and no [[torques]] in the model: every joint at zero torque")
    specs = [{"type": "constant", "value": 0.0} for _ in range(n)]
    return specs, make_torques(specs, "<default>")


def run_simulation(model, torques, t_end=None, dt=None, method=None, record_every=None, quiet=True, rho_inf=None,
                   tolerance=None, output_dt=None, clip_torques=None, tangent=None):
    """flexarm.simulate with the model's [simulation] settings overridden by the given ones.

    A step (--dt or [simulation] dt) runs the fixed-step mode; otherwise the tolerance-driven mode
    (--tolerance or [simulation] tolerance, default ``flexarm._core.default_tolerance``). A --dt given
    on the command line overrides a model's tolerance, and a --tolerance a model's dt.

    Returns the trajectory and the settings of the run (everything given, so that a model
    file's [simulation] table written from them reproduces the run)."""
    from .simulation import simulate

    settings = dict(model.simulation)
    if dt is not None and tolerance is not None:
        raise InputError("--dt and --tolerance are both given: give --dt for a fixed step or --tolerance for an "
                         "accuracy target, not both")
    if dt is not None:
        for key in ("tolerance", "output_dt"):
            settings.pop(key, None)
    if tolerance is not None:
        for key in ("dt", "record_every"):
            settings.pop(key, None)
    for key, value in (("t_end", t_end), ("dt", dt), ("method", method), ("record_every", record_every),
                       ("rho_inf", rho_inf), ("tolerance", tolerance), ("output_dt", output_dt),
                       ("clip_torques", clip_torques), ("tangent", tangent)):
        if value is not None:
            settings[key] = value
    if rho_inf is not None:
        given_method = settings.get("method")
        canonical = method_names().get(given_method) if isinstance(given_method, str) else None
        if canonical != "generalized_alpha":
            used = (f"--method {given_method}" if method is not None else
                    f"the model's method {given_method}" if given_method is not None else
                    "a method chosen for the tolerance (which runs generalized_alpha, if at all, at rho_inf = 1)"
                    if "dt" not in settings else "the default method rk4")
            raise InputError(f"--rho-inf = {rho_inf:g} has no effect with {used}: it is generalized_alpha's "
                             "numerical damping; add --method generalized_alpha, or drop --rho-inf")
    if "dt" in settings and "tolerance" in settings:
        raise InputError("the model's [simulation] gives both dt and tolerance: keep one (dt: a fixed step; "
                         "tolerance: an accuracy target, the step chosen)")
    if "t_end" not in settings:
        settings["t_end"] = DEFAULT_T_END
        _note(quiet, f"note: no --t-end and no [simulation] t_end in the model: t_end = {DEFAULT_T_END:g} s")
    if "dt" not in settings:
        if "tolerance" not in settings:
            settings["tolerance"] = _core.default_tolerance
            _note(quiet, "note: no --dt/--tolerance and no [simulation] dt/tolerance in the model: "
                         f"tolerance = {settings['tolerance']:g} of each signal's range")
    else:
        settings.setdefault("method", settings_default("method"))
    params = inspect.signature(simulate).parameters
    kwargs = {k: v for k, v in settings.items() if k in params}
    for k in ("q0", "qd0"):
        if k in kwargs:
            kwargs[k] = np.asarray(kwargs[k], dtype=float)
    given = {key for key, value in (("t_end", t_end), ("dt", dt), ("method", method), ("record_every", record_every),
                                    ("rho_inf", rho_inf), ("tolerance", tolerance), ("output_dt", output_dt))
             if value is not None}
    try:
        with _Progress(quiet, "simulating"):
            traj = simulate(model.arm, torques, **kwargs)
    except ValueError as err:
        raise InputError(_named_as_given(" ".join(str(err).split()), given)) from err
    return traj, settings


def _named_as_given(message: str, given: set[str]) -> str:
    """A setting's error named the way the user gave it: ``--t-end = -1 is invalid: ...`` for an
    option, ``[simulation] t_end = -1 ...`` for the model file's table (simulate names the keyword)."""
    name = message.split(" = ", 1)[0] if " = " in message else ""
    if not name.isidentifier():
        return message
    if name in given:
        return "--" + name.replace("_", "-") + message[len(name):]
    if name in _SIMULATION_KEYS:
        return f"[simulation] {message}"
    return message


# The [simulation] keys run_simulation passes to simulate by name (an error naming one names the table).
_SIMULATION_KEYS = frozenset({"t_end", "dt", "method", "record_every", "rho_inf", "tolerance", "output_dt",
                              "clip_torques", "tangent", "rtol", "atol", "q0", "qd0", "check_stability"})


def _echo_accuracy(traj, quiet: bool, fmt: str = "text") -> None:
    """The ``# accuracy: ...`` line of a tolerance-driven run (stderr unless the table is text)."""
    from .analysis import accuracy_line

    line = accuracy_line(traj)
    if line is not None and not quiet:
        click.echo(line, err=fmt != "text")  # keeps csv/markdown/... output parseable


def save_trajectory(traj, arm, path: Path, model_toml: str | None = None) -> Path:
    """``--out``: :func:`flexarm.export.export_trajectory` with the error as a usage error."""
    from .export import export_trajectory

    try:
        return export_trajectory(traj, arm, path, model_toml)
    except ValueError as err:
        raise InputError(f"--out {err}") from None


def write_figures(traj, arm, directory: Path, fmt: str = "png", quiet: bool = True, psd_signal: str = "tip[0]"):
    """``--figures``: :func:`flexarm.figures.write_figures` with a progress bar; returns the paths."""
    from .figures import FIGURES
    from .figures import write_figures as write

    with _Progress(quiet, "figures", total=len(FIGURES), unit="fig") as bar:
        return write(traj, arm, directory, fmt, psd_signal, progress=lambda name: bar.update())


def _numbers(option: str, text: str | None, count: int, what: str):
    """Comma-separated numbers: `count` of them, or one for every joint."""
    if text is None:
        return None
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"{option} {text!r}: expected {count} comma-separated numbers ({what})") from None
    if len(values) == 1 and option != "--move":
        values = values * count
    if len(values) != count or not all(np.isfinite(values)):
        raise InputError(f"{option} has {len(values)} values: expected {count} finite numbers ({what})")
    return np.array(values)


def _extra_keywords(args: list[str]) -> dict[str, Any]:
    """The extra --key value (or --key=value) pairs of a command as keywords; values read as TOML."""
    import tomllib

    out: dict[str, Any] = {}
    it = iter(args)
    for a in it:
        if not a.startswith("--"):
            raise InputError(f"unexpected argument {a!r}: expected --key value pairs")
        key, _, value = a[2:].partition("=")
        if not value:
            value = next(it, None)
            if value is None:
                raise InputError(f"--{key}: expected a value")
        try:
            out[key.replace("-", "_")] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.replace("-", "_")] = value
    return out

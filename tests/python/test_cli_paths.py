"""Every command of the command line on bad paths: an output under a regular
file, an output where the system refuses to write, a model file that does not
exist and a malformed one. Each gives exit status 2 and one line on standard
error, never a traceback, and writes nothing."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

import flexarm
from flexarm.cli import cli

PRESET = "deluca-siciliano-1991"
FAST = ["--t-end", "0.05", "--dt", "0.001"]

# (command, options before the output path, the output option, the output name, options after)
OUTPUTS = [
    ("modes", [], "--plot", "modes.png"),
    ("simulate", FAST, "--out", "run.npz"),
    ("simulate", FAST, "--out", "run.csv"),
    ("simulate", FAST, "--plot", "response.png"),
    ("simulate", FAST, "--figures", "figures"),
    ("simulate", FAST, "--animate", "arm.gif"),
    ("convergence", ["--max-modes", "1"], "--plot", "convergence.png"),
    ("payload-sweep", ["--masses", "0"], "--plot", "payload.svg"),
    ("linearize", [], "--out", "ss.npz"),
    ("study", ["--payloads", "0", "--cases", "rigid-rigid", "--planes", "horizontal"], "--out", "study"),
    ("report", [*FAST, "--no-convergence"], "-o", "report.html"),
    # checked before the planning, the simulations or the fit (they took 20-30 s, then failed to write)
    ("shape", ["--move", "0.3,0.2"], "--out", "shape"),
    ("plan", ["--move", "0.3,0.2"], "--out", "plan"),
    ("identify", [str(flexarm.preset_path(PRESET)), "--params", "payload.mass"], "--out", "fitted.toml"),
]
DIRECTORY_OUTPUTS = ("study", "shape", "plan")
MODEL_COMMANDS = ["modes", "frequencies", "simulate", "convergence", "payload-sweep", "linearize", "study",
                  "report"]


def invoke(args):
    result = CliRunner().invoke(cli, ["-q", *args])
    assert "Traceback" not in result.output, result.output
    assert result.exit_code == 2, (args, result.exit_code, result.output)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"flexarm {args[0]}: error: "), lines
    assert result.stdout == ""
    return lines[0]


@pytest.fixture
def regular_file(tmp_path):
    path = tmp_path / "afile"
    path.write_text("not a directory\n")
    return path


@pytest.mark.parametrize("command, before, option, name", OUTPUTS, ids=lambda v: v if isinstance(v, str) else None)
def test_output_under_a_regular_file(regular_file, command, before, option, name):
    target = regular_file / "sub" / name
    line = invoke([command, PRESET, *before, option, str(target)])
    assert str(regular_file) in line and "is a file, not a directory" in line
    assert regular_file.read_text() == "not a directory\n"


@pytest.mark.parametrize("command, before, option, name", OUTPUTS, ids=lambda v: v if isinstance(v, str) else None)
def test_output_of_the_wrong_kind(tmp_path, command, before, option, name):
    # a directory where a file goes, and a file where a directory goes
    if option in ("--figures",) or command in DIRECTORY_OUTPUTS:
        (tmp_path / name).write_text("x")
        line = invoke([command, PRESET, *before, option, str(tmp_path / name)])
        assert "is a file" in line
    else:
        (tmp_path / name).mkdir()
        line = invoke([command, PRESET, *before, option, str(tmp_path / name)])
        assert "is a directory" in line


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs a read-only file system (/proc)")
@pytest.mark.parametrize("command, before, option, name", OUTPUTS, ids=lambda v: v if isinstance(v, str) else None)
def test_output_where_the_system_refuses_to_write(command, before, option, name):
    # tests run as root, so permissions do not stop a write: /proc refuses new files to everyone
    target = Path("/proc") / "flexarm-test" / name
    line = invoke([command, PRESET, *before, option, str(target)])
    assert "/proc is a directory that cannot be written" in line


def _needs_output(command, tmp_path):
    return {"linearize": ["--out", str(tmp_path / "ss.npz")], "report": ["-o", str(tmp_path / "r.html")]}.get(
        command, [])


@pytest.mark.parametrize("command", MODEL_COMMANDS)
def test_nonexistent_model_file(tmp_path, command):
    missing = tmp_path / "missing.toml"
    line = invoke([command, str(missing), *_needs_output(command, tmp_path)])
    assert str(missing) in line and "no such file or preset" in line
    assert not (tmp_path / "ss.npz").exists() and not (tmp_path / "r.html").exists()


@pytest.mark.parametrize("command", MODEL_COMMANDS)
@pytest.mark.parametrize("text, needle", [('name = "x"\n[[links]\nlength = ', "not valid TOML"),
                                          ("[[links]]\nlength = -1\n", "links[0]")])
def test_malformed_model_file(tmp_path, command, text, needle):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    line = invoke([command, str(bad), *_needs_output(command, tmp_path)])
    assert str(bad) in line and needle in line


def test_a_write_that_fails_late_is_one_line(tmp_path, monkeypatch):
    # the path passes the checks, then the disk refuses: the OSError becomes exit 2, one line
    import flexarm

    def refuse(self, path):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(flexarm.Trajectory, "save", refuse)
    target = tmp_path / "run.npz"
    result = CliRunner().invoke(cli, ["-q", "simulate", PRESET, *FAST, "--format", "csv", "--out", str(target)])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert result.stderr.strip() == (f"flexarm simulate: error: cannot write {target}: Permission denied; "
                                     "expected a path in a writable directory")

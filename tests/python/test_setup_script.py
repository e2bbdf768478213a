"""tools/check-deps.sh, the check-and-install step of tools/run-tests.sh.

Every case runs the script in a sandbox: a copy of the script next to a small
CMakeLists.txt and pyproject.toml, and a PATH holding only stub executables
written here (id, dpkg-query, apt-get, sudo, cmake, a compiler, a Python) plus
the few real utilities the script uses (bash, env, mktemp, rm, dirname, true). The
stubs record what they are asked to run and never install anything; apt-get
"installs" a package by adding it to the list dpkg-query reports.
"""

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "tools" / "check-deps.sh"
RUN_TESTS = REPO / "tools" / "run-tests.sh"
BASH = shutil.which("bash")
CHMOD = shutil.which("chmod")

pytestmark = pytest.mark.skipif(BASH is None, reason="needs bash")

# The sandbox project asks for CMake 3.20.2 (the lower end of a range): 3.9.6
# is older although "3.9.6" > "3.20.2" as strings, 3.100.0 is newer although
# "3.100.0" < "3.20.2" as strings.
CMAKE_MIN = "3.20.2"
APT_INSTALL = "apt-get install -y -qq --no-install-recommends"


def _write(path, text, executable=False):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    if executable:
        path.chmod(0o755)


class Sandbox:
    def __init__(self, tmp):
        self.tmp = tmp
        self.repo = tmp / "repo"
        self.bin = tmp / "bin"            # stubs
        self.sys = tmp / "sys"            # real utilities
        self.pyscripts = tmp / "pyscripts"  # where the stub pip puts cmake
        self.prefix = tmp / "prefix"      # searched for CMake config files
        self.log = tmp / "log"
        self.installed = tmp / "installed"
        for d in (self.bin, self.sys, self.pyscripts, self.prefix):
            d.mkdir(parents=True)
        self.log.write_text("")
        self.installed.write_text("")
        (self.repo / "tools").mkdir(parents=True)
        shutil.copy(SCRIPT, self.repo / "tools" / "check-deps.sh")
        shutil.copy(RUN_TESTS, self.repo / "tools" / "run-tests.sh")
        _write(self.repo / "CMakeLists.txt",
               f"cmake_minimum_required(VERSION {CMAKE_MIN}...3.28)\nproject(sandbox LANGUAGES CXX)\n")
        _write(self.repo / "pyproject.toml", '[project]\nname = "sandbox"\nrequires-python = ">=3.11"\n')
        for tool in ("bash", "env", "mktemp", "rm", "dirname", "true"):
            real = shutil.which(tool)
            assert real is not None, tool
            (self.sys / tool).symlink_to(real)
        # Defaults: a user (uid 1000) with a C++17 compiler, CMake 3.25.1,
        # Python 3.11.7 with pip, dpkg-query and apt-get, no sudo, nothing installed.
        self.uid(1000)
        self.stub("dpkg-query", f"""
pkg=${{@: -1}}
while read -r p; do
  if [ "$p" = "$pkg" ]; then printf 'install ok installed'; exit 0; fi
done < {self.installed}
echo "dpkg-query: no packages found matching $pkg" >&2; exit 1
""")
        self.stub("apt-get", f"""
echo "apt-get $* DEBIAN_FRONTEND=${{DEBIAN_FRONTEND:-}}" >> {self.log}
if [ "$1" = install ]; then
  for a in "$@"; do
    case $a in install|-*) ;; *) echo "$a" >> {self.installed}
      if [ "$a" = g++ ]; then printf '#!{BASH}\\necho "g++ $*" >> {self.log}\\n' > {self.bin}/g++; {CHMOD} +x {self.bin}/g++; fi ;;
    esac
  done
fi
""")
        self.cmake(self.bin, "3.25.1")
        self.stub("c++", f'echo "c++ $*" >> {self.log}\n')
        self.python("3.11.7 pip")

    def stub(self, name, body, where=None):
        _write((where or self.bin) / name, f"#!{BASH}\n{body}", executable=True)

    def uid(self, n):
        self.stub("id", f'[ "$1" = -u ] && echo {n}\n')

    def cmake(self, where, version):
        self.stub("cmake", f'echo "cmake $*" >> {self.log}\n'
                           f'[ "$1" = --version ] && printf "cmake version {version}\\n\\nCMake suite\\n"\n', where)

    def python(self, first_line):
        # Answers the script's one `-c` query (version and pip, scripts
        # directory, user scripts directory); `-m pip install` puts a CMake
        # 3.31.0 into the scripts directory.
        self.stub("python3", f"""
if [ "$1" = -c ]; then echo "python3 -c <query>" >> {self.log}; else echo "python3 $*" >> {self.log}; fi
if [ "$1" = -c ]; then printf '%s\\n' '{first_line}' {self.pyscripts} ''; exit 0; fi
if [ "$1 $2 $3" = "-m pip install" ]; then
  printf '#!{BASH}\\necho "cmake $*" >> {self.log}\\n[ "$1" = --version ] && echo "cmake version 3.31.0"\\n' > {self.pyscripts}/cmake
  {CHMOD} +x {self.pyscripts}/cmake
fi
""")

    def sudo(self, allow):
        if allow:
            self.stub("sudo", f'echo "sudo $*" >> {self.log}\n[ "$1" = -n ] && shift\nexec "$@"\n')
        else:
            self.stub("sudo", f'echo "sudo $*" >> {self.log}\necho "sudo: a password is required" >&2; exit 1\n')

    def remove(self, name):
        (self.bin / name).unlink()

    def run(self, script="check-deps.sh", **env):
        base = {"PATH": f"{self.bin}:{self.sys}", "HOME": str(self.tmp),
                "FLEXARM_DEPS_PREFIXES": str(self.prefix)}
        base.update(env)
        return subprocess.run([BASH, str(self.repo / "tools" / script)], env=base, capture_output=True,
                              text=True, stdin=subprocess.DEVNULL, timeout=30)

    def calls(self, prog=None):
        lines = self.log.read_text().splitlines()
        return [ln for ln in lines if prog is None or ln.split()[0] == prog]


@pytest.fixture
def box(tmp_path):
    return Sandbox(tmp_path)


def _lines(text):
    return [ln for ln in text.splitlines() if ln.strip()]


def test_root_installs_the_missing_packages_with_apt_get(box):
    box.uid(0)
    r = box.run()
    assert r.returncode == 0, r.stderr
    out = _lines(r.stdout)
    assert out[0] == ("check-deps: installing libgtest-dev libbenchmark-dev (GoogleTest, Google Benchmark) "
                      f"with: env DEBIAN_FRONTEND=noninteractive {APT_INSTALL} libgtest-dev libbenchmark-dev")
    # One update first, then exactly the install command, non-interactive.
    assert box.calls("apt-get") == [
        "apt-get update -qq DEBIAN_FRONTEND=noninteractive",
        f"{APT_INSTALL} libgtest-dev libbenchmark-dev DEBIAN_FRONTEND=noninteractive",
    ]
    assert out[-1].startswith("check-deps: ready: ")
    assert box.calls("sudo") == []


def test_only_what_is_missing_is_installed(box):
    box.uid(0)
    box.installed.write_text("libgtest-dev\n")
    r = box.run()
    assert r.returncode == 0, r.stderr
    assert "installing libbenchmark-dev (Google Benchmark) with:" in r.stdout
    assert box.calls("apt-get")[-1] == f"{APT_INSTALL} libbenchmark-dev DEBIAN_FRONTEND=noninteractive"


def test_passwordless_sudo_is_used_when_not_root(box):
    box.sudo(allow=True)
    r = box.run()
    assert r.returncode == 0, r.stderr
    assert (f"with: sudo -n env DEBIAN_FRONTEND=noninteractive {APT_INSTALL} libgtest-dev libbenchmark-dev"
            in r.stdout)
    assert box.calls("sudo") == [
        "sudo -n true",
        "sudo -n env DEBIAN_FRONTEND=noninteractive apt-get update -qq",
        f"sudo -n env DEBIAN_FRONTEND=noninteractive {APT_INSTALL} libgtest-dev libbenchmark-dev",
    ]


@pytest.mark.parametrize("sudo", ["refuses", "absent"])
def test_cannot_install_stops_before_any_build_with_the_command_to_run(box, sudo):
    if sudo == "refuses":
        box.sudo(allow=False)
    # Through run-tests.sh itself: it must stop at the check, before pip or cmake build anything.
    r = box.run("run-tests.sh")
    assert r.returncode != 0
    assert _lines(r.stderr) == ["check-deps: missing GoogleTest, Google Benchmark; not root and no passwordless "
                                "sudo, so run: sudo apt-get install libgtest-dev libbenchmark-dev"]
    assert "== installing flexarm" not in r.stdout
    assert box.calls("apt-get") == []
    assert not [c for c in box.calls("python3") if "pip" in c]
    assert [c for c in box.calls("cmake") if c != "cmake --version"] == []


def test_no_apt_get_names_the_packages(box):
    box.uid(0)
    box.remove("apt-get")
    box.remove("dpkg-query")
    r = box.run()
    assert r.returncode != 0
    assert _lines(r.stderr) == ["check-deps: missing GoogleTest, Google Benchmark and no apt-get to install it: "
                                "install with your package manager (Debian: sudo apt-get install libgtest-dev "
                                "libbenchmark-dev)"]


def test_cmake_config_files_count_as_installed(box):
    # No dpkg: GoogleTest and Google Benchmark found by their CMake config files.
    box.remove("dpkg-query")
    _write(box.prefix / "lib" / "x86_64-linux-gnu" / "cmake" / "GTest" / "GTestConfig.cmake", "")
    _write(box.prefix / "share" / "cmake" / "benchmark" / "benchmarkConfig.cmake", "")
    r = box.run()
    assert r.returncode == 0, r.stderr
    assert _lines(r.stdout) == ["check-deps: nothing missing: GoogleTest, Google Benchmark, CMake 3.25.1 "
                                f"(>= {CMAKE_MIN}), C++17 compiler c++, Python 3.11.7"]
    assert box.calls("apt-get") == []


@pytest.mark.parametrize("found", ["3.9.6", None, "3.20.1"])
def test_old_or_missing_cmake_is_installed_with_pip(box, found):
    box.installed.write_text("libgtest-dev\nlibbenchmark-dev\n")
    if found is None:
        box.remove("cmake")
    else:
        box.cmake(box.bin, found)
    r = box.run()
    assert r.returncode == 0, r.stderr
    out = _lines(r.stdout)
    assert out[0] == (f"check-deps: installing CMake >= {CMAKE_MIN} (found {found or 'none'}) into python3 with: "
                      f"python3 -m pip install cmake>={CMAKE_MIN}")
    assert [c for c in box.calls("python3") if "pip" in c] == [f"python3 -m pip install cmake>={CMAKE_MIN}"]
    # The pip-installed CMake (3.31.0, in the Python's scripts directory) is the one found afterwards.
    assert out[-1] == "check-deps: ready: GoogleTest, Google Benchmark, CMake 3.31.0, C++17 compiler c++"


@pytest.mark.parametrize("found", ["3.100.0", CMAKE_MIN, "4.0"])
def test_new_enough_cmake_is_kept(box, found):
    box.installed.write_text("libgtest-dev\nlibbenchmark-dev\n")
    box.cmake(box.bin, found)
    r = box.run()
    assert r.returncode == 0, r.stderr
    assert f"nothing missing: GoogleTest, Google Benchmark, CMake {found} (>= {CMAKE_MIN})" in r.stdout
    assert not [c for c in box.calls("python3") if "pip" in c]


def test_hint_names_pip_too_when_cmake_is_old_and_packages_cannot_be_installed(box):
    box.cmake(box.bin, "3.10.2")
    box.sudo(allow=False)
    r = box.run()
    assert r.returncode != 0
    assert _lines(r.stderr)[-1].endswith(
        f"so run: sudo apt-get install libgtest-dev libbenchmark-dev && python3 -m pip install 'cmake>={CMAKE_MIN}'")
    assert not [c for c in box.calls("python3") if "pip" in c]


def test_no_compiler_installs_gpp(box):
    box.uid(0)
    box.installed.write_text("libgtest-dev\nlibbenchmark-dev\n")
    box.remove("c++")
    r = box.run()
    assert r.returncode == 0, r.stderr
    assert "installing g++ (a C++17 compiler) with:" in r.stdout
    assert box.calls("apt-get")[-1] == f"{APT_INSTALL} g++ DEBIAN_FRONTEND=noninteractive"
    # The compiler apt-get put there was then tried on the C++17 program.
    assert box.calls("g++") and box.calls("g++")[0].startswith("g++ -std=c++17 -o ")


def test_a_compiler_without_cpp17_is_refused(box):
    real = shutil.which("c++") or shutil.which("g++")
    if real is None:
        pytest.skip("needs a real C++ compiler")
    # The real compiler, forced back to C++14 by a later -std flag: the probe program must fail.
    box.stub("old-c++", f'exec env PATH=/usr/bin:/bin {shlex.quote(real)} "$@" -std=c++14\n')
    r = box.run(CXX="old-c++")
    assert r.returncode != 0
    assert _lines(r.stderr) == ["check-deps: the C++ compiler 'old-c++' cannot build a C++17 program: install a "
                                "newer one (Debian: sudo apt-get install g++) and/or set CXX to it"]
    # Same compiler at C++17: accepted.
    box.stub("new-c++", f'exec env PATH=/usr/bin:/bin {shlex.quote(real)} "$@" -std=c++17\n')
    box.installed.write_text("libgtest-dev\nlibbenchmark-dev\n")
    r = box.run(CXX="new-c++")
    assert r.returncode == 0, r.stderr
    assert "C++17 compiler new-c++" in r.stdout


def test_old_python_stops(box):
    box.python("3.9.2 pip")
    r = box.run()
    assert r.returncode != 0
    assert _lines(r.stderr)[0].startswith("check-deps: needs Python >= 3.11 with pip as $PYTHON (now 'python3', "
                                          "3.9.2 pip)")


def test_real_machine_check_installs_nothing_when_everything_is_present(tmp_path):
    """The real script with the real tools; apt-get and sudo are shadowed by stubs that refuse."""
    def dpkg_installed(pkg):
        dq = shutil.which("dpkg-query")
        if dq is None:
            return False
        r = subprocess.run([dq, "-W", "-f=${Status}", pkg], capture_output=True, text=True)
        return r.stdout == "install ok installed"

    cmake = shutil.which("cmake")
    compiler = os.environ.get("CXX") or shutil.which("c++") or shutil.which("g++")
    with open(REPO / "CMakeLists.txt") as f:
        minimum = re.search(r"cmake_minimum_required\(VERSION ([0-9.]+)", f.read()).group(1)
    cmake_ok = False
    if cmake:
        found = re.search(r"version (\d+)\.(\d+)", subprocess.run([cmake, "--version"], capture_output=True,
                                                                   text=True).stdout)
        cmake_ok = found is not None and tuple(map(int, found.groups())) >= tuple(map(int, minimum.split(".")[:2]))
    if not (dpkg_installed("libgtest-dev") and dpkg_installed("libbenchmark-dev") and cmake_ok and compiler):
        pytest.skip("this machine lacks a test dependency (run tools/run-tests.sh, which installs it)")
    stubs = tmp_path / "bin"
    log = tmp_path / "log"
    for name in ("apt-get", "sudo"):
        _write(stubs / name, f'#!{BASH}\necho "{name} $*" >> {log}\nexit 3\n', executable=True)
    env = dict(os.environ, PATH=f"{stubs}:{os.environ['PATH']}", PYTHON=sys.executable)
    r = subprocess.run([BASH, str(SCRIPT)], env=env, capture_output=True, text=True,
                       stdin=subprocess.DEVNULL, timeout=60)
    assert r.returncode == 0, r.stderr
    lines = _lines(r.stdout)
    assert len(lines) == 1 and lines[0].startswith("check-deps: nothing missing: GoogleTest, Google Benchmark, CMake ")
    assert f"(>= {minimum})" in lines[0]
    assert not log.exists()

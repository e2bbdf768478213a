#!/usr/bin/env bash
# Checks, before anything is built, for what tools/run-tests.sh needs, and
# installs what is missing where it can:
#   - Python >= the requires-python of pyproject.toml, with pip ($PYTHON, default python3);
#   - a C++17 compiler ($CXX, else the first of c++, g++, clang++ on PATH),
#     tried on a tiny C++17 program; none at all -> Debian package g++;
#   - GoogleTest and Google Benchmark (Debian packages libgtest-dev,
#     libbenchmark-dev): present when dpkg-query reports the package installed
#     or when their CMake config file is found under a prefix;
#   - CMake >= the cmake_minimum_required of CMakeLists.txt -> pip install
#     'cmake>=X' into $PYTHON (its scripts directory is then put first on PATH).
# Debian packages are installed with apt-get (one apt-get update first) when
# running as root, or through `sudo -n` when sudo works without a password;
# one line says what is installed. Where nothing can be installed (not root,
# no passwordless sudo, no apt-get, or an install fails) it stops with one
# line naming the command to run, and a non-zero exit status.
# This file holds the only list of system packages the tests need (.ci/run and
# tools/run-tests.sh both rely on it).
#
# Use: sourced by tools/run-tests.sh (so a pip-installed cmake stays on PATH),
# or run alone: bash tools/check-deps.sh
#
# Environment:
#   PYTHON  the Python the tests use (default python3)
#   CXX     the C++ compiler CMake will use (default: c++, g++ or clang++)
#   FLEXARM_DEPS_PREFIXES  space-separated prefixes searched for the CMake
#           config files of GoogleTest and Google Benchmark (default: the
#           entries of CMAKE_PREFIX_PATH, then /usr/local /usr /opt/homebrew).
#           Used by tests/python/test_setup_script.py.
# The user id comes from `id -u`, root is 0.

# "Debian package|CMake package|config file|name shown to the user"
_fd_frameworks=(
  "libgtest-dev|GTest|GTestConfig.cmake|GoogleTest"
  "libbenchmark-dev|benchmark|benchmarkConfig.cmake|Google Benchmark"
)
_fd_compiler_package=g++

_fd_say() { printf 'check-deps: %s\n' "$*"; }
_fd_die() { printf 'check-deps: %s\n' "$*" >&2; exit 1; }

# _fd_version_ge A B: true when version A >= version B (numeric, per component).
_fd_version_ge() {
  local -a a b
  local i x y
  IFS=. read -ra a <<<"$1"
  IFS=. read -ra b <<<"$2"
  for ((i = 0; i < ${#a[@]} || i < ${#b[@]}; i++)); do
    x=${a[i]:-0}; y=${b[i]:-0}
    x=${x%%[!0-9]*}; y=${y%%[!0-9]*}
    x=$((10#${x:-0})); y=$((10#${y:-0}))
    if ((x > y)); then return 0; fi
    if ((x < y)); then return 1; fi
  done
  return 0
}

# _fd_cmake_minimum FILE: the VERSION of cmake_minimum_required (lower end of a range).
_fd_cmake_minimum() {
  local line re='cmake_minimum_required[[:space:]]*\([[:space:]]*VERSION[[:space:]]+([0-9][0-9.]*)'
  while IFS= read -r line || [ -n "$line" ]; do
    if [[ $line =~ $re ]]; then
      local v=${BASH_REMATCH[1]}
      v=${v%%...*}
      printf '%s\n' "${v%.}"
      return 0
    fi
  done <"$1"
  return 1
}

# _fd_python_minimum FILE: the version of requires-python = ">=X" in pyproject.toml.
_fd_python_minimum() {
  local line re='^requires-python[[:space:]]*=[[:space:]]*"[[:space:]]*>=[[:space:]]*([0-9][0-9.]*)'
  while IFS= read -r line || [ -n "$line" ]; do
    if [[ $line =~ $re ]]; then printf '%s\n' "${BASH_REMATCH[1]}"; return 0; fi
  done <"$1"
  return 1
}

# _fd_cmake_version: the version printed by `cmake --version`, empty when there is none.
_fd_cmake_version() {
  local out re='version[[:space:]]+([0-9][0-9A-Za-z.+-]*)'
  command -v cmake >/dev/null 2>&1 || return 0
  out=$(cmake --version 2>/dev/null) || return 0
  if [[ $out =~ $re ]]; then printf '%s\n' "${BASH_REMATCH[1]}"; fi
}

# _fd_compiler: the compiler CMake will pick, empty when there is none.
_fd_compiler() {
  local c
  if [ -n "${CXX:-}" ]; then printf '%s\n' "$CXX"; return 0; fi
  for c in c++ g++ clang++; do
    if command -v "$c" >/dev/null 2>&1; then printf '%s\n' "$c"; return 0; fi
  done
}

# _fd_compiles_cxx17 COMPILER: true when it compiles and links a small C++17 program.
_fd_compiles_cxx17() {
  local dir ok=1
  command -v "$1" >/dev/null 2>&1 || return 1
  dir=$(mktemp -d)
  printf '%s\n' '#include <optional>' '#include <string_view>' \
    '#if __cplusplus < 201703L' '#error "not C++17"' '#endif' \
    'int main() { std::optional<std::string_view> s{"ok"};' \
    '  if constexpr (sizeof(int) > 1) { return s->size() == 2 ? 0 : 1; } else { return 1; } }' \
    >"$dir/cxx17.cpp"
  if "$1" -std=c++17 -o "$dir/cxx17" "$dir/cxx17.cpp" >/dev/null 2>&1; then ok=0; fi
  rm -rf "$dir"
  return "$ok"
}

# _fd_have_framework "deb|cmake|config|name": true when installed.
_fd_have_framework() {
  local deb cmake_name config name status p d
  IFS='|' read -r deb cmake_name config name <<<"$1"
  if command -v dpkg-query >/dev/null 2>&1; then
    status=$(dpkg-query -W -f='${Status}' "$deb" 2>/dev/null) || status=
    if [ "$status" = "install ok installed" ]; then return 0; fi
  fi
  local -a prefixes
  if [ -n "${FLEXARM_DEPS_PREFIXES+set}" ]; then
    read -ra prefixes <<<"$FLEXARM_DEPS_PREFIXES"
  else
    IFS=':;' read -ra prefixes <<<"${CMAKE_PREFIX_PATH:-}"
    prefixes+=(/usr/local /usr /opt/homebrew)
  fi
  for p in "${prefixes[@]}"; do
    [ -n "$p" ] || continue
    for d in "$p"/lib/*/cmake "$p"/lib*/cmake "$p"/share/cmake "$p"/cmake "$p"; do
      if [ -f "$d/$cmake_name/$config" ]; then return 0; fi
    done
  done
  return 1
}

flexarm_check_deps() {
  local root py min_cmake min_py cmake_version cxx entry deb name
  local -a info missing_debs=() missing_names=() installer=() pip_cmd=()
  root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
  py=${PYTHON:-python3}
  min_cmake=$(_fd_cmake_minimum "$root/CMakeLists.txt") ||
    _fd_die "no cmake_minimum_required(VERSION ...) in $root/CMakeLists.txt"
  min_py=$(_fd_python_minimum "$root/pyproject.toml") ||
    _fd_die "no requires-python = \">=...\" in $root/pyproject.toml"

  # Python with pip: the tests install into it, so it cannot be installed here.
  # Lines: "<version> pip|no-pip", its scripts directory, its user scripts directory.
  info=()
  if command -v "$py" >/dev/null 2>&1; then
    mapfile -t info < <("$py" -c '
import sys, sysconfig
try:
    import importlib.util
    pip = "pip" if importlib.util.find_spec("pip") else "no-pip"
except Exception:
    pip = "no-pip"
print("%d.%d.%d" % sys.version_info[:3], pip)
print(sysconfig.get_path("scripts"))
try:
    print(sysconfig.get_path("scripts", sysconfig.get_preferred_scheme("user")))
except Exception:
    print("")
' 2>/dev/null || true)
  fi
  if [ "${#info[@]}" -lt 1 ] || ! _fd_version_ge "${info[0]%% *}" "$min_py" || [ "${info[0]##* }" != pip ]; then
    _fd_die "needs Python >= $min_py with pip as \$PYTHON (now '$py'${info[0]:+, ${info[0]}}): install one (Debian: sudo apt-get install python3 python3-pip python3-venv) and run: PYTHON=/path/to/python3 bash tools/run-tests.sh"
  fi

  # C++17 compiler.
  cxx=$(_fd_compiler)
  if [ -z "$cxx" ]; then
    missing_debs+=("$_fd_compiler_package"); missing_names+=("a C++17 compiler")
  elif ! _fd_compiles_cxx17 "$cxx"; then
    _fd_die "the C++ compiler '$cxx' cannot build a C++17 program: install a newer one (Debian: sudo apt-get install $_fd_compiler_package) and/or set CXX to it"
  fi

  # GoogleTest and Google Benchmark.
  for entry in "${_fd_frameworks[@]}"; do
    if ! _fd_have_framework "$entry"; then
      IFS='|' read -r deb _ _ name <<<"$entry"
      missing_debs+=("$deb"); missing_names+=("$name")
    fi
  done

  # CMake.
  cmake_version=$(_fd_cmake_version)
  if [ -z "$cmake_version" ] || ! _fd_version_ge "$cmake_version" "$min_cmake"; then
    pip_cmd=("$py" -m pip install "cmake>=$min_cmake")
  fi

  if [ "${#missing_debs[@]}" -eq 0 ] && [ "${#pip_cmd[@]}" -eq 0 ]; then
    _fd_say "nothing missing: GoogleTest, Google Benchmark, CMake $cmake_version (>= $min_cmake), C++17 compiler $cxx, Python ${info[0]%% *}"
    return 0
  fi

  if [ "${#missing_debs[@]}" -gt 0 ]; then
    local joined hint
    joined=$(IFS=,; printf '%s' "${missing_names[*]}"); joined=${joined//,/, }
    hint="sudo apt-get install ${missing_debs[*]}"
    if [ "${#pip_cmd[@]}" -gt 0 ]; then hint+=" && $py -m pip install 'cmake>=$min_cmake'"; fi
    if ! command -v apt-get >/dev/null 2>&1; then
      _fd_die "missing $joined and no apt-get to install it: install with your package manager (Debian: $hint)"
    fi
    if [ "$(id -u)" = 0 ]; then
      installer=(env DEBIAN_FRONTEND=noninteractive)
    elif command -v sudo >/dev/null 2>&1 && sudo -n true >/dev/null 2>&1; then
      installer=(sudo -n env DEBIAN_FRONTEND=noninteractive)
    else
      _fd_die "missing $joined; not root and no passwordless sudo, so run: $hint"
    fi
    _fd_say "installing ${missing_debs[*]} ($joined) with: ${installer[*]} apt-get install -y -qq --no-install-recommends ${missing_debs[*]}"
    "${installer[@]}" apt-get update -qq </dev/null >/dev/null ||
      _fd_die "apt-get update failed; run: $hint"
    "${installer[@]}" apt-get install -y -qq --no-install-recommends "${missing_debs[@]}" </dev/null >/dev/null ||
      _fd_die "apt-get install failed; run: $hint"
    cxx=$(_fd_compiler)
    if [ -z "$cxx" ] || ! _fd_compiles_cxx17 "$cxx"; then
      _fd_die "still no C++17 compiler after installing ${missing_debs[*]}; install one and set CXX to it"
    fi
    for entry in "${_fd_frameworks[@]}"; do
      if ! _fd_have_framework "$entry"; then
        IFS='|' read -r deb _ _ name <<<"$entry"
        _fd_die "$name still not found after installing ${missing_debs[*]}; run: sudo apt-get install $deb"
      fi
    done
  fi

  if [ "${#pip_cmd[@]}" -gt 0 ]; then
    _fd_say "installing CMake >= $min_cmake (found ${cmake_version:-none}) into $py with: ${pip_cmd[*]}"
    "${pip_cmd[@]}" </dev/null >/dev/null ||
      _fd_die "pip could not install CMake; run: $py -m pip install 'cmake>=$min_cmake' (or install CMake >= $min_cmake another way)"
    # pip's cmake lands in the Python's scripts directory (or the user one).
    PATH="${info[1]:+${info[1]}:}${info[2]:+${info[2]}:}$PATH"
    export PATH
    cmake_version=$(_fd_cmake_version)
    if [ -z "$cmake_version" ] || ! _fd_version_ge "$cmake_version" "$min_cmake"; then
      _fd_die "pip installed CMake but 'cmake' on PATH is ${cmake_version:-missing}: put the scripts directory of $py first on PATH"
    fi
  fi
  _fd_say "ready: GoogleTest, Google Benchmark, CMake $cmake_version, C++17 compiler $cxx"
}

flexarm_check_deps

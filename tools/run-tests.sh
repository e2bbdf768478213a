#!/usr/bin/env bash
# Installs flexarm with its test dependencies, then runs every test:
# the C++ unit tests (ctest), the C++ consumer example against an installed
# flexarm, the benchmark smoke run, and the Python tests (pytest).
# Needs Python >= 3.11 with pip ($PYTHON, default python3). Before any build,
# tools/check-deps.sh checks for a C++17 compiler, GoogleTest, Google Benchmark
# and CMake, and installs what is missing (Debian packages through apt-get as
# root or with passwordless sudo, CMake with pip), or stops with the command to
# run. Eigen for the C++ builds comes with the test extras (cmeel-eigen), or
# from the system.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
JOBS=${JOBS:-2}

echo "== checking what the tests need"
# Sourced, so that a CMake it installs with pip stays on PATH here.
# shellcheck source=tools/check-deps.sh
. tools/check-deps.sh

echo "== installing flexarm with test extras"
"$PY" -m pip install -e '.[test]'

PURELIB=$("$PY" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")

echo "== C++ unit tests"
cmake -S . -B build/cpp -DCMAKE_BUILD_TYPE=Release -DFLEXARM_BUILD_TESTS=ON -DFLEXARM_BUILD_BENCH=ON \
      -DCMAKE_PREFIX_PATH="$PURELIB"
cmake --build build/cpp -j "$JOBS"
ctest --test-dir build/cpp --output-on-failure -j "$JOBS"

echo "== C++ unit tests under AddressSanitizer and UndefinedBehaviorSanitizer"
cmake -S . -B build/cpp-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFLEXARM_BUILD_TESTS=ON -DFLEXARM_SANITIZE=ON \
      -DCMAKE_PREFIX_PATH="$PURELIB"
cmake --build build/cpp-sanitize -j "$JOBS" --target flexarm_tests
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build/cpp-sanitize --output-on-failure -j "$JOBS"

echo "== C++ consumer example against an installed flexarm"
rm -rf build/install build/consumer
cmake --install build/cpp --prefix build/install --component dev
cmake -S examples/cpp -B build/consumer -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_PREFIX_PATH="$PWD/build/install;$PURELIB/cmeel.prefix"
cmake --build build/consumer -j "$JOBS"
./build/consumer/flexarm_consumer

if [ -x build/cpp/bench/flexarm-bench ]; then
  echo "== benchmark smoke run"
  ./build/cpp/bench/flexarm-bench --benchmark_filter='frequency_roots/2$' --benchmark_min_time=0.01
fi

echo "== Python tests"
"$PY" -m pytest -q

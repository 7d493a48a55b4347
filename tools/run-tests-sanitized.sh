#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (-DRCGAIN_SANITIZE=ON,
# in build-asan/): any report fails its test. Leaves out only what cannot load a sanitized
# library: the Python module (the interpreter is not instrumented) and the installed-package
# check (it builds an unsanitized consumer). Writes reports/sanitizer.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
# clang: it builds this tree under the sanitizers in 6 min against g++'s 14 on 2 cores (src/bounds.cpp
# alone 88 s against 173 s), which is what lets CI run this suite beside the Release one.
# -O2 with line tables: reports carry file:line; -O1 saved little and slowed the suite.
if [ -f build-asan/CMakeCache.txt ] && ! grep -q "CMAKE_CXX_COMPILER:.*clang++" build-asan/CMakeCache.txt; then
  rm -rf build-asan
fi
CC=clang CXX=clang++ cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" -DRCGAIN_SANITIZE=ON \
  -DRCGAIN_BUILD_PYTHON=OFF -DRCGAIN_BUILD_BENCHMARKS=OFF >/dev/null
build_start=$(date +%s)
cmake --build build-asan -j"$(nproc)"
build_seconds=$(( $(date +%s) - build_start ))
tests/seed-ctest-costs.sh build-asan
# intercept_tls_get_addr=0: clang 14's LeakSanitizer can take a dynamic-TLS block for glibc 2.19's
# layout and scan a bogus range at exit ("Tracer caught signal 11", google/sanitizers#1322); it hit
# a test that passed its body (the UR5 Pareto front). Without the interception LSan scans no
# dynamic TLS: a pointer held only there would be reported as a leak (a failure), never hidden.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:malloc_context_size=10:intercept_tls_get_addr=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
start=$(date +%s)
set +e
ctest --test-dir build-asan --output-on-failure -j"$(nproc)" -E "cmake_package" >build-asan/ctest.log 2>&1
rc=$?
set -e
tail -n 40 build-asan/ctest.log
mkdir -p reports
{
  echo "sanitizers: address, undefined (no recovery), leak detection on"
  echo "compiler: $(clang++ --version | head -1)"
  echo "date: $(date -u +%Y-%m-%d)"
  grep -E "tests passed|tests failed" build-asan/ctest.log | tail -1
  echo "build seconds: $build_seconds"
  echo "test seconds: $(( $(date +%s) - start ))"
  echo "reports: $(grep -cE "ERROR: AddressSanitizer|runtime error:|ERROR: LeakSanitizer" build-asan/ctest.log || true)"
  echo "excluded: python_module (not built: the interpreter is not instrumented), cmake_package (builds an unsanitized consumer)"
} >reports/sanitizer.txt
cat reports/sanitizer.txt
exit $rc

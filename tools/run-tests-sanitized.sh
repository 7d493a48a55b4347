#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (-DRCGAIN_SANITIZE=ON,
# in build-asan/): any report fails its test. Leaves out only what cannot load a sanitized
# library: the Python module (the interpreter is not instrumented) and the installed-package
# check (it builds an unsanitized consumer). Writes reports/sanitizer.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRCGAIN_SANITIZE=ON -DRCGAIN_BUILD_PYTHON=OFF \
  -DRCGAIN_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build-asan -j"$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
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
  echo "compiler: $(c++ --version | head -1)"
  echo "date: $(date -u +%Y-%m-%d)"
  grep -E "tests passed|tests failed" build-asan/ctest.log | tail -1
  echo "seconds: $(( $(date +%s) - start ))"
  echo "reports: $(grep -cE "ERROR: AddressSanitizer|runtime error:|ERROR: LeakSanitizer" build-asan/ctest.log || true)"
  echo "excluded: python_module (not built: the interpreter is not instrumented), cmake_package (builds an unsanitized consumer)"
} >reports/sanitizer.txt
cat reports/sanitizer.txt
exit $rc

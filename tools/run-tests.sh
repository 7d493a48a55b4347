#!/usr/bin/env bash
# Set-up, build (Release, in build/), then the whole test suite via ctest. Non-zero exit on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"
tests/seed-ctest-costs.sh build  # long tests first on a fresh clone
ctest --test-dir build --output-on-failure -j"$(nproc)"

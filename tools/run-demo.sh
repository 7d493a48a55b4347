#!/usr/bin/env bash
# Set-up, Release build in build/, then the main job on the bundled default.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target rcgain_cli >/dev/null
exec build/rcgain tune "$@"

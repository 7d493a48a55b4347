#!/usr/bin/env bash
# Builds (Release), runs every Google Benchmark binary under tools/bench/ and regenerates
# reports/benchmarks.md from their JSON output, naming the machine. Takes about 5 minutes
# (puma560's and the larger random robots' bounds run against their time limits).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" >/dev/null
mkdir -p reports/bench
for b in bench_dynamics bench_design bench_bounds; do
  echo "running $b" >&2
  "build/tools/bench/$b" --benchmark_format=json --benchmark_out="reports/bench/$b.json" --benchmark_out_format=json >/dev/null
done
/usr/bin/python3 tools/render_benchmarks.py reports/bench > reports/benchmarks.md.tmp
mv reports/benchmarks.md.tmp reports/benchmarks.md
echo "wrote reports/benchmarks.md" >&2

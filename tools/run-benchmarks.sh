#!/usr/bin/env bash
# Builds (Release), runs every Google Benchmark binary under tools/bench/, the process timings and
# the scipy baseline, and regenerates reports/benchmarks.md from their JSON output, naming the
# machine. Takes about 50 minutes, 40 of them the bound search's growth table
# (tools/bench/bounds_growth.sh: random robots n = 2..8 and the bundled arms, many against their
# time limits); `--keep-growth` keeps reports/bench/bounds_growth.jsonl from an earlier run.
set -euo pipefail
cd "$(dirname "$0")/.."
keep_growth=0
[ "${1:-}" = "--keep-growth" ] && keep_growth=1
tools/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" >/dev/null
mkdir -p reports/bench
for b in bench_dynamics bench_design bench_simulate bench_bounds; do
  echo "running $b" >&2
  # repeated benchmarks (bench_simulate's fastest_of) run their repetitions interleaved at random
  "build/tools/bench/$b" --benchmark_enable_random_interleaving=true --benchmark_format=json \
    --benchmark_out="reports/bench/$b.json" --benchmark_out_format=json >/dev/null
done
if [ "$keep_growth" = 0 ] || [ ! -f reports/bench/bounds_growth.jsonl ]; then
  echo "running tools/bench/bounds_growth.sh (about 40 minutes)" >&2
  tools/bench/bounds_growth.sh build
fi
# whole processes, and the hand-written scipy loop the simulator is measured against,
# measured here in the same run rather than quoted
echo "running process timings and tools/scipy_baseline.py (about 2 minutes)" >&2
/usr/bin/python3 tools/bench/process_time.py reports/bench/process_simulate_paper.json 20 -- \
  build/rcgain simulate data/cases/paper.json --quiet
/usr/bin/python3 tools/scipy_baseline.py --t-end 50 --json reports/bench/scipy_baseline.json >/dev/null
/usr/bin/python3 tools/render_benchmarks.py reports/bench > reports/benchmarks.md.tmp
mv reports/benchmarks.md.tmp reports/benchmarks.md
echo "wrote reports/benchmarks.md" >&2

#!/usr/bin/env bash
# The growth of the certified bound search with the number of joints: all six constants
# for random robots of the tests' generator (n = 2..8, seeds 1-3) and for the bundled 6- and 7-joint
# arms, at tolerances 1e-2 and 1e-3, one process per run so each run's peak memory is its own.
# Random robots with up to 6 joints and the 6-joint arms stop at 60 s, those with 7 or 8 joints and
# the 7-joint arms at 120 s (the targets). Writes reports/bench/bounds_growth.jsonl (a header line naming the machine, then a line
# per run); tools/render_benchmarks.py renders it into reports/benchmarks.md. About 40 minutes.
#   tools/bench/bounds_growth.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build}/tools/bench/bounds_growth
out=reports/bench/bounds_growth.jsonl
mkdir -p reports/bench
tmp=$(mktemp)
trap 'rm -f "$tmp"' EXIT
/usr/bin/python3 - >"$tmp" <<'PY'
import datetime, json, os, subprocess
cpu = subprocess.run(["sh", "-c", "lscpu | sed -n 's/^Model name: *//p'"], capture_output=True, text=True).stdout.strip()
print(json.dumps({"machine": cpu, "cpus": os.cpu_count(), "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}))
PY
for tol in 1e-2 1e-3; do
  for n in 2 3 4 5 6 7 8; do
    for seed in 1 2 3; do
      echo "random n=$n seed=$seed tol=$tol" >&2
      limit=60
      [ "$n" -ge 7 ] && limit=120  # the targets: 60 s for a 6-joint arm, 120 s for a 7-joint one
      "$bin" --n "$n" --seed "$seed" --tol "$tol" --max-seconds "$limit" >>"$tmp"
    done
  done
  for r in puma560.json:60 ur5.urdf:60 panda.json:120 iiwa14.urdf:120; do
    echo "${r%%:*} tol=$tol" >&2
    "$bin" --robot "data/robots/${r%%:*}" --tol "$tol" --max-seconds "${r##*:}" >>"$tmp"
  done
done
mv "$tmp" "$out"
trap - EXIT
echo "wrote $out" >&2

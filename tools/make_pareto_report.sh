#!/usr/bin/env bash
# Regenerates reports/pareto.md and reports/figures/pareto-{paper,puma560}.{png,svg}: rcgain pareto
# on the paper case (continuous controller) and on the PUMA 560 case (controller sampled at its
# 1 kHz control.rate), each point's gains, certificate, error and torque use, the time taken, and
# the case's own gains verified beside them.   tools/make_pareto_report.sh [RCGAIN]
set -euo pipefail
cd "$(dirname "$0")/.."
rc=${1:-build/rcgain}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p reports/figures
for c in paper puma560; do
  echo "pareto $c" >&2
  bounds=()
  [ -f "data/bounds/$c.json" ] && bounds=(--bounds "data/bounds/$c.json")
  code=0
  /usr/bin/time -f "%e" -o "$tmp/$c.time" "$rc" pareto "data/cases/$c.json" "${bounds[@]}" --quiet --out "$tmp/$c" \
    >"$tmp/$c.txt" 2>"$tmp/$c.err" || code=$?
  echo "$code" >"$tmp/$c.code"
  cp "$tmp/$c/pareto.png" "reports/figures/pareto-$c.png"
  cp "$tmp/$c/pareto.svg" "reports/figures/pareto-$c.svg"
  # the case's own gains, for comparison (exit 1 when they fail verification)
  "$rc" verify "data/cases/$c.json" "${bounds[@]}" --quiet --json "$tmp/$c.own.json" >/dev/null 2>&1 || [ $? -eq 1 ]
done
/usr/bin/python3 tools/render_pareto.py "$tmp" paper puma560 >reports/pareto.md.tmp
mv reports/pareto.md.tmp reports/pareto.md
echo "wrote reports/pareto.md" >&2

#!/usr/bin/env bash
# Regenerates reports/robustness.md: the bad-input suite by family, its Python and server families
# and the server's load and stop checks (run now), the hostile requests
# (runaway and crashing requests) with their exit code, wall time and message (run now), the fuzzing figures
# (reports/fuzz/*.txt, from tools/fuzz.sh) and the sanitizer result (reports/sanitizer.txt, from
# tools/run-tests-sanitized.sh).
#   tools/make_robustness_report.sh   (after cmake --build build)
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/rcgain ] && [ -x build/tests/rcgain_tests ] || { echo "build first (tools/run-tests.sh)" >&2; exit 2; }
w=$(mktemp -d)
trap 'rm -rf "$w"' EXIT
build/tests/rcgain_tests --gtest_filter='Table/BadInputs*' --gtest_output=json:"$w/bad.json" >/dev/null 2>&1 || true
PYTHONPATH=build/python /usr/bin/python3 tests/python_bad_inputs.py data --json "$w/python.json" >/dev/null || true
for mode in table load stop; do
  /usr/bin/python3 tests/server_checks.py build/rcgain data "$mode" --json "$w/server_$mode.json" >/dev/null || true
done
/usr/bin/python3 tools/render_robustness.py "$w" > reports/robustness.md.tmp
mv reports/robustness.md.tmp reports/robustness.md
echo "wrote reports/robustness.md" >&2

#!/usr/bin/env bash
# Seeds ctest's scheduler with the tests' measured costs (tests/ctest-costs.txt) in a build
# directory that has none yet, so that a fresh clone starts the long tests first instead of
# finding them last (ctest orders by cost, longest first, and otherwise by declaration). Only
# the order changes: every test still runs. Regenerate the file from a finished run with
#   cp BUILD/Testing/Temporary/CTestCostData.txt tests/ctest-costs.txt
set -euo pipefail
dir="$1"
src="$(dirname "$0")/ctest-costs.txt"
mkdir -p "$dir/Testing/Temporary"
if [ -f "$src" ] && [ ! -f "$dir/Testing/Temporary/CTestCostData.txt" ]; then
  cp "$src" "$dir/Testing/Temporary/CTestCostData.txt"
fi

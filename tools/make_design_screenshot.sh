#!/usr/bin/env bash
# Refreshes reports/figures/design-page.png: the browser test (tests/browser/design_loop.mjs) run
# against build/rcgain with the paper case's whole front (rcgain pareto, verified without the
# agreement runs), keeping its screenshot of the page after a click on the map and a save.
#   tools/make_design_screenshot.sh [RCGAIN]
set -euo pipefail
cd "$(dirname "$0")/.."
rc=${1:-build/rcgain}
front=$(mktemp -d)
trap 'rm -rf "$front"' EXIT
"$rc" pareto data/cases/paper.json --out "$front" --no-agreement --no-plots --quiet >/dev/null
node tests/browser/design_loop.mjs "$rc" "$PWD" reports/figures/design-page.png "$front/pareto.json"

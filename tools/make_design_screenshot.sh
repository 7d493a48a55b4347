#!/usr/bin/env bash
# Refreshes reports/figures/design-page.png: the browser test (tests/browser/design_loop.mjs) run
# against build/rcgain, keeping its screenshot of the page after a click on the map and a save.
#   tools/make_design_screenshot.sh [RCGAIN]
set -euo pipefail
cd "$(dirname "$0")/.."
rc=${1:-build/rcgain}
node tests/browser/design_loop.mjs "$rc" "$PWD" reports/figures/design-page.png

#!/usr/bin/env bash
# Installs every Debian package rcgain needs, and the design page's npm packages. Idempotent: when
# everything is present it only checks (dpkg-query, a hash of the npm lock file) and returns in well
# about a second; otherwise apt-get update + install, npm ci.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev nlohmann-json3-dev libcli11-dev libboost-dev
  liburdfdom-dev liborocos-kdl-dev libkdl-parser-dev
  libgtest-dev libgmock-dev libbenchmark-dev pybind11-dev python3-dev
  libnlopt-cxx-dev coinor-libipopt-dev
  libmpfr-dev libssl-dev libtinyxml2-dev
  python3-numpy python3-scipy python3-matplotlib python3-jsonschema
  clang libclang-rt-14-dev
  libcpp-httplib-dev chromium
  libmujoco-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  echo "setup: done" >&2
fi

# The design page's charting library (Plotly, served by rcgain serve: no CDN) and the browser
# test's driver (playwright-core, on Debian's chromium), from the npm registry at the versions
# tools/web/package-lock.json pins, with the machine's own Node.js and npm (Debian's npm package
# conflicts with the nodesource node these machines carry). Skipped when node_modules matches the
# lock file; without npm the page cannot be served and the browser test skips, saying so.
web="$(dirname "$0")/web"
if ! command -v npm >/dev/null; then
  echo "setup: no npm on PATH: rcgain serve's page and the browser test need tools/web's npm packages" >&2
  exit 0
fi
stamp="$web/node_modules/.rcgain-lock.sha256"
want=$(sha256sum "$web/package-lock.json" | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "setup: npm ci in tools/web" >&2
  (cd "$web" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
  echo "$want" >"$stamp"
fi

#!/usr/bin/env bash
# Installs every Debian package rcgain needs. Idempotent: when everything is present it only
# checks (dpkg-query) and returns in well under a second; otherwise apt-get update + install.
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
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "setup: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done" >&2

#!/usr/bin/env bash
# Installs rcgain into a temporary prefix, builds a consumer against the CMake package and checks
# what it computes.   tests/package_check.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
cmake -S "$src/tests/consumer" -B "$tmp/consumer" -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$tmp/consumer" >/dev/null
out=$("$tmp/consumer/consumer" "$src/data/robots/paper-3dof.json")
# M33 = m3 l3²/3 + m l3² for the paper arm
/usr/bin/python3 -c "import sys; v=float(sys.argv[1]); e=4.8*0.4331**2/3+0.5*0.4331**2; sys.exit(0 if abs(v-e)<1e-12 else 1)" "$out"
test -x "$tmp/prefix/bin/rcgain"
echo "package: consumer built against the installed rcgain::rcgain, M33 = $out"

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
# the installed rcgain serve finds its HTTP module in LIBDIR/rcgain and serves
"$tmp/prefix/bin/rcgain" serve "$src/data/cases/paper.json" --port 0 --no-pareto --out "$tmp/out" >"$tmp/serve.txt" 2>&1 &
pid=$!
for _ in $(seq 300); do grep -q "rcgain serve: http" "$tmp/serve.txt" && break; kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
kill -INT "$pid" 2>/dev/null || true
wait "$pid" || true
grep -q "rcgain serve: http" "$tmp/serve.txt" || { echo "package: the installed rcgain serve did not start:"; cat "$tmp/serve.txt"; exit 1; }
# the installed rcgain tunes with Ipopt, loaded from its module in LIBDIR/rcgain (the dynamic
# loader's file trace names the copy it mapped)
LD_DEBUG=files "$tmp/prefix/bin/rcgain" tune "$src/data/cases/paper.json" --quiet --no-plots --out "$tmp/tune" \
  >"$tmp/tune.txt" 2>"$tmp/tune.err" || { echo "package: the installed rcgain tune failed:"; tail -5 "$tmp/tune.txt" "$tmp/tune.err"; exit 1; }
grep -q "verdict: PASS" "$tmp/tune.txt" || { echo "package: the installed rcgain tune did not pass:"; cat "$tmp/tune.txt"; exit 1; }
grep -Eq "file=$tmp/prefix/lib[^ ]*/rcgain/rcgain_ipopt\.so " "$tmp/tune.err" || {
  echo "package: the installed rcgain did not load its own rcgain_ipopt.so:"; grep "rcgain_ipopt" "$tmp/tune.err"; exit 1; }
echo "package: consumer built against the installed rcgain::rcgain, M33 = $out"

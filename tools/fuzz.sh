#!/usr/bin/env bash
# libFuzzer on one reader: tools/fuzz.sh TARGET SECONDS
#   (TARGET: robot_json | urdf | case | gainset | design_api, the design server's JSON API)
# Builds build-fuzz/ with clang (-DRCGAIN_FUZZ=ON: libFuzzer + ASan + UBSan), seeds the corpus from
# data/, runs for SECONDS and writes the final statistics to reports/fuzz/TARGET.txt. A crashing
# input is left in build-fuzz/artifacts/TARGET/ and the script exits non-zero.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:?usage: tools/fuzz.sh robot_json|urdf|case|gainset|design_api SECONDS}
seconds=${2:?usage: tools/fuzz.sh TARGET SECONDS}
case "$target" in robot_json|urdf|case|gainset|design_api) ;; *) echo "fuzz.sh: unknown target '$target'" >&2; exit 2 ;; esac
tools/setup.sh
if [ ! -f build-fuzz/CMakeCache.txt ]; then
  CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRCGAIN_FUZZ=ON \
    -DRCGAIN_BUILD_TESTS=OFF -DRCGAIN_BUILD_BENCHMARKS=OFF -DRCGAIN_BUILD_PYTHON=OFF >/dev/null
fi
cmake --build build-fuzz -j"$(nproc)" --target "fuzz_$target" >/dev/null
corpus=build-fuzz/corpus/$target
art=build-fuzz/artifacts/$target
mkdir -p "$corpus" "$art" reports/fuzz
data=$(pwd)/data
case "$target" in
  robot_json) cp data/robots/*.json "$corpus/" ;;
  urdf) cp data/robots/*.urdf "$corpus/" ;;
  case) cp data/cases/*.json "$corpus/" ;;
  gainset)
    for c in data/cases/*.json; do
      /usr/bin/python3 - "$data" "$c" "$corpus" <<'PY'
import hashlib, json, os, sys
data, case, out = sys.argv[1:]
c = json.load(open(case))
case_abs = os.path.abspath(case)
robot = os.path.normpath(os.path.join(os.path.dirname(case_abs), c["robot"]))
sha = lambda p: hashlib.sha256(open(p, "rb").read()).hexdigest()
g = {"case": case_abs, "gains": c["gains"],
     "certificate": {"certified": True, "gamma": 0.1, "constants_source": "certified",
                     "inputs": {"sha256": {"case": sha(case_abs), "robot": sha(robot)}}}}
open(os.path.join(out, "gainset_" + os.path.basename(case)), "w").write(json.dumps(g))
PY
    done ;;
  design_api)
    # a route byte (0 contour, 1 certify, 2 simulate, 3 save, 4 info, 5 pareto) and a request body
    /usr/bin/python3 - "$corpus" <<'PY'
import json, os, sys
out = sys.argv[1]
g = {"alpha": 0.994568, "kp": 2803.7, "kd": 119.462, "kD1": 16.0389}
seeds = [(0, {"kp": 1200, "kD1": 200, "alpha": [0.5, 4], "kd": [700, 1400], "n": 20}), (1, g), (2, g),
         (3, dict(g, kp=300, name="fuzz")), (4, {}), (5, {}), (1, {"alpha": 2.47, "kp": 1e7, "kd": 1e7, "kD1": 200})]
for k, (route, body) in enumerate(seeds):
    open(os.path.join(out, "seed%d" % k), "wb").write(bytes([route]) + json.dumps(body).encode())
PY
    ;;
esac
log=build-fuzz/fuzz-$target.log
set +e
build-fuzz/tests/fuzz/fuzz_$target "$corpus" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 \
  -print_final_stats=1 -artifact_prefix="$art/" >"$log" 2>&1
rc=$?
set -e
{
  echo "target: fuzz_$target ($(uname -m), $(nproc) cores, $(date -u +%Y-%m-%d))"
  echo "seconds: $seconds"
  echo "exit: $rc"
  grep -E "^stat::|^#[0-9]+.*(DONE|pulse)" "$log" | tail -12
  grep -E "cov: [0-9]+" "$log" | tail -1
  ls "$art" | sed 's/^/artifact: /'
} >"reports/fuzz/$target.txt"
cat "reports/fuzz/$target.txt"
exit $rc

#!/usr/bin/env bash
# The JSON the tool writes, and the bundled inputs, validate against data/schema/; a document
# with a required field removed does not.
set -euo pipefail
cli=$1
root=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
v() { /usr/bin/python3 "$root/tools/validate_schemas.py" "$@"; }
"$cli" certify "$root/data/cases/paper.json" --constants reported --json "$tmp/reported.json" --quiet >/dev/null
"$cli" certify "$root/data/cases/paper.json" --json "$tmp/certified.json" --quiet >/dev/null
v certificate "$tmp/reported.json" "$tmp/certified.json"
v robot "$root"/data/robots/*.json
v case "$root"/data/cases/*.json
"$cli" tune "$root/data/cases/paper.json" --no-plots --quiet --out "$tmp/out" >/dev/null
v gainset "$tmp/out/certified_gains.json"
# a short front (exit 1: fewer than 8 points) is still a complete document
"$cli" pareto "$root/data/cases/paper.json" --points 2 --grid 3 --max-evals 6 --no-agreement --no-plots --quiet \
  --out "$tmp/pareto" >/dev/null || [ $? -eq 1 ]
v pareto "$tmp/pareto/pareto.json"
v gainset "$tmp"/pareto/pareto/point-*.json
/usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); del d['gamma']; json.dump(d, open(sys.argv[2],'w'))" \
  "$tmp/reported.json" "$tmp/broken.json"
if v certificate "$tmp/broken.json" >/dev/null; then
  echo "a certificate without gamma validated" >&2
  exit 1
fi
echo "schemas: all documents validate"

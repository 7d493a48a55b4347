#!/usr/bin/env bash
# Regenerates reports/paper-reproduction.md and reports/figures/ from rcgain's own output.
#   tools/make_report.sh [RCGAIN]      (default build/rcgain; builds it when missing)
set -euo pipefail
cd "$(dirname "$0")/.."
rc=${1:-build/rcgain}
if [ ! -x "$rc" ]; then
  tools/setup.sh
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build -j"$(nproc)" --target rcgain_cli >/dev/null
fi
case_file=data/cases/paper.json
w=reports/work
rm -rf "$w"
mkdir -p "$w" reports/figures
q=--quiet
# the paper's own form of the constants (the case's "bounds_form"), then the norm form beside it
"$rc" bounds --robot data/robots/paper-3dof.json --form paper --json "$w/bounds.json" $q >/dev/null
"$rc" bounds --robot data/robots/paper-3dof.json --form norm --json "$w/bounds-norm.json" $q >/dev/null
"$rc" certify "$case_file" --form norm --constants certified --json "$w/cert-norm.json" $q >/dev/null || true
"$rc" tune "$case_file" --form norm --no-plots --quiet --out "$w/tuned-norm" >/dev/null || true
"$rc" certify "$case_file" --constants reported --json "$w/cert-reported.json" $q >/dev/null || true
"$rc" certify "$case_file" --constants certified --json "$w/cert-certified.json" $q >/dev/null || true
# c1, c2 from the reported kg, kM, kc1, kc2 and the stand-in reference (not the reported c1, c2)
/usr/bin/python3 - "$case_file" "$w/case-derived.json" <<'PY'
import json, os, sys
c = json.load(open(sys.argv[1]))
for key in ("robot", "bounds"):  # the copy's relative paths, resolved from the case's directory
    if key in c:
        c[key] = os.path.abspath(os.path.join(os.path.dirname(sys.argv[1]), c[key]))
for k in ("c1", "c2"):
    c["reported_constants"].pop(k, None)
json.dump(c, open(sys.argv[2], "w"), indent=2)
PY
"$rc" certify "$w/case-derived.json" --constants reported --json "$w/cert-derived.json" $q >/dev/null || true
"$rc" design "$case_file" --kp 1200 --target-gamma 0.04 --constants reported --json "$w/design-reported.json" $q >/dev/null
"$rc" design "$case_file" --kp 1200 --target-gamma 0.04 --constants certified --json "$w/design-certified.json" $q >/dev/null
"$rc" verify "$case_file" --json "$w/verify-paper-gains.json" >/dev/null || true
"$rc" tune "$case_file" --no-plots --quiet --out "$w/tuned" >/dev/null || true
# the lowest controller rate at which each gain set still passes (bisection), and the L2 gain measured
"$rc" verify "$case_file" --initial moving --constants reported --no-agreement --lowest-rate --rate-range 100:20000 \
  --json "$w/verify-paper-rate.json" $q >/dev/null || true
"$rc" verify "$case_file" --initial rest --constants reported --no-agreement --lowest-rate --rate-range 100:20000 \
  --json "$w/verify-paper-rate-rest.json" $q >/dev/null || true
"$rc" verify "$w/tuned/certified_gains.json" --no-agreement --lowest-rate --rate-range 100:20000 \
  --json "$w/verify-tuned-rate.json" $q >/dev/null || true
"$rc" contour "$case_file" --constants reported --alpha 0.5:3.3:300 --kd 700:1400:300 --kp 1200 --json "$w/contour-reported.json" $q >/dev/null
for ctl in rc pid ct; do "$rc" simulate "$case_file" --controller $ctl --json "$w/sim-$ctl.json" >/dev/null || true; done
"$rc" simulate "$case_file" --controller ct --friction compensated --json "$w/sim-ct-comp.json" >/dev/null || true
for N in 1 2 4 8 12; do "$rc" simulate "$case_file" --N $N --json "$w/sim-N$N.json" >/dev/null || true; done
if /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then
  /usr/bin/python3 tools/plot_contour.py "$w/contour-reported.json" reports/figures/fig1-contour-reported-constants
  tools/make_sim_figures.sh "$case_file" "$w/figs" "$rc"
  for f in fig2-tracking fig3a-compensated fig3b-uncompensated fig4-oscillators; do
    cp "$w/figs/$f.png" "$w/figs/$f.svg" reports/figures/
  done
fi
/usr/bin/python3 tools/render_report.py "$w" > reports/paper-reproduction.md.tmp
mv reports/paper-reproduction.md.tmp reports/paper-reproduction.md
rm -rf "$w"
echo "wrote reports/paper-reproduction.md" >&2

#!/usr/bin/env bash
# The paper's Figs. 2-4 equivalents for a case: simulations by `rcgain simulate`, plots by
# tools/plot_sim.py.   tools/make_sim_figures.sh CASE OUTDIR [RCGAIN]
set -euo pipefail
case_file=$1
out=$2
rcgain=${3:-build/rcgain}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out/runs"
sim() { "$rcgain" simulate "$case_file" --samples 4000 --csv "$out/runs/$1.csv" --json "$out/runs/$1.json" "${@:2}" >/dev/null; }
sim rc
sim pid --controller pid
sim ct --controller ct
sim ct-comp --controller ct --friction compensated
for N in 1 2 4 8 12; do sim "rc-N$N" --N "$N"; done
py=/usr/bin/python3
$py "$here/plot_sim.py" tracking "$out/runs/rc.csv" "$out/fig2-tracking"
$py "$here/plot_sim.py" errors "$out/fig3a-compensated" "Tracking error, computed torque with friction compensation" \
  "RC=$out/runs/rc.csv" "PID=$out/runs/pid.csv" "CT (compensated)=$out/runs/ct-comp.csv"
$py "$here/plot_sim.py" errors "$out/fig3b-uncompensated" "Tracking error, friction not compensated" \
  "RC=$out/runs/rc.csv" "PID=$out/runs/pid.csv" "CT=$out/runs/ct.csv"
args=()
for N in 1 2 4 8 12; do args+=("N = $N=$out/runs/rc-N$N.csv"); done
$py "$here/plot_sim.py" errors "$out/fig4-oscillators" "Repetitive controller, N oscillators" "${args[@]}"

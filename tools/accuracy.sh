#!/usr/bin/env bash
# Reproduces every figure of docs/accuracy.md: for each of the paper's two experiments
# (vectors/accuracy/paper_*.toml), a calibration run (--seed 101) fitted with hypercube
# calibrate, an evaluation run (the scenario's own seed) with that calibration, its analysis
# (statistics and the Fig. 13-15 plots) and its error budget; then the paper's four standard
# deviations beside ours, each required within +-30 %.
#   tools/accuracy.sh [HYPERCUBE] [OUT]     (defaults: build/default/tools/hypercube, out/accuracy)
# Exit 0: all four within +-30 %; 1: a figure outside; 2: a step failed.
set -eEuo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
hc=${1:-$here/build/default/tools/hypercube}
out=${2:-$here/out/accuracy}
[ -x "$hc" ] || { echo "accuracy.sh: $hc is not built (cmake --build --preset default)" >&2; exit 2; }
mkdir -p "$out"
out=$(cd "$out" && pwd)  # absolute: scenario paths are resolved against the scenario's folder
trap 'echo "accuracy.sh: a step failed (see above); no figures are reported" >&2; exit 2' ERR

run() {  # name
  local name=$1 sc=$here/vectors/accuracy/$1.toml
  rm -rf "$out/$name".*  # never report a previous run's files
  echo "== $name: calibration run (seed 101) and fit" >&2
  "$hc" gen "$sc" -o "$out/$name.cal_set" --seed 101 --overwrite --quiet >/dev/null
  "$hc" calibrate "$out/$name.cal_set" -o "$out/$name.cal.json" > "$out/$name.calibrate.txt"
  echo "== $name: evaluation run with that calibration" >&2
  "$hc" gen "$sc" -o "$out/$name.set" --overwrite --quiet \
    --set "firmware.calibration=\"$out/$name.cal.json\"" >/dev/null
  "$hc" analyze "$out/$name.set" --carrier 0 -o "$out/$name.analysis" > "$out/$name.analyze.txt"
  echo "== $name: error budget" >&2
  "$hc" budget "$sc" --quiet --set "firmware.calibration=\"$out/$name.cal.json\"" \
    --json "$out/$name.budget.json" > "$out/$name.budget.txt"
  rm -rf "$out/$name.cal_set"
}
run paper_xy_table
run paper_robot
trap - ERR

python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
paper = {"paper_xy_table": (10.0, 16.5), "paper_robot": (18.6, 13.7)}  # mm (Figs. 6 and 15)
ok = True
rows = []
for name, (px, py) in paper.items():
    s = json.load(open(f"{out}/{name}.analysis/summary.json"))
    t = s["tracks"][0]
    ox, oy = t["x"]["sigma_mm"], t["y"]["sigma_mm"]
    for axis, p, o in (("X", px, ox), ("Y", py, oy)):
        d = (o - p) / p
        good = abs(d) <= 0.30
        ok &= good
        rows.append(f"{name:15s} sigma_{axis}  paper {p:5.1f} mm  ours {o:5.1f} mm  {100*d:+5.0f} %  {'ok' if good else 'OUTSIDE +-30 %'}")
text = "\n".join(rows) + "\n"
open(f"{out}/paper_comparison.txt", "w").write(text)
sys.stdout.write(text)
sys.exit(0 if ok else 1)
PY

#!/usr/bin/env bash
# hil_same_name.sh HYPERCUBE FW.elf SET OUT: one hil run of three copies of SET, two in folders of
# the same name (a/NAME, b/NAME) and one renamed (other): every set must get its own frame log
# and its own entry in summary.json (a set's outputs are named from its folder, made unique).
set -eu
hc=$1 fw=$2 set=$3 out=$4
name=$(basename "$set")
rm -rf "$out"; mkdir -p "$out/in/a" "$out/in/b"
cp -r "$set" "$out/in/a/$name"; cp -r "$set" "$out/in/b/$name"; cp -r "$set" "$out/in/other"
"$hc" hil --vboard "$fw" "$out/in/a/$name" "$out/in/b/$name" "$out/in/other" --frames 20 -q \
  --no-report -o "$out/run" >/dev/null
for f in "${name}_lockstep" "${name}-2_lockstep" "other_lockstep"; do
  log="$out/run/$f.frames.csv"
  [ -f "$log" ] || { echo "missing frame log $log"; ls "$out/run"; exit 1; }
  rows=$(($(wc -l <"$log") - 1))
  [ "$rows" -eq 20 ] || { echo "$log has $rows rows, expected 20 (one set's blocks)"; exit 1; }
done
names=$(python3 -c 'import json,sys; print(" ".join(s["name"] for s in json.load(open(sys.argv[1]))["sets"]))' "$out/run/summary.json")
[ "$names" = "$name ${name}-2 other" ] || { echo "summary.json names: $names"; exit 1; }
echo "three sets, three frame logs of 20 rows: $names"

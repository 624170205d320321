#!/usr/bin/env bash
# Fixture of BoardConfigTest.AfterPushTheBoardAloneProducesTheFramesGenPredictsForTheCalibration:
# a calibration fitted on vectors/sets/xy_table, and 1 s of the xy_table scenario generated with
# it (the frames `gen --set firmware.calibration=CAL.json` predicts).
#   board_live_set.sh HYPERCUBE REPO OUT
set -euo pipefail
h=$1 repo=$2 out=$3
rm -rf "$out"
mkdir -p "$out"
"$h" calibrate "$repo/vectors/sets/xy_table" -o "$out/cal.json" >/dev/null
"$h" gen "$repo/vectors/scenarios/xy_table.toml" --duration 1 --quiet \
  --set "firmware.calibration=\"$out/cal.json\"" -o "$out/set"
echo "PASS board live set: $out"

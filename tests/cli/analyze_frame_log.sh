#!/usr/bin/env bash
# analyze_frame_log.sh HYPERCUBE FW.elf SET OUT: `hypercube analyze` reads the frame log that
# `hypercube hil` wrote. A lockstep run of the whole set on the virtual board is bit-exact, so
# `analyze LOG --set SET` must give the summary of `analyze SET` (every track, statistic,
# exclusion and histogram equal; only the input differs). Without --set the log is refused with
# a message that says to give it.
set -u
hc=$1 fw=$2 set=$3 out=$4
rm -rf "$out" && mkdir -p "$out"
"$hc" hil --vboard "$fw" "$set" -q --no-report -o "$out/hil" >"$out/hil.log" 2>&1 ||
  { echo "FAIL: hil exit $?"; cat "$out/hil.log"; exit 1; }
log=$(find "$out/hil" -name '*frames.csv' | head -1)
err=$("$hc" analyze "$log" 2>&1); rc=$?
echo "without --set: exit $rc: $err"
[ "$rc" -eq 2 ] && case $err in *"--set SET"*) ;; *) false ;; esac ||
  { echo "FAIL: a frame log without --set is not refused with a clear message"; exit 1; }
"$hc" analyze "$log" --set "$set" -o "$out/log" || { echo "FAIL: analyze LOG --set exit $?"; exit 1; }
"$hc" analyze "$set" -o "$out/set" >/dev/null || { echo "FAIL: analyze SET exit $?"; exit 1; }
python3 - "$out/log/summary.json" "$out/set/summary.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
differ = [k for k in sorted(set(a) | set(b)) if k != "input" and a.get(k) != b.get(k)]
if differ or not a["tracks"]:
    sys.exit(f"FAIL: the frame log's summary differs from the set's in {differ}")
print(f"PASS: {len(a['tracks'])} track(s), summary equal to the set's")
PY

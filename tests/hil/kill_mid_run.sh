#!/usr/bin/env bash
# kill_mid_run.sh HYPERCUBE FW.elf SET OUT: starts a 30 s real-time `hypercube hil` run on the
# virtual board, kills it with SIGKILL once 50 frames are logged, and checks that the
# summary.json it left behind never reads as a pass: no verdict and no exit code (the run did
# not finish), and the set that was running is "incomplete".
set -u
h=$1 fw=$2 set=$3 out=$4
rm -rf "$out"
"$h" hil --vboard "$fw" "$set" --mode realtime --seconds 30 -q --no-report -o "$out" \
  >/dev/null 2>&1 &
pid=$!
logged=0
for _ in $(seq 1 300); do  # up to 30 s
  log=$(find "$out" -name '*frames.csv' 2>/dev/null | head -1)
  [ -n "$log" ] && logged=$(($(wc -l <"$log") - 1))
  [ "$logged" -ge 50 ] && break
  sleep 0.1
done
kill -9 "$pid"
wait "$pid" 2>/dev/null
s=$out/summary.json
[ "$logged" -ge 50 ] || { echo "only $logged frames logged before the kill"; exit 1; }
[ -f "$s" ] || { echo "no $s"; exit 1; }
fail() { echo "$1"; head -40 "$s"; exit 1; }
grep -q '^  "verdict": "incomplete",$' "$s" || fail "the summary has a verdict"
grep -q '^  "exit_code": null,$' "$s" || fail "the summary has an exit code"
grep -q '^  "complete": false,$' "$s" || fail "the summary says complete"
grep -q '"verdict": "pass"' "$s" && fail "a set reads as a pass"
echo "killed after $logged frames: summary.json has verdict incomplete, exit_code null;" \
  "the running set: $(grep -o '"verdict": "[a-z]*"' "$s" | tail -1)"

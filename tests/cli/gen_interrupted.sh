#!/usr/bin/env bash
# gen_interrupted.sh HYPERCUBE SCENARIO OUT: SIGTERM to `hypercube gen` while it writes must leave
# neither OUT nor its temporary folder OUT.tmp-*, and end with exit 1 and a message.
set -u
hc=$1 scenario=$2 out=$3
rm -rf "$out" "$out".tmp-*
mkdir -p "$(dirname "$out")"
"$hc" gen "$scenario" --duration 120 --quiet -o "$out" 2>"$out.err" &
pid=$!
for _ in $(seq 1 600); do  # until the temporary folder holds a stream (at most 60 s)
  ls "$out".tmp-*/*.csv >/dev/null 2>&1 && break
  sleep 0.1
done
ls -d "$out".tmp-* >/dev/null 2>&1 || { echo "no temporary folder appeared"; kill "$pid"; exit 1; }
kill -TERM "$pid"
wait "$pid"; rc=$?
cat "$out.err"
left=$(ls -d "$out" "$out".tmp-* 2>/dev/null)
rm -f "$out.err"
[ -z "$left" ] || { echo "left behind: $left"; exit 1; }
[ "$rc" -eq 1 ] || { echo "exit $rc, expected 1"; exit 1; }
echo "interrupted: exit 1, nothing left"

#!/usr/bin/env bash
# flash_then_hil.sh HYPERCUBE FW.hex AVRDUDE SET OUT: the README's real-Mega procedure on the
# virtual board. An empty virtual Mega with Debian's stk500v2 bootloader, resetting on every open
# like a Mega's DTR; the real avrdude, run by tools/flash.sh as the firmware's flash target runs
# it, flashes the firmware's .hex through it; then `hypercube hil --port` (the path a real
# board's user gives) runs the set's first 100 frames against it, handshake through the
# bootloader included. Exit status: hypercube hil's, or 9 if a step before
# it failed.
set -u
hc=$1 hex=$2 avrdude=$3 set=$4 out=$5
rm -rf "$out" && mkdir -p "$out"
link=$out/vboard.pty
"$hc" vboard --bootloader --realtime --link "$link" --seconds 120 >"$out/vboard.log" 2>&1 &
vb=$!
trap 'kill $vb 2>/dev/null; wait $vb 2>/dev/null' EXIT
for _ in $(seq 100); do [ -e "$link" ] && break; sleep 0.1; done
[ -e "$link" ] || { echo "the virtual board did not start:"; cat "$out/vboard.log"; exit 9; }
if ! "$(dirname "$0")/../../tools/flash.sh" "$avrdude" "$link" "$hex" 90 >"$out/avrdude.log" 2>&1; then
  echo "avrdude could not flash the virtual board:"; cat "$out/avrdude.log"; exit 9
fi
echo "avrdude: flashed and verified $hex"
"$hc" hil --port "$link" "$set" --frames 100 -o "$out/hil" --no-report

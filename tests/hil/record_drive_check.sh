#!/usr/bin/env bash
# record_drive_check.sh HYPERCUBE FW.elf SET OUT [kill]: the lab loop on the virtual board with a known
# answer (docs/mocap.md). `hypercube record --drive SET --seconds 2.5`: exit 0, every recorded
# frame equal to the host core on the board's codes, accuracy matching the set's own, a clean
# end line; `hypercube mocap-sim` makes the set's truth a mocap export (offset 3.2173 s, 150 ppm,
# 0.15 mm, 3 % dropouts); `calibrate RUN --mocap` aligns it within one frame (10 ms) of the
# known offset and fits; `analyze RUN --mocap` analyses it against the mocap; refusals.
# kill: the driven recording killed (SIGKILL) once 250 frames are in it: the lines left are
# complete, there is no end line, and `analyze --mocap` reads and aligns what it holds.
set -u
hc=$1 fw=$2 set=$3 out=$4 mode=${5:-}
rm -rf "$out" && mkdir -p "$out"
run=$out/run.csv
if [ "$mode" = kill ]; then
  "$hc" mocap-sim "$set" -o "$out/mocap.csv" --offset 3.2173 --drift-ppm 150 --seed 7 >/dev/null
  "$hc" record --vboard "$fw" --drive "$set" -o "$run" -q >/dev/null 2>&1 &
  pid=$!
  n=0
  for _ in $(seq 1 300); do  # up to 30 s
    [ -f "$run" ] && n=$(grep -c '^[0-9]' "$run")
    [ "$n" -ge 250 ] && break
    sleep 0.1
  done
  kill -9 "$pid"
  wait "$pid" 2>/dev/null
  [ "$n" -ge 250 ] || { echo "FAIL: only $n frames before the kill"; exit 1; }
  python3 "$(dirname "$0")/check_recording.py" "$run" killed 250 || exit 1
  "$hc" analyze "$run" --mocap "$out/mocap.csv" --led 0,0,1.5 >"$out/analyze.txt" 2>&1 ||
    { echo "FAIL: analyze of the killed recording: exit $?"; cat "$out/analyze.txt"; exit 1; }
  grep -q '^carrier0 ' "$out/analyze.txt" || { echo "FAIL: analyze"; cat "$out/analyze.txt"; exit 1; }
  echo "PASS drive kill: $(grep -c '^[0-9]' "$run") frames read back and aligned"
  exit 0
fi
"$hc" record --vboard "$fw" --drive "$set" --seconds 2.5 -o "$run" -q >"$out/record.txt" 2>&1 ||
  { echo "FAIL: record exit $?"; cat "$out/record.txt"; exit 1; }
grep -q "250 of 250 recorded frames equal the host core" "$out/record.txt" &&
  grep -q "accuracy matches the set's own" "$out/record.txt" &&
  grep -q '^# end: clean, 250 frames, 0 missing' "$run" ||
  { echo "FAIL: record"; cat "$out/record.txt"; tail -1 "$run"; exit 1; }
python3 "$(dirname "$0")/check_recording.py" "$run" clean 250 || exit 1
"$hc" mocap-sim "$set" -o "$out/mocap.csv" --offset 3.2173 --drift-ppm 150 --seed 7 >/dev/null ||
  { echo "FAIL: mocap-sim"; exit 1; }
"$hc" calibrate "$run" --mocap "$out/mocap.csv" --led 0,0,1.5 --z-m 1.5 -o "$out/cal.json" \
  >"$out/calibrate.txt" 2>&1 || { echo "FAIL: calibrate exit $?"; cat "$out/calibrate.txt"; exit 1; }
# Frame n's centre is board time 0.01 n - 0.005, set time 0.01 n + 0.005: the offset of the
# board's clock is 3.2173 + (1 + 150e-6) 0.01 = 3.227301 s.
off=$(sed -n 's/.*mocap time = \([0-9.]*\) s.*/\1/p' "$out/calibrate.txt")
awk -v o="$off" 'BEGIN { d = o - 3.227301; if (d < 0) d = -d; exit !(o != "" && d < 0.010) }' ||
  { echo "FAIL: offset '$off' s is not within 10 ms of 3.227301 s"; cat "$out/calibrate.txt"; exit 1; }
grep -q "in use held-out" "$out/calibrate.txt" || { echo "FAIL: no in-use row"; exit 1; }
# The fit pushed into the board's EEPROM, then a second driven run on the calibration the board
# holds: every frame equals the host core computed with that calibration (not the set's), and the
# recording names the stored configuration's CRC that push read back.
"$hc" board push "$out/cal.json" --vboard "$fw" --eeprom "$out/ee.bin" >"$out/push.txt" 2>&1 ||
  { echo "FAIL: board push exit $?"; cat "$out/push.txt"; exit 1; }
crc=$(sed -n 's/.*CRC \(0x[0-9A-F]*\).*/\1/p' "$out/push.txt")
"$hc" record --vboard "$fw" --eeprom "$out/ee.bin" --drive "$set" --calibration board \
  --seconds 1 -o "$out/run2.csv" -q >"$out/record2.txt" 2>&1 ||
  { echo "FAIL: record --calibration board exit $?"; cat "$out/record2.txt"; exit 1; }
grep -q "100 of 100 recorded frames equal the host core" "$out/record2.txt" &&
  grep -q "with the board's calibration and Z (CRC $crc" "$out/run2.csv" ||
  { echo "FAIL: record --calibration board (CRC '$crc')"; cat "$out/record2.txt"; head -8 "$out/run2.csv"; exit 1; }
err=$("$hc" record --vboard "$fw" --calibration board -o "$out/x.csv" 2>&1); rc=$?
[ "$rc" -eq 2 ] && case $err in *"--calibration"*) ;; *) false ;; esac ||
  { echo "FAIL: --calibration without --drive: exit $rc: $err"; exit 1; }
"$hc" analyze "$run" --mocap "$out/mocap.csv" --led 0,0,1.5 >"$out/analyze.txt" 2>&1 ||
  { echo "FAIL: analyze exit $?"; cat "$out/analyze.txt"; exit 1; }
grep -q '^carrier0 ' "$out/analyze.txt" || { echo "FAIL: analyze"; cat "$out/analyze.txt"; exit 1; }
# The recording against the set's truth: analyze reads it with --set like a hil frame log.
"$hc" analyze "$run" --set "$set" >"$out/analyze_set.txt" 2>&1 &&
  grep -q '^carrier0 ' "$out/analyze_set.txt" ||
  { echo "FAIL: analyze --set"; cat "$out/analyze_set.txt"; exit 1; }
# Refusals: a take of a sensor that did not move (the static lighting_dark set's truth) is exit 1
# naming the reason; a Vicon file without its Segments section and a missing --led are exit 2.
"$hc" mocap-sim "$(dirname "$set")/lighting_dark" -o "$out/static.csv" >/dev/null
err=$("$hc" calibrate "$run" --mocap "$out/static.csv" --led 0,0,1.5 -o "$out/x.json" 2>&1); rc=$?
[ "$rc" -eq 1 ] && case $err in *"alignment refused"*"too little motion"*) ;; *) false ;; esac ||
  { echo "FAIL: static take: exit $rc: $err"; exit 1; }
printf 'Trajectories\n100\n,,s:m1,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n1,0,1,2,3\n' >"$out/traj.csv"
err=$("$hc" analyze "$run" --mocap "$out/traj.csv" --led 0,0,1.5 2>&1); rc=$?
[ "$rc" -eq 2 ] && case $err in *"without a Segments section"*) ;; *) false ;; esac ||
  { echo "FAIL: Vicon trajectories: exit $rc: $err"; exit 1; }
err=$("$hc" calibrate "$run" --mocap "$out/mocap.csv" -o "$out/x.json" 2>&1); rc=$?
[ "$rc" -eq 2 ] && case $err in *"--led X,Y,Z"*) ;; *) false ;; esac ||
  { echo "FAIL: no --led: exit $rc: $err"; exit 1; }
[ ! -e "$out/x.json" ] || { echo "FAIL: a refused calibration wrote its file"; exit 1; }
echo "PASS drive: offset $off s (known 3.227301 s)"

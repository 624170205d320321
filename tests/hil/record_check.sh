#!/usr/bin/env bash
# record_check.sh CASE HYPERCUBE FW.elf OUT: `hypercube record` on the virtual board.
#   seconds   record 2 s: exit 0, ~200 frames, all in order at 100 Hz, the end line says clean;
#             analyze refuses it naming it a recording (it holds no reference)
#   kill      record until killed, SIGKILL once 50 frames are in the file: every line left is
#             complete, the frames in order, no end line saying clean
#   silent    record a `hypercube vboard` process through its pty (--port), then freeze it: the
#             recording ends 1 s later with a message naming the port, exit 5, the frames up to
#             then and the end line board-silent
#   unplugged the same board exits (its port goes away): exit 5, the end line link-lost
# The file is checked by tests/hil/check_recording.py.
set -u
case_=$1 hc=$2 fw=$3 out=$4
check="python3 $(dirname "$0")/check_recording.py"
rm -rf "$out" && mkdir -p "$out"
rec=$out/run.csv
case $case_ in
  seconds)
    "$hc" record --vboard "$fw" -o "$rec" --seconds 2 -q || { echo "FAIL: exit $?"; exit 1; }
    # 2 s of the host's clock is about 200 frames (201 measured unloaded); a loaded machine can
    # slow the emulation below real time, so the floor is lower: what must hold is that none is
    # lost or out of order on the board's 10 ms grid.
    $check "$rec" clean 100 || exit 1
    n=$(grep -c '^[0-9]' "$rec")
    [ "$n" -le 210 ] || { echo "FAIL: $n frames in 2 s"; exit 1; }
    # analyze refuses it by name (no reference in it), not as a malformed run
    err=$("$hc" analyze "$rec" 2>&1); rc=$?
    [ "$rc" -eq 2 ] && case $err in *"a recording of"*) ;; *) false ;; esac ||
      { echo "FAIL: analyze on a recording: exit $rc: $err"; exit 1; }
    ;;
  kill)
    "$hc" record --vboard "$fw" -o "$rec" -q >/dev/null 2>&1 &
    pid=$!
    n=0
    for _ in $(seq 1 200); do  # up to 20 s
      [ -f "$rec" ] && n=$(grep -c '^[0-9]' "$rec")
      [ "$n" -ge 50 ] && break
      sleep 0.1
    done
    kill -9 "$pid"
    wait "$pid" 2>/dev/null
    [ "$n" -ge 50 ] || { echo "FAIL: only $n frames before the kill"; exit 1; }
    $check "$rec" killed 50 || exit 1
    ;;
  silent | unplugged)
    # The board in its own process, recorded through its pty (--port): `silent` freezes it
    # (SIGSTOP: the port stays open, nothing comes), `unplugged` lets it exit (the port goes).
    link=$out/vboard.pty
    secs=60
    [ "$case_" = unplugged ] && secs=3
    # SIGHUP ignored: a stopped process in a group that has no parent outside gets one.
    (trap '' HUP; exec "$hc" vboard "$fw" --realtime --link "$link" --seconds $secs \
      >"$out/vboard.log" 2>&1) &
    vb=$!
    trap 'kill -CONT $vb 2>/dev/null; kill $vb 2>/dev/null; wait $vb 2>/dev/null' EXIT
    for _ in $(seq 100); do [ -e "$link" ] && break; sleep 0.1; done
    timeout 30 "$hc" record --port "$link" -o "$rec" -q 2>"$out/record.err" &
    pid=$!
    if [ "$case_" = silent ]; then
      n=0
      for _ in $(seq 1 200); do
        [ -f "$rec" ] && n=$(grep -c '^[0-9]' "$rec")
        [ "$n" -ge 20 ] && break
        sleep 0.1
      done
      kill -STOP $vb
    fi
    wait $pid; rc=$?
    err=$(cat "$out/record.err")
    echo "exit $rc: $err"
    [ "$rc" -eq 5 ] || { echo "FAIL: exit $rc, expected 5"; exit 1; }
    want="no FRAME from $link" word=board-silent
    [ "$case_" = unplugged ] && want="the link closed" word=link-lost
    case $err in *"$want"*) ;; *) echo "FAIL: the message does not say '$want'"; exit 1 ;; esac
    $check "$rec" killed 20 || exit 1
    tail -1 "$rec" | grep -q "^# end: $word," ||
      { echo "FAIL: the end line does not say $word: $(tail -1 "$rec")"; exit 1; }
    ;;
esac
echo "PASS $case_"

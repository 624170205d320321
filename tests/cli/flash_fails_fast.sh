#!/usr/bin/env bash
# flash_fails_fast.sh FLASH_SH AVRDUDE HEX: the flash command (tools/flash.sh, what the firmware's
# flash target runs) on a port that does not exist fails within 5 s, non-zero, with a message that
# names the port and says what to check.
set -u
flash=$1 avrdude=$2 hex=$3
port=/dev/ttyACM-hc-no-such-board
start=$(date +%s%N)
err=$(timeout 60 "$flash" "$avrdude" "$port" "$hex" 2>&1 >/dev/null); rc=$?
ms=$((($(date +%s%N) - start) / 1000000))
echo "exit $rc after $ms ms: $err"
[ "$rc" -ne 0 ] || { echo "FAIL: exit 0 without a board"; exit 1; }
[ "$ms" -lt 5000 ] || { echo "FAIL: took $ms ms (more than 5 s)"; exit 1; }
case $err in *"$port"*) ;; *) echo "FAIL: the message does not name $port"; exit 1 ;; esac
case $err in *"plugged in"*) ;; *) echo "FAIL: the message does not say what to check"; exit 1 ;; esac
# The port named by HC_FLASH_PORT is the one tried (flash another board without re-configuring).
err=$(HC_FLASH_PORT=$port-2 timeout 60 "$flash" "$avrdude" /dev/null "$hex" 2>&1 >/dev/null); rc=$?
echo "with HC_FLASH_PORT: exit $rc: $err"
[ "$rc" -ne 0 ] && case $err in *"$port-2"*) exit 0 ;; esac
echo "FAIL: HC_FLASH_PORT was not the port tried"; exit 1

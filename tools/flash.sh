#!/usr/bin/env bash
# flash.sh AVRDUDE PORT HEX [TIMEOUT_S]: flashes HEX into a Mega through its stk500v2 bootloader
# (the firmware's `flash` target and the host build's `firmware_flash` run it; docs/firmware.md).
# The port is checked first, so a board that is not there fails at once with the port it tried
# and what to check, instead of avrdude retrying until its timeout. HC_FLASH_PORT, when set,
# overrides PORT (flash another board without re-configuring). Exit status: avrdude's, 2 when the
# port is unusable, 124 when avrdude did not finish within TIMEOUT_S (default 90).
set -u
avrdude=$1 port=${HC_FLASH_PORT:-$2} hex=$3 limit=${4:-90}

fail() {
  echo "flash: $*" >&2
  exit 2
}
ports() {
  local p
  p=$(ls /dev/ttyACM* /dev/ttyUSB* 2>/dev/null | tr '\n' ' ')
  echo "${p:-none}"
}

[ -f "$hex" ] || fail "no firmware image $hex (build the firmware first)"
if [ ! -e "$port" ]; then
  fail "no serial port $port: is the Mega plugged in (USB cable, board powered)? Serial ports" \
    "here: $(ports). Pick one with -DHC_FIRMWARE_PORT=... when configuring, or HC_FLASH_PORT=..." \
    "for one run."
fi
[ -c "$port" ] || fail "$port is not a serial port (not a character device): check the port name."
if [ ! -r "$port" ] || [ ! -w "$port" ]; then
  fail "no permission to open $port: add yourself to its group ($(stat -c %G "$port"), usually" \
    "dialout: sudo usermod -aG dialout \$USER, then log in again)."
fi

echo "flash: writing $hex to $port (stk500v2 bootloader, 115200 baud, at most $limit s)"
timeout "$limit" "$avrdude" -p atmega2560 -c wiring -P "$port" -b 115200 -D -U "flash:w:$hex:i"
rc=$?
case $rc in
  0) echo "flash: $port flashed and verified" ;;
  124) echo "flash: avrdude did not finish within $limit s on $port: is it a Mega with its" \
    "bootloader (not another board)? Is another program (a serial monitor, hypercube) holding" \
    "the port?" >&2 ;;
  *) echo "flash: avrdude failed on $port (exit $rc): is it the Mega's port, is another program" \
    "holding it, is the board's bootloader intact?" >&2 ;;
esac
exit $rc

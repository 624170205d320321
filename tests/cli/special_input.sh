#!/usr/bin/env bash
# special_input.sh fifo|sparse:SIZE PATH -- COMMAND...: puts a named pipe (no writer) or a sparse
# file of SIZE (truncate -s: nothing is written) at PATH, runs COMMAND, removes PATH and exits
# with COMMAND's code (its stderr passes through).
set -u
kind=$1 path=$2; shift 2
[ "${1:-}" = "--" ] && shift
mkdir -p "$(dirname "$path")"; rm -f "$path"
case $kind in
  fifo) mkfifo "$path" ;;
  sparse:*) truncate -s "${kind#sparse:}" "$path" ;;
  *) echo "unknown kind $kind" >&2; exit 99 ;;
esac
"$@"; rc=$?
rm -f "$path"
exit $rc

#!/usr/bin/env bash
# expect_exit.sh CODE [--no-path PATH] -- COMMAND...: runs COMMAND, passes if it exits with CODE
# (and, with --no-path, if PATH does not exist afterwards: bad input must write nothing) and its
# stderr is not empty (an error names the problem).
set -u
want=$1; shift
nopath=""
if [ "${1:-}" = "--no-path" ]; then nopath=$2; shift 2; fi
[ "${1:-}" = "--" ] && shift
rm -rf "${nopath:-/nonexistent-hc-path}"
err=$("$@" 2>&1 >/dev/null); got=$?
echo "exit $got (want $want): $err"
[ "$got" -eq "$want" ] || exit 1
[ -n "$err" ] || { echo "no message on stderr"; exit 1; }
if [ -n "$nopath" ] && [ -e "$nopath" ]; then echo "$nopath was written"; exit 1; fi
exit 0

#!/usr/bin/env bash
# Regenerates a committed vector set from its scenario and compares every file byte for byte.
#   regenerate_check.sh SCENARIO.toml COMMITTED_SET SCRATCH_DIR GEN_COMMAND...
# GEN_COMMAND is `hypercube gen`, or hc_gen with its emulator in a cross build. The committed
# manifest's "note" (why the set was generated) is passed through unchanged.
set -euo pipefail
scenario=$1 committed=$2 scratch=$3
shift 3
rm -rf "$scratch"
mkdir -p "$scratch"
note=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1])).get("note", ""))' \
  "$committed/manifest.json")
"$@" --quiet "$scenario" -o "$scratch/set" --note "$note"
if diff -r "$committed" "$scratch/set"; then
  echo "regenerate: $(basename "$committed") is byte for byte identical"
else
  echo "regenerate: $(basename "$committed") differs from a fresh generation of $scenario" >&2
  exit 1
fi

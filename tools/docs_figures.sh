#!/usr/bin/env bash
# Regenerates the figures and example outputs that README.md and docs/*.md quote, from the
# commands that produce them, so the docs cannot drift from the code (README, "Docs that stay
# true"). A generated block is marked in the Markdown:
#   <!-- generated: NAME (COMMAND) -->      a table made by the recipe NAME (docs/figures.py); COMMAND says
#   ...                                     what measured it
#   <!-- end generated -->
#   <!-- generated: NAME -->                a console transcript: the fenced block's "$ " lines
#   ```                                     are run (bash, from a scratch copy of the tree where
#   $ command                               build/default is --build), and the lines after each
#   output                                  are replaced by its output (stdout and stderr)
#   ```
#   <!-- end generated -->
# The plots docs/accuracy.md shows (docs/accuracy/*.png) are tools/accuracy.sh's, byte for byte.
# Only deterministic figures are generated: bit-exact outputs, simulation figures, avr-size
# bytes, emulator cycle counts; never host timings.
#
#   tools/docs_figures.sh [--write] [--build DIR] [--accuracy DIR]
#     (default)       check: regenerate into a temporary copy, print a diff and exit 1 when a
#                     committed doc is out of date (CTest docs.generated_blocks_are_up_to_date)
#     --write         rewrite the blocks in place
#     --build DIR     the build folder (default build/default): tools/hypercube, firmware/*.elf
#     --accuracy DIR  the outputs of tools/accuracy.sh (default: run it into a temporary folder)
# Exit 0: up to date (or written); 1: a doc is out of date; 2: a command or a block failed.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
mode=check build=$here/build/default accuracy=
while [ $# -gt 0 ]; do
  case $1 in
    --write) mode=write ;;
    --build) build=$(cd "$2" && pwd); shift ;;
    --accuracy) accuracy=$2; shift ;;
    *) echo "usage: tools/docs_figures.sh [--write] [--build DIR] [--accuracy DIR]" >&2; exit 2 ;;
  esac
  shift
done
[ -x "$build/tools/hypercube" ] || {
  echo "docs_figures.sh: $build/tools/hypercube is not built (cmake --build --preset default)" >&2
  exit 2
}
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
if [ -z "$accuracy" ]; then
  accuracy=$scratch/accuracy
  "$here/tools/accuracy.sh" "$build/tools/hypercube" "$accuracy" >/dev/null 2>&1 || {
    echo "docs_figures.sh: tools/accuracy.sh failed (run it alone to see why)" >&2
    exit 2
  }
fi
accuracy=$(cd "$accuracy" && pwd)
export LC_ALL=C TZ=UTC
status=0
python3 "$here/docs/figures.py" "$mode" "$here" "$build" "$accuracy" "$scratch" || status=$?
exit $status

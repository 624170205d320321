#!/usr/bin/env bash
# docs_figures_check.sh BUILD: tools/docs_figures.sh on a tree of its own with one small doc:
# the check fails with a diff naming the stale line when a quoted output is out of date, --write
# fixes it, the check then passes, and a malformed block is an error (exit 2), not a pass.
set -u
repo=$(cd "$(dirname "$0")/../.." && pwd)
build=$1
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
mkdir -p "$t/tools" "$t/docs" "$t/acc"
cp "$repo/tools/docs_figures.sh" "$t/tools/"
cp "$repo/docs/figures.py" "$t/docs/"
ln -s "$repo/vectors" "$t/vectors"
fail() { echo "FAIL: $*"; exit 1; }
run() { "$t/tools/docs_figures.sh" --build "$build" --accuracy "$t/acc" "$@"; }

cat > "$t/README.md" <<'MD'
<!-- generated: exit-code -->
```
$ $H analyze vectors/sets/edge_adc_saturation 2>/dev/null; echo "exit $?"
exit 105
```
<!-- end generated -->
MD
out=$(run 2>&1); rc=$?
echo "$out"
[ $rc -eq 1 ] || fail "a stale output: check exited $rc, not 1"
grep -q '^-exit 105$' <<<"$out" && grep -q '^+exit 2$' <<<"$out" || fail "no diff of the stale line"
run --write >/dev/null 2>&1 || fail "--write failed"
grep -q '^exit 2$' "$t/README.md" || fail "--write did not rewrite the block"
run >/dev/null 2>&1 || fail "the check fails right after --write"

printf '<!-- generated: open -->\n```\n$ echo 1\n```\n' > "$t/README.md"
run >/dev/null 2>&1; rc=$?
[ $rc -eq 2 ] || fail "a block without its end marker: exit $rc, not 2"
printf '<!-- generated: nope -->\n```\n$ no_such_command_hc\n```\n<!-- end generated -->\n' > "$t/README.md"
run >/dev/null 2>&1; rc=$?
[ $rc -eq 2 ] || fail "a command that is not found: exit $rc, not 2"
echo "ok"

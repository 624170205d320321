#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine (as root), builds the project and runs the main job:
# the signal chain's demonstration on its embedded default setups, with a printed summary,
# CSV streams and plots under out/demo/, then the bit-exact verification of the committed
# golden vector suite (vectors/sets/) with a JUnit report, then the paper's two experiments
# (calibration, evaluation, analysis, error budget: tools/accuracy.sh, docs/accuracy.md) with
# their four standard deviations beside the paper's.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$(id -u)" -eq 0 ]; then
  tools/setup.sh
else
  echo "main.sh: not root, skipping package installation (run tools/setup.sh as root once)" >&2
fi
cmake --preset default >/dev/null
cmake --build --preset default -j "$(nproc)" --target hypercube
build/default/tools/hypercube demo --out out/demo "$@"
echo "Golden vector suite (vectors/sets/): re-running every bit-exact block from the stored stimulus"
build/default/tools/hypercube verify --quiet vectors/sets/* --junit out/verify.xml --json out/verify.json
echo "The paper's experiments (docs/accuracy.md): calibrate, evaluate, analyse, budget -> out/accuracy/"
exec tools/accuracy.sh build/default/tools/hypercube out/accuracy

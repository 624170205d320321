#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine (as root), builds the project and runs the main job:
# the signal chain's demonstration on its embedded default setups, with a printed summary,
# CSV streams and plots under out/demo/, then the bit-exact verification of the committed
# golden vector suite (vectors/sets/) with a JUnit report, then the paper's two experiments
# (calibration, evaluation, analysis, error budget: tools/accuracy.sh, docs/accuracy.md) with
# their four standard deviations beside the paper's, and last the HIL check of those two
# experiments: the firmware ELF in the virtual board, fed the experiments' ADC codes in real time
# (`hypercube hil --mode realtime`, docs/hil_check.md), its frames compared bit for bit, its
# 100 Hz timing measured and its positions' sigma beside the paper's; report in out/hil/.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$(id -u)" -eq 0 ]; then
  tools/setup.sh
else
  echo "main.sh: not root, skipping package installation (run tools/setup.sh as root once)" >&2
fi
cmake --preset default >/dev/null
cmake --build --preset default -j "$(nproc)" --target hypercube firmware
build/default/tools/hypercube demo --out out/demo "$@"
echo "Golden vector suite (vectors/sets/): re-running every bit-exact block from the stored stimulus"
build/default/tools/hypercube verify --quiet vectors/sets/* --junit out/verify.xml --json out/verify.json
echo "The paper's experiments (docs/accuracy.md): calibrate, evaluate, analyse, budget -> out/accuracy/"
tools/accuracy.sh build/default/tools/hypercube out/accuracy
echo "HIL check of the two experiments: the firmware on the virtual board, in real time -> out/hil/"
exec build/default/tools/hypercube hil --vboard build/default/firmware/hypercube_fw.elf \
  --mode realtime out/accuracy/paper_xy_table.set out/accuracy/paper_robot.set -o out/hil

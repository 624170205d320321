#!/usr/bin/env bash
# Installs every Debian 12 package HyperCube LPS needs. Idempotent; run as root.
#   sudo tools/setup.sh
set -euo pipefail

packages=(
  # host toolchain and build
  build-essential cmake ninja-build pkg-config git clang clang-format libclang-rt-14-dev
  # libraries
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  libeigen3-dev libfftw3-dev libserialport-dev
  # the float peer of the chain benchmark (bench/liquid_chain_bench.cpp)
  libliquid-dev
  libcli11-dev nlohmann-json3-dev libtomlplusplus-dev libssl-dev
  # AVR firmware and the virtual board
  gcc-avr avr-libc avrdude simavr libsimavr-dev libsimavrparts1 libelf-dev
  # the Mega's stk500v2 bootloader, so the virtual board can be flashed with avrdude
  arduino-core-avr
  # the monitor's web page (cpp-httplib) and its browser test (headless Chromium, chromedriver)
  libcpp-httplib-dev chromium chromium-driver
  # plots and the analog oracle
  gnuplot-nox ngspice
  # vector sets are checked to load with numpy alone
  python3 python3-numpy
  # the aarch64 cross build (cmake/toolchain-aarch64.cmake) and qemu-user to run it; the arm64
  # libraries come from Debian multiarch (the header-only ones are shared with the host)
  g++-aarch64-linux-gnu qemu-user libssl-dev:arm64 libtomlplusplus-dev:arm64
)

if [ "$(id -u)" -ne 0 ]; then
  echo "setup.sh: must run as root (it calls apt-get install); try: sudo $0" >&2
  exit 1
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup.sh: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "setup.sh: installing ${#missing[@]} package(s): ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
# The :arm64 packages need the architecture known to dpkg (before apt-get update reads its lists).
dpkg --print-foreign-architectures | grep -qx arm64 || dpkg --add-architecture arm64
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup.sh: done"

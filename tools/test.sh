#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine (as root), builds and runs every test that CI runs:
#   the g++ build's full CTest suite, the clang++ build's suite without the unit tests, and the
#   aarch64 cross build's vector suite under qemu-user, and the determinism check (the chain's
#   output digests from g++ -O3, g++ -O0, clang++ -O3, clang++ -O0 and aarch64 g++ -O3 agree).
# Long soak and benchmark runs are not part of it (see README, "Benchmarks").
set -euo pipefail
cd "$(dirname "$0")/.."

if [ "$(id -u)" -eq 0 ]; then
  tools/setup.sh
else
  echo "test.sh: not root, skipping package installation (run tools/setup.sh as root once)" >&2
fi

jobs=$(nproc)
# CI builds skip the benchmarks and debug info (compile time); the code is the same.
# Their own build folders (build/ci-<preset>), so the developer presets keep their settings.
# The clang++ build leaves out the GoogleTest unit tests (the g++ build runs them): it builds the
# libraries and tools with clang++'s warnings and runs the vector suite, the fuzzers and the
# accuracy, command-line, firmware and HIL checks.
for preset in default clang; do
  echo "== configure + build: $preset"
  unit=ON
  [ "$preset" = clang ] && unit=OFF
  cmake --preset "$preset" -B "build/ci-$preset" -DHC_BUILD_BENCH=OFF -DHC_BUILD_UNIT_TESTS=$unit \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O3 -DNDEBUG" >/dev/null
  cmake --build "build/ci-$preset" -j "$jobs"
done
# The -O0 builds only make hc_digest (the chain and its digests), not the whole project.
for preset in debug clang-debug; do
  echo "== configure + build (hc_digest only): $preset"
  cmake --preset "$preset" -B "build/ci-$preset" -DBUILD_TESTING=OFF -DCMAKE_CXX_FLAGS_DEBUG="-O0" >/dev/null
  cmake --build "build/ci-$preset" -j "$jobs" --target hc_digest
done

# The aarch64 cross build makes only the chain, hc_digest and hc_verify (HC_CHAIN_ONLY); CTest runs
# its vector suite under qemu-user (docs/vectors.md, "Portability").
echo "== configure + build (chain only): aarch64"
cmake --preset aarch64 -B build/ci-aarch64 >/dev/null
cmake --build build/ci-aarch64 -j "$jobs"

status=0
for preset in default clang aarch64; do
  echo "== ctest: $preset"
  ctest --test-dir "build/ci-$preset" -j "$jobs" --timeout 300 --output-on-failure \
    --output-junit "$PWD/build/ci-$preset/junit.xml" || status=1
done

echo "== determinism: chain digests across compilers and optimisation levels"
ref=""
# The cross build's program runs through its emulator (cmake/toolchain-aarch64.cmake).
emu=$(sed -n 's/^CMAKE_CROSSCOMPILING_EMULATOR:[A-Z]*=//p' build/ci-aarch64/CMakeCache.txt)
for preset in default debug clang clang-debug aarch64; do
  run=()
  [ "$preset" = aarch64 ] && run=("$emu")
  if ! d=$(timeout 120 "${run[@]}" "build/ci-$preset/tools/hc_digest"); then
    echo "determinism: build/ci-$preset/tools/hc_digest failed or ran over 120 s" >&2
    status=1
    continue
  fi
  echo "$d" | sed "s/^/  $preset: /"
  if [ -z "$ref" ]; then ref="$d"; elif [ "$d" != "$ref" ]; then
    echo "determinism: build/ci-$preset differs from build/ci-default" >&2
    status=1
  fi
done
if [ $status -eq 0 ]; then echo "determinism: 5 builds agree"; fi
exit $status

# CMake toolchain file for 64-bit Arm Linux: Debian's cross compiler (g++-aarch64-linux-gnu) and
# the arm64 libraries of Debian multiarch (libssl-dev:arm64, libtomlplusplus-dev:arm64, which bring
# the arm64 runtime libc6:arm64; the header-only libraries are shared with the host). Used by the
# `aarch64` preset, which builds the chain, the vector-set code and the firmware core only
# (HC_CHAIN_ONLY) and runs them under qemu-user (docs/vectors.md, "Portability").
# tools/setup.sh installs all of it.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

find_program(CMAKE_C_COMPILER aarch64-linux-gnu-gcc REQUIRED)
find_program(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++ REQUIRED)

# Multiarch: arm64 libraries and CMake packages live in /usr/lib/aarch64-linux-gnu.
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# pkg-config (used by FindOpenSSL for hints) must not hand out the host's x86-64 libraries.
set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig)

# CTest and tools/test.sh run the programs with qemu-user on the arm64 runtime of multiarch
# (libc6:arm64, pulled in by the libraries above: loader, libc and libstdc++ of one build). Not
# with `-L /usr/aarch64-linux-gnu`: that loader (libc6-arm64-cross) is another glibc build than
# the libc6:arm64 the multiarch libraries bring, and the mix hangs in the first pthread_create.
find_program(HC_QEMU_AARCH64 qemu-aarch64 REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR ${HC_QEMU_AARCH64} CACHE FILEPATH
    "Runs the aarch64 programs on this host (CTest, tools/test.sh)")

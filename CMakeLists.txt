cmake_minimum_required(VERSION 3.25)
project(hypercube_lps VERSION 0.1.0 LANGUAGES CXX)

# Host code is C++20; code shared with the AVR firmware also builds as gnu++11 (docs/architecture.md, "Layering").
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(HC_WERROR "Treat warnings in project code as errors" ON)
option(HC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HC_BUILD_BENCH "Build the Google Benchmark programs in bench/" ON)
option(HC_PCH "Precompiled headers for the command units and the unit tests (compile time)" ON)
# The chain, the vector-set code and the firmware core alone (hc_digest, hc_verify and the vector
# suite): the cross build for other architectures (preset aarch64, docs/vectors.md, "Portability"),
# which needs none of the HIL, firmware, test or plotting dependencies.
option(HC_CHAIN_ONLY "Build only the chain, hc_digest and hc_verify" OFF)
if(HC_CHAIN_ONLY)
  set(HC_BUILD_BENCH OFF)
endif()

# Warnings for project targets only (third-party headers come in as SYSTEM).
add_library(hc_warnings INTERFACE)
target_compile_options(hc_warnings INTERFACE -Wall -Wextra -Wpedantic -Wconversion -Wshadow
                                             $<$<BOOL:${HC_WERROR}>:-Werror>
                                             # g++ 12 at -O3 warns falsely inside libstdc++'s
                                             # std::string (GCC bug 105651)
                                             $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
if(HC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
# Bit-exact models must never see value-changing floating-point optimisations.
add_compile_options(-fno-fast-math -ffp-contract=off)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tomlplusplus 3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
if(NOT HC_CHAIN_ONLY)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
  pkg_check_modules(SERIALPORT REQUIRED IMPORTED_TARGET libserialport)
  find_package(GTest REQUIRED)
endif()
if(HC_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(dsp)
add_subdirectory(plot)
add_subdirectory(sim)
if(HC_CHAIN_ONLY)
  add_subdirectory(tools)
  include(CTest)
  if(BUILD_TESTING)
    add_subdirectory(tests)
  endif()
  return()
endif()
# HIL harness: transports (libserialport, termios ptys), the virtual board (libsimavr).
if(EXISTS ${PROJECT_SOURCE_DIR}/hil/CMakeLists.txt)
  add_subdirectory(hil)
endif()
# The AVR firmware, cross-built with avr-gcc through its own toolchain file (firmware/).
include(cmake/firmware.cmake OPTIONAL)
add_subdirectory(tools)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(HC_BUILD_BENCH)
  add_subdirectory(bench)
endif()

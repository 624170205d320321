# The committed vector suite (label vectors): every set under vectors/sets/ verified bit for bit
# by the hypercube program of this build (so CI runs it from the g++ and the clang++ build), or
# by hc_verify in the chain-only cross build, where CTest runs it under qemu-user (preset aarch64).
if(HC_CHAIN_ONLY)
  set(HC_VERIFY_COMMAND hc_verify)
else()
  set(HC_VERIFY_COMMAND hypercube verify)
endif()
file(GLOB HC_VECTOR_MANIFESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/vectors/sets/*/manifest.json)
foreach(manifest IN LISTS HC_VECTOR_MANIFESTS)
  get_filename_component(dir ${manifest} DIRECTORY)
  get_filename_component(name ${dir} NAME)
  add_test(NAME vectors.verify.${name} COMMAND ${HC_VERIFY_COMMAND} --quiet ${dir})
  set_tests_properties(vectors.verify.${name} PROPERTIES LABELS vectors TIMEOUT 300)
endforeach()
if(HC_CHAIN_ONLY)
  # Every set regenerated on this platform from its scenario, byte for byte the committed one (the
  # world model's libm included, docs/vectors.md, "Portability").
  foreach(manifest IN LISTS HC_VECTOR_MANIFESTS)
    get_filename_component(dir ${manifest} DIRECTORY)
    get_filename_component(name ${dir} NAME)
    if(EXISTS ${PROJECT_SOURCE_DIR}/vectors/scenarios/${name}.toml)
      add_test(NAME vectors.regenerate.${name}
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vectors/regenerate_check.sh
                       ${PROJECT_SOURCE_DIR}/vectors/scenarios/${name}.toml ${dir}
                       ${CMAKE_CURRENT_BINARY_DIR}/regen/${name}
                       ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:hc_gen>)
      set_tests_properties(vectors.regenerate.${name} PROPERTIES LABELS vectors TIMEOUT 300)
    endif()
  endforeach()
  return()  # everything below needs the full build
endif()

include(GoogleTest)

# Unit tests of the signal chain: one executable per block, tests/dsp/<block>_test.cpp, so that
# each block's tests build and run on their own (`cmake --build build/default --target pll_test`).
# The world model and vector sets likewise: tests/sim/<block>_test.cpp.
file(GLOB HC_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dsp/*_test.cpp ${CMAKE_CURRENT_SOURCE_DIR}/firmware/*_test.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/sim/*_test.cpp)
if(TARGET hc_hil)
  file(GLOB HC_HIL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hil/*_test.cpp)
  list(APPEND HC_UNIT_TESTS ${HC_HIL_TESTS})
endif()
# HC_BUILD_UNIT_TESTS=OFF leaves them out (tools/test.sh's clang++ build, which runs the vector suite,
# the fuzzers and the other groups below: compile time).
option(HC_BUILD_UNIT_TESTS "Build and register the GoogleTest unit tests" ON)
if(NOT HC_BUILD_UNIT_TESTS)
  set(HC_UNIT_TESTS "")
endif()
foreach(src IN LISTS HC_UNIT_TESTS)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE hc_dsp hc_sim GTest::gtest GTest::gtest_main hc_warnings)
  if(name STREQUAL "adc_test")
    target_link_libraries(${name} PRIVATE PkgConfig::FFTW3)  # its SINAD measurement
  endif()
  if(name STREQUAL "toml_reader_test")
    target_link_libraries(${name} PRIVATE tomlplusplus::tomlplusplus)  # sim-internal header
  endif()
  if(TARGET hc_hil)
    target_link_libraries(${name} PRIVATE hc_hil)
  endif()
  # The test code itself at -O1 (a quarter less compile time than -O3); the code under test is
  # in the libraries, built as the preset says.
  target_compile_options(${name} PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O1>)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  # GoogleTest and the standard headers every test includes, parsed once for all of them (a
  # quarter less compile time). With the precompiled header g++ 12 raises false -Warray-bounds /
  # -Wstringop-overflow reports inside libstdc++'s inlined std::string copies (GCC PR 105651), so
  # those two are off for the test code only.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${name} PRIVATE -Wno-array-bounds -Wno-stringop-overflow)
  endif()
  if(HC_PCH AND NOT HC_UNIT_PCH_OWNER)
    set(HC_UNIT_PCH_OWNER ${name})
    target_precompile_headers(${name} PRIVATE <gtest/gtest.h> <cstdint> <string> <vector>
                              <map> <memory> <functional> <algorithm> <sstream>)
  elseif(HC_PCH)
    target_precompile_headers(${name} REUSE_FROM ${HC_UNIT_PCH_OWNER})
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endforeach()

# The primitives shared with the firmware must build with avr-g++ 5.4 (gnu++11, no C++ library).
find_program(HC_AVR_GXX avr-g++)
if(HC_AVR_GXX)
  add_test(NAME AvrBuild.SharedPrimitivesCompileForAtmega2560
           COMMAND ${HC_AVR_GXX} -mmcu=atmega2560 -std=gnu++11 -Os -Wall -Wextra -Wconversion -Werror
                   -fno-exceptions -I${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_SOURCE_DIR}/avr/shared_core_check.cpp
                   ${PROJECT_SOURCE_DIR}/dsp/sine_table.cpp -o ${CMAKE_CURRENT_BINARY_DIR}/shared_core_check.elf)
  set_tests_properties(AvrBuild.SharedPrimitivesCompileForAtmega2560 PROPERTIES LABELS elf)
  # The firmware's numeric core (firmware/core) likewise; avr-size of the ELF is its footprint.
  add_test(NAME AvrBuild.FirmwareCoreCompilesForAtmega2560
           COMMAND ${HC_AVR_GXX} -mmcu=atmega2560 -std=gnu++11 -Os -Wall -Wextra -Wconversion -Werror
                   -fno-exceptions -I${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_SOURCE_DIR}/avr/firmware_core_check.cpp
                   -o ${CMAKE_CURRENT_BINARY_DIR}/firmware_core_check.elf)
  set_tests_properties(AvrBuild.FirmwareCoreCompilesForAtmega2560 PROPERTIES LABELS elf)
else()
  message(WARNING "avr-g++ not found: the AVR build check of the shared primitives is skipped (run tools/setup.sh)")
endif()

# One set regenerated from its scenario must come out byte for byte identical.
if(EXISTS ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table/manifest.json)
  add_test(NAME vectors.regenerate.xy_table
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vectors/regenerate_check.sh
                   ${PROJECT_SOURCE_DIR}/vectors/scenarios/xy_table.toml
                   ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table ${CMAKE_CURRENT_BINARY_DIR}/regen
                   $<TARGET_FILE:hypercube> gen)
  set_tests_properties(vectors.regenerate.xy_table PROPERTIES LABELS vectors TIMEOUT 300)
endif()

# Further test groups (firmware ELF builds, protocol checks on AVR, HIL runs) each in their own
# fragment, tests/cmake/<group>.cmake.
file(GLOB HC_TEST_FRAGMENTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/*.cmake)
foreach(fragment IN LISTS HC_TEST_FRAGMENTS)
  include(${fragment})
endforeach()

if(CMAKE_CXX_COMPILER_ID MATCHES "Clang" AND NOT HC_SANITIZE)
  add_subdirectory(fuzz)
endif()

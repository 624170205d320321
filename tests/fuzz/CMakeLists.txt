# libFuzzer targets for the parsers (clang++ only). CTest runs each for a short smoke run
# (label fuzz); for a real campaign run the binary by hand, e.g.
#   build/clang/tests/fuzz/scenario_fuzz -max_total_time=600 tests/fuzz/corpus/scenario
# What the three targets link, and no more (compile time: every file is built again with the
# sanitizers): the parsers and what a scenario's validation runs (the chain's construction, the
# world, the firmware setup and its calibration).
file(GLOB HC_FUZZ_LIB_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/dsp/*.cpp)
list(FILTER HC_FUZZ_LIB_SOURCES EXCLUDE REGEX "_ref\\.cpp$")
list(APPEND HC_FUZZ_LIB_SOURCES ${PROJECT_SOURCE_DIR}/dsp/estimator_ref.cpp)
foreach(f scenario toml_reader vector_set world optics frames firmware_setup calibration_file
          eq1_fit input_file chain_json)
  list(APPEND HC_FUZZ_LIB_SOURCES ${PROJECT_SOURCE_DIR}/sim/${f}.cpp)
endforeach()
set(HC_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
# The libraries' sources, instrumented once for both targets so that libFuzzer sees their coverage.
add_library(hc_fuzz_libs OBJECT ${HC_FUZZ_LIB_SOURCES})
target_include_directories(hc_fuzz_libs PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(hc_fuzz_libs PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                       -fno-sanitize-recover=undefined -g -O1)
target_link_libraries(hc_fuzz_libs PUBLIC Eigen3::Eigen PkgConfig::FFTW3
                      nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus OpenSSL::Crypto)
foreach(target scenario csv protocol)
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${target}_fuzz.cpp)
  if(NOT EXISTS ${src})
    continue()
  endif()
  add_executable(${target}_fuzz ${src})
  target_compile_options(${target}_fuzz PRIVATE ${HC_FUZZ_FLAGS})
  target_link_options(${target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${target}_fuzz PRIVATE hc_fuzz_libs)
  # Smoke mode: 10 s from the committed corpus; new inputs go to a scratch folder, not the tree.
  add_test(NAME fuzz.${target}
           COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
                   $<TARGET_FILE:${target}_fuzz> -max_total_time=10 -timeout=10 -rss_limit_mb=2048
                   ${CMAKE_CURRENT_BINARY_DIR}/corpus_${target}
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set_tests_properties(fuzz.${target} PROPERTIES LABELS fuzz TIMEOUT 120)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/corpus_${target})
endforeach()

include(GoogleTest)

# Unit tests of the signal chain: one executable per block, tests/dsp/<block>_test.cpp, so that
# each block's tests build and run on their own (`cmake --build build/default --target pll_test`).
file(GLOB HC_DSP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dsp/*_test.cpp)
foreach(src IN LISTS HC_DSP_TESTS)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE hc_dsp GTest::gtest GTest::gtest_main hc_warnings)
  gtest_discover_tests(${name} PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endforeach()

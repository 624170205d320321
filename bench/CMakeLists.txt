# Throughput of each block and of the full chain (docs/performance.md). Not run by CTest.
file(GLOB HC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
# The float peer of BM_Chain needs liquid-dsp (Debian libliquid-dev, tools/setup.sh); without it
# the other benchmarks build alone.
find_path(HC_LIQUID_INCLUDE liquid/liquid.h)
find_library(HC_LIQUID_LIB liquid)
if(NOT HC_LIQUID_INCLUDE OR NOT HC_LIQUID_LIB)
  list(FILTER HC_BENCH_SOURCES EXCLUDE REGEX "liquid_chain_bench\\.cpp$")
  message(STATUS "liquid-dsp not found: bench/liquid_chain_bench.cpp (BM_LiquidChain) not built")
endif()
if(HC_BENCH_SOURCES)
  add_executable(hc_bench ${HC_BENCH_SOURCES})
  target_link_libraries(hc_bench PRIVATE hc_dsp benchmark::benchmark benchmark::benchmark_main hc_warnings)
  if(HC_LIQUID_INCLUDE AND HC_LIQUID_LIB)
    target_include_directories(hc_bench SYSTEM PRIVATE ${HC_LIQUID_INCLUDE})
    target_link_libraries(hc_bench PRIVATE ${HC_LIQUID_LIB})
  endif()
endif()

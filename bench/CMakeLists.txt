# Throughput of each block and of the full chain (docs/performance.md). Not run by CTest.
file(GLOB HC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
if(HC_BENCH_SOURCES)
  add_executable(hc_bench ${HC_BENCH_SOURCES})
  target_link_libraries(hc_bench PRIVATE hc_dsp benchmark::benchmark benchmark::benchmark_main hc_warnings)
endif()

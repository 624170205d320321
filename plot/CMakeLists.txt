# Plots through gnuplot and atomic file writes (plot/plot.hpp): the output side of the commands
# and of the HIL report. The C++ library only, so the chain-only cross build links it too.
add_library(hc_plot STATIC ${CMAKE_CURRENT_SOURCE_DIR}/plot.cpp)
target_include_directories(hc_plot PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hc_plot PRIVATE hc_warnings)

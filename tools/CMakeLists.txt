file(GLOB HC_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(hypercube ${HC_TOOL_SOURCES})
target_compile_definitions(hypercube PRIVATE HC_VERSION="${PROJECT_VERSION}")
target_link_libraries(hypercube PRIVATE hc_dsp hc_sim CLI11::CLI11 nlohmann_json::nlohmann_json hc_warnings)

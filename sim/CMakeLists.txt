# The world: optics, LEDs, ambient, scenarios, trajectories (floating point; feeds dsp/).
file(GLOB HC_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(hc_sim STATIC ${HC_SIM_SOURCES})
target_include_directories(hc_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hc_sim PUBLIC hc_dsp Eigen3::Eigen nlohmann_json::nlohmann_json
                             PRIVATE tomlplusplus::tomlplusplus OpenSSL::Crypto hc_warnings)

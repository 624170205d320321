# The world: optics, LEDs, ambient, scenarios, trajectories (floating point; feeds dsp/).
file(GLOB HC_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(HC_CHAIN_ONLY)
  # hc_verify needs neither the robot loop nor analyze and budget (the cross build's compile time).
  list(FILTER HC_SIM_SOURCES EXCLUDE REGEX "/(analyze|budget|robot_[a-z]+)\\.cpp$")
endif()
add_library(hc_sim STATIC ${HC_SIM_SOURCES})
target_include_directories(hc_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hc_sim PUBLIC hc_dsp Eigen3::Eigen nlohmann_json::nlohmann_json
                             PRIVATE tomlplusplus::tomlplusplus OpenSSL::Crypto hc_warnings)

# The signal chain: one block per file (block.hpp/.cpp, reference twin block_ref.hpp/.cpp).
file(GLOB HC_DSP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(hc_dsp STATIC ${HC_DSP_SOURCES})
target_include_directories(hc_dsp PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hc_dsp PUBLIC Eigen3::Eigen PRIVATE hc_warnings)

if(NOT HC_CHAIN_ONLY)
  file(GLOB HC_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  add_executable(hypercube ${HC_TOOL_SOURCES})
  target_compile_definitions(hypercube PRIVATE HC_VERSION="${PROJECT_VERSION}")
  target_link_libraries(hypercube PRIVATE hc_dsp hc_sim CLI11::CLI11 nlohmann_json::nlohmann_json hc_warnings)
  if(TARGET hc_hil)
    target_link_libraries(hypercube PRIVATE hc_hil)
  endif()
endif()
# The chain's digests alone (tools/test.sh's determinism check across compilers and -O levels).
add_executable(hc_digest ${CMAKE_CURRENT_SOURCE_DIR}/digest.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/digest_main/digest_main.cpp)
target_include_directories(hc_digest PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(hc_digest PRIVATE hc_dsp hc_warnings)
# `hypercube verify` alone: the chain, the vector-set code and the firmware core, nothing of the
# HIL or plotting (the cross build's vector suite, preset aarch64).
add_executable(hc_verify ${CMAKE_CURRENT_SOURCE_DIR}/vectors_cmd.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/plot.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/verify_main/verify_main.cpp)
target_include_directories(hc_verify PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(hc_verify PRIVATE hc_dsp hc_sim CLI11::CLI11 nlohmann_json::nlohmann_json hc_warnings)

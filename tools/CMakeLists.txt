# `hypercube gen` and `hypercube verify`, also linked alone
# into hc_gen and hc_verify: the chain, the vector-set code and the firmware core, nothing of the
# HIL or plotting (the cross build's vector suite, preset aarch64).
set(HC_VECTORS_CMD_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/vectors_cmd.cpp
                           ${CMAKE_CURRENT_SOURCE_DIR}/numeric_options.cpp)
add_library(hc_vectors_cmd OBJECT ${HC_VECTORS_CMD_SOURCES})
target_include_directories(hc_vectors_cmd PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hc_vectors_cmd PUBLIC hc_dsp hc_sim hc_plot CLI11::CLI11 nlohmann_json::nlohmann_json
                                     PRIVATE hc_warnings)
foreach(name gen verify)
  add_executable(hc_${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}_main/${name}_main.cpp)
  target_link_libraries(hc_${name} PRIVATE hc_vectors_cmd hc_warnings)
  # Host builds have `hypercube`; their CTests never run these (`--target hc_gen` builds one).
  if(NOT HC_CHAIN_ONLY)
    set_target_properties(hc_${name} PROPERTIES EXCLUDE_FROM_ALL ON)
  endif()
endforeach()

if(NOT HC_CHAIN_ONLY)
  file(GLOB HC_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  list(REMOVE_ITEM HC_TOOL_SOURCES ${HC_VECTORS_CMD_SOURCES})  # compiled once, in hc_vectors_cmd
  add_executable(hypercube ${HC_TOOL_SOURCES})
  target_compile_definitions(hypercube PRIVATE HC_VERSION="${PROJECT_VERSION}")
  target_link_libraries(hypercube PRIVATE hc_vectors_cmd hc_dsp hc_sim CLI11::CLI11
                                          nlohmann_json::nlohmann_json hc_warnings)
  if(TARGET hc_hil)
    target_link_libraries(hypercube PRIVATE hc_hil hc_hil_report)
  endif()
  # The command units at -O1: their cost is CLI11's and json's templates, instantiated again in
  # every unit; what runs long (the chain, the world, the harness) is in the libraries, built as
  # the preset says. Without -ffast-math and with -ffp-contract=off the optimisation level does
  # not change a floating-point result.
  target_compile_options(hypercube PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O1>)
  # CLI11, nlohmann-json and the standard headers every command includes, parsed once for all of
  # them (HC_PCH=OFF compiles each unit on its own, e.g. to check that it includes what it uses).
  if(HC_PCH)
    target_precompile_headers(hypercube PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp> <string>
                              <vector> <map> <memory> <functional> <filesystem> <cstdio>)
  endif()
endif()
# The chain's digests alone (tools/test.sh's determinism check across compilers and -O levels).
add_executable(hc_digest ${CMAKE_CURRENT_SOURCE_DIR}/digest.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/digest_main/digest_main.cpp)
target_include_directories(hc_digest PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(hc_digest PRIVATE hc_dsp hc_warnings)

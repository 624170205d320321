# The figures and example outputs that README.md and docs/*.md quote are what the commands print
# (label docs): tools/docs_figures.sh regenerates every marked block into a temporary copy and
# fails with a diff when a committed doc is out of date. It reuses the accuracy runs
# (tools/accuracy.sh, tests/cmake/accuracy.cmake) and the firmware ELF; the rest takes a few
# seconds. Only the g++ build runs it (one build is the docs' reference), never a cross build
# (its programs run under an emulator, and the docs quote the host's build).
if(CMAKE_CROSSCOMPILING)
  return()
endif()
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND DEFINED HC_FIRMWARE_ELF)
  add_test(NAME docs.generated_blocks_are_up_to_date
           COMMAND ${PROJECT_SOURCE_DIR}/tools/docs_figures.sh --build ${PROJECT_BINARY_DIR}
                   --accuracy ${CMAKE_CURRENT_BINARY_DIR}/accuracy)
  set_tests_properties(docs.generated_blocks_are_up_to_date PROPERTIES LABELS docs TIMEOUT 300
                       FIXTURES_REQUIRED "accuracy_runs;firmware_elf")
endif()

# The XY-path plot names the paper's figure of each experiment: Fig. 6B for the XY table (§4),
# Fig. 13D for the robot (§5.2.6).
add_test(NAME docs.XyPathPlotNamesFig6BForTheXyTableAndFig13DForTheRobot
         COMMAND sh -c "$<TARGET_FILE:hypercube> analyze ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table -o ${CMAKE_CURRENT_BINARY_DIR}/docs_xy_an >/dev/null 2>&1 && cat ${CMAKE_CURRENT_BINARY_DIR}/docs_xy_an/carrier0/xy_path.png.gp")
set_tests_properties(docs.XyPathPlotNamesFig6BForTheXyTableAndFig13DForTheRobot PROPERTIES
                     LABELS docs PASS_REGULAR_EXPRESSION "XY table: Fig\\. 6B; robot: Fig\\. 13D")

# The check itself: a stale quoted output fails with a diff, --write fixes it, a malformed block
# or a command that is not found is an error, never a pass (tests/docs/docs_figures_check.sh).
add_test(NAME docs.CheckFailsWithADiffOnAStaleOutputAndWriteFixesIt
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docs/docs_figures_check.sh ${PROJECT_BINARY_DIR})
set_tests_properties(docs.CheckFailsWithADiffOnAStaleOutputAndWriteFixesIt PROPERTIES
                     LABELS docs TIMEOUT 60)

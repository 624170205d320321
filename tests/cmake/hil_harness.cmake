# `hypercube hil` against the virtual board running the real firmware ELF (label hil; the
# CI runs): every committed vector set in lockstep, one set for 5 s in real time (the 100 Hz
# timing), analog mode, the flashing path through avrdude and the virtual bootloader, a run with
# 1 % of the link's bytes corrupted, and the errors a user meets (label cli).
if(NOT TARGET hc_hil OR NOT HC_FIRMWARE_ELF)
  return()
endif()
set(HC_HIL_OUT ${CMAKE_CURRENT_BINARY_DIR}/hil_runs)
set(HC_EXPECT_HIL ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.sh)

file(GLOB HC_HIL_SETS LIST_DIRECTORIES true ${PROJECT_SOURCE_DIR}/vectors/sets/*)
foreach(set_dir IN LISTS HC_HIL_SETS)
  if(NOT IS_DIRECTORY ${set_dir})
    continue()
  endif()
  get_filename_component(name ${set_dir} NAME)
  add_test(NAME hil.lockstep.${name}
           COMMAND hypercube hil --vboard ${HC_FIRMWARE_ELF} ${set_dir} -q --no-report
                   -o ${HC_HIL_OUT}/lockstep_${name})
  set_tests_properties(hil.lockstep.${name} PROPERTIES LABELS hil TIMEOUT 180
    PASS_REGULAR_EXPRESSION "verdict pass \\(exit 0\\)")
endforeach()

add_test(NAME hil.realtime.xy_table_5s_at_100Hz
         COMMAND hypercube hil --vboard ${HC_FIRMWARE_ELF} ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table
                 --mode realtime --seconds 5 -q -o ${HC_HIL_OUT}/realtime_xy_table)
set_tests_properties(hil.realtime.xy_table_5s_at_100Hz PROPERTIES LABELS hil TIMEOUT 120
  PASS_REGULAR_EXPRESSION "500/500 .*verdict pass \\(exit 0\\)")

add_test(NAME hil.analog.lighting_half_light
         COMMAND hypercube hil --vboard ${HC_FIRMWARE_ELF}
                 ${PROJECT_SOURCE_DIR}/vectors/sets/lighting_half_light --mode analog -q --no-report
                 -o ${HC_HIL_OUT}/analog_lighting_half_light)
set_tests_properties(hil.analog.lighting_half_light PROPERTIES LABELS hil TIMEOUT 120
  PASS_REGULAR_EXPRESSION "verdict pass \\(exit 0\\)")

# 1 % of the bytes in both directions get one bit flipped: most frames are lost, every loss is
# accounted for by the board's and the host's counters (else the verdict is link), and no frame
# passes as a mismatch. A new seed every run (--fault-seed 0, printed: "seed N"), so that CI
# tries many; the configuration fails at 1 % with probability 2e-15 (docs/protocol.md §11).
add_test(NAME hil.faults.one_percent_of_bytes_corrupted_all_accounted
         COMMAND hypercube hil --vboard ${HC_FIRMWARE_ELF} ${PROJECT_SOURCE_DIR}/vectors/sets/lighting_dark
                 --inject-faults 0.01 --fault-seed 0 --frames 100 -q --no-report -o ${HC_HIL_OUT}/faults)
set_tests_properties(hil.faults.one_percent_of_bytes_corrupted_all_accounted PROPERTIES LABELS hil
  TIMEOUT 180 PASS_REGULAR_EXPRESSION "lighting_dark +lockstep +pass .* [1-9][0-9]* \\([1-9][0-9]*\\).*verdict pass \\(exit 0\\)")

find_program(HC_AVRDUDE_HARNESS avrdude)
if(HC_AVRDUDE_HARNESS AND HC_FIRMWARE_HEX)
  add_test(NAME hil.flash.avrdude_through_the_virtual_bootloader_then_hil
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hil/flash_then_hil.sh $<TARGET_FILE:hypercube>
                   ${HC_FIRMWARE_HEX} ${HC_AVRDUDE_HARNESS} ${PROJECT_SOURCE_DIR}/vectors/sets/robot
                   ${HC_HIL_OUT}/flash)
  set_tests_properties(hil.flash.avrdude_through_the_virtual_bootloader_then_hil PROPERTIES
    LABELS hil TIMEOUT 240 PASS_REGULAR_EXPRESSION "flashed and verified.*verdict pass \\(exit 0\\)")
endif()

# Errors (label cli): each names the problem, exits non-zero, leaves no report posing as one.
add_test(NAME cli.hil.missing_elf_is_a_clear_error
         COMMAND ${HC_EXPECT_HIL} 2 --no-path ${HC_HIL_OUT}/err_elf -- $<TARGET_FILE:hypercube> hil
                 --vboard /nonexistent/fw.elf ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table
                 -o ${HC_HIL_OUT}/err_elf)
add_test(NAME cli.hil.a_folder_that_is_not_a_set_is_refused_before_the_board
         COMMAND ${HC_EXPECT_HIL} 2 --no-path ${HC_HIL_OUT}/err_set -- $<TARGET_FILE:hypercube> hil
                 --vboard ${HC_FIRMWARE_ELF} ${PROJECT_SOURCE_DIR}/vectors/scenarios
                 -o ${HC_HIL_OUT}/err_set)
add_test(NAME cli.hil.missing_port_is_a_clear_error
         COMMAND ${HC_EXPECT_HIL} 2 --no-path ${HC_HIL_OUT}/err_port -- $<TARGET_FILE:hypercube> hil
                 --port /dev/ttyACM97 ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table
                 -o ${HC_HIL_OUT}/err_port)
add_test(NAME cli.hil.needs_exactly_one_board
         COMMAND ${HC_EXPECT_HIL} 2 -- $<TARGET_FILE:hypercube> hil ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table)
add_test(NAME cli.hil.analog_needs_the_virtual_board
         COMMAND ${HC_EXPECT_HIL} 2 -- $<TARGET_FILE:hypercube> hil --port /dev/ttyS0 --mode analog
                 ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table)
# A fault rate the run's configuration cannot survive (docs/protocol.md §11) is refused up front.
add_test(NAME cli.hil.a_fault_rate_the_configuration_cannot_survive_is_refused
         COMMAND ${HC_EXPECT_HIL} 2 --no-path ${HC_HIL_OUT}/err_faults -- $<TARGET_FILE:hypercube> hil
                 --vboard ${HC_FIRMWARE_ELF} ${PROJECT_SOURCE_DIR}/vectors/sets/lighting_dark
                 --inject-faults 0.05 -o ${HC_HIL_OUT}/err_faults)
set_tests_properties(cli.hil.a_fault_rate_the_configuration_cannot_survive_is_refused PROPERTIES
  LABELS cli PASS_REGULAR_EXPRESSION "exit 2 .*--inject-faults 0.05: above 0.0213, the highest per-byte fault rate"
  FAIL_REGULAR_EXPRESSION "was written")
set_tests_properties(cli.hil.missing_elf_is_a_clear_error
  cli.hil.a_folder_that_is_not_a_set_is_refused_before_the_board cli.hil.missing_port_is_a_clear_error
  cli.hil.needs_exactly_one_board cli.hil.analog_needs_the_virtual_board PROPERTIES LABELS cli)
if(HC_UART_ECHO_ELF)
  # A board that does not speak the protocol (the virtual board's echo program): the handshake
  # gives up with the documented message and exit 5 (link).
  add_test(NAME cli.hil.a_board_that_does_not_answer_is_a_link_failure
           COMMAND ${HC_EXPECT_HIL} 5 -- $<TARGET_FILE:hypercube> hil --vboard ${HC_UART_ECHO_ELF}
                   ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table --handshake-timeout 2
                   -o ${HC_HIL_OUT}/err_silent)
  set_tests_properties(cli.hil.a_board_that_does_not_answer_is_a_link_failure PROPERTIES LABELS cli)
endif()

# The harness in real time on the project firmware over a lossy link (label hil, a few seconds):
# tests/hil/harness_hil_check.cpp. Each run also has its own deadline inside.
if(HC_BUILD_UNIT_TESTS)
  add_executable(harness_hil_check ${CMAKE_CURRENT_SOURCE_DIR}/hil/harness_hil_check.cpp)
  target_link_libraries(harness_hil_check PRIVATE hc_hil GTest::gtest GTest::gtest_main hc_warnings)
  target_include_directories(harness_hil_check PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(harness_hil_check PRIVATE HC_FIRMWARE_ELF="${HC_FIRMWARE_ELF}"
                                                       HC_VECTOR_SETS="${PROJECT_SOURCE_DIR}/vectors/sets")
  if(TARGET firmware)
    add_dependencies(harness_hil_check firmware)
  endif()
  gtest_discover_tests(harness_hil_check TEST_PREFIX hil. PROPERTIES LABELS hil TIMEOUT 60
                       DISCOVERY_TIMEOUT 60)
endif()

# SIGKILL in the middle of a real-time run: the summary.json left behind has no verdict and no
# exit code, and the running set reads "incomplete", never "pass" (tests/hil/kill_mid_run.sh).
add_test(NAME hil.killed_mid_run_the_summary_never_reads_as_a_pass
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hil/kill_mid_run.sh $<TARGET_FILE:hypercube>
                 ${HC_FIRMWARE_ELF} ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table ${HC_HIL_OUT}/killed)
set_tests_properties(hil.killed_mid_run_the_summary_never_reads_as_a_pass PROPERTIES LABELS hil
  TIMEOUT 60)

# The board's stored configuration and the live monitor (docs/board.md, docs/monitor.md).

# push/pull, the EEPROM kept across virtual-board restarts, a reset in the middle of a save
# (label hil, a few seconds): tests/hil/board_config_hil_check.cpp.
if(HC_BUILD_UNIT_TESTS AND TARGET hc_hil AND HC_FIRMWARE_ELF)
  add_executable(board_config_hil_check ${CMAKE_CURRENT_SOURCE_DIR}/hil/board_config_hil_check.cpp)
  target_link_libraries(board_config_hil_check PRIVATE hc_hil GTest::gtest GTest::gtest_main
                                                       hc_warnings)
  target_include_directories(board_config_hil_check PRIVATE ${PROJECT_SOURCE_DIR})
  set(HC_BOARD_LIVE_DIR ${CMAKE_CURRENT_BINARY_DIR}/board_runs/live)
  target_compile_definitions(board_config_hil_check PRIVATE HC_FIRMWARE_ELF="${HC_FIRMWARE_ELF}"
                                                            HC_BOARD_LIVE_DIR="${HC_BOARD_LIVE_DIR}")
  # The calibration and the set that gen predicts with it (tests/hil/board_live_set.sh).
  add_test(NAME hil.board.live_set_fixture
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hil/board_live_set.sh $<TARGET_FILE:hypercube>
                   ${PROJECT_SOURCE_DIR} ${HC_BOARD_LIVE_DIR})
  set_tests_properties(hil.board.live_set_fixture PROPERTIES LABELS hil TIMEOUT 60
                       FIXTURES_SETUP hc_board_live PASS_REGULAR_EXPRESSION "PASS board live set")
  if(TARGET firmware)
    add_dependencies(board_config_hil_check firmware)
  endif()
  gtest_discover_tests(board_config_hil_check TEST_PREFIX hil. PROPERTIES LABELS hil TIMEOUT 60
                       FIXTURES_REQUIRED hc_board_live DISCOVERY_TIMEOUT 60)
endif()

# The monitor's page in headless Chromium through chromedriver, against the virtual board driven
# by a set (label hil, ~7 s): frames arrive, >= 10 updates a second, the position moves, the
# frame rate reads 100.0 Hz, a recording started and stopped from the page; the screenshot stays
# in board_runs/monitor/monitor.png (tests/hil/monitor_browser_check.py).
find_program(HC_CHROMIUM chromium)
find_program(HC_CHROMEDRIVER chromedriver)
find_program(HC_PYTHON3 python3)
if(HC_BUILD_UNIT_TESTS AND TARGET hc_hil AND HC_FIRMWARE_ELF AND HC_CHROMIUM AND HC_CHROMEDRIVER
   AND HC_PYTHON3)
  add_test(NAME hil.monitor.page_in_chromium_shows_frames_at_100hz_moving_and_records
           COMMAND ${HC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/hil/monitor_browser_check.py
                   $<TARGET_FILE:hypercube> ${HC_FIRMWARE_ELF}
                   ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table
                   ${CMAKE_CURRENT_BINARY_DIR}/board_runs/monitor)
  set_tests_properties(hil.monitor.page_in_chromium_shows_frames_at_100hz_moving_and_records
                       PROPERTIES LABELS hil TIMEOUT 120 PASS_REGULAR_EXPRESSION "PASS monitor")
elseif(HC_BUILD_UNIT_TESTS AND TARGET hc_hil)
  message(STATUS "monitor browser test: needs chromium and chromium-driver (tools/setup.sh)")
endif()

# Bad input and a missing board: the exit codes docs/board.md and docs/monitor.md give, each with
# a message, nothing written (label cli, under a second each).
if(TARGET hc_hil AND HC_FIRMWARE_ELF)
  set(HC_BOARD_CLI ${CMAKE_CURRENT_BINARY_DIR}/board_runs/cli)
  set(HC_EXPECT_EXIT ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.sh)
  add_test(NAME cli.board.pull_from_a_board_on_its_defaults_is_exit_4_nothing_written
           COMMAND ${HC_EXPECT_EXIT} 4 --no-path ${HC_BOARD_CLI}/pulled.json --
                   $<TARGET_FILE:hypercube> board pull --vboard ${HC_FIRMWARE_ELF}
                   -o ${HC_BOARD_CLI}/pulled.json)
  add_test(NAME cli.board.push_of_a_missing_calibration_file_is_exit_2
           COMMAND ${HC_EXPECT_EXIT} 2 -- $<TARGET_FILE:hypercube> board push
                   ${HC_BOARD_CLI}/no_such_cal.json --vboard ${HC_FIRMWARE_ELF})
  add_test(NAME cli.board.status_of_a_missing_port_is_exit_5_naming_it
           COMMAND ${HC_EXPECT_EXIT} 5 -- $<TARGET_FILE:hypercube> board status
                   --port /dev/ttyHC_NO_SUCH_PORT)
  add_test(NAME cli.board.eeprom_file_without_the_virtual_board_is_refused
           COMMAND ${HC_EXPECT_EXIT} 2 -- $<TARGET_FILE:hypercube> board status
                   --port /dev/ttyHC_NO_SUCH_PORT --eeprom ${HC_BOARD_CLI}/ee.bin)
  add_test(NAME cli.monitor.drive_without_the_virtual_board_is_refused
           COMMAND ${HC_EXPECT_EXIT} 2 -- $<TARGET_FILE:hypercube> monitor
                   --port /dev/ttyHC_NO_SUCH_PORT --drive ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table)
  set_tests_properties(cli.board.pull_from_a_board_on_its_defaults_is_exit_4_nothing_written
                       cli.board.push_of_a_missing_calibration_file_is_exit_2
                       cli.board.status_of_a_missing_port_is_exit_5_naming_it
                       cli.board.eeprom_file_without_the_virtual_board_is_refused
                       cli.monitor.drive_without_the_virtual_board_is_refused
                       PROPERTIES LABELS cli TIMEOUT 60)
endif()

# The terminal status mode: one line a second off a terminal, the board clock's 100.0 Hz and its
# period within 0.1 % of 10 ms (the harness's timing criterion: the board's timestamps jitter by
# a few microseconds with the host's timing, so the last digit of a short window's mean moves).
if(TARGET hc_hil AND HC_FIRMWARE_ELF)
  add_test(NAME hil.monitor.terminal_status_line_reads_100hz
           COMMAND hypercube monitor --vboard ${HC_FIRMWARE_ELF} --no-web --seconds 1.5)
  set_tests_properties(hil.monitor.terminal_status_line_reads_100hz PROPERTIES LABELS hil
                       TIMEOUT 60 PASS_REGULAR_EXPRESSION
                       "frame [0-9]+  100\\.0 Hz  period (9\\.99[0-9]|10\\.00[0-9]) ms")
endif()

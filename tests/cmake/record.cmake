# Flashing and recording on the lab's board (docs/firmware.md Flash, docs/recording.md).

# A flash with no board attached fails within seconds, naming the port and what to check.
if(HC_FIRMWARE_HEX)
  find_program(HC_AVRDUDE_FLASH avrdude)
  if(NOT HC_AVRDUDE_FLASH)
    set(HC_AVRDUDE_FLASH avrdude)  # the port check comes first: avrdude is not reached
  endif()
  add_test(NAME cli.flash.missing_port_fails_fast_naming_it
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/flash_fails_fast.sh
                   ${PROJECT_SOURCE_DIR}/tools/flash.sh ${HC_AVRDUDE_FLASH} ${HC_FIRMWARE_HEX})
  set_tests_properties(cli.flash.missing_port_fails_fast_naming_it PROPERTIES LABELS cli TIMEOUT 60)
endif()

# `hypercube record` on the virtual board (tests/hil/record_check.sh, checked by
# tests/hil/check_recording.py): 2 s clean; killed mid-run; the board freezing; its port going.
if(TARGET hc_hil AND HC_FIRMWARE_ELF)
  set(HC_RECORD_OUT ${CMAKE_CURRENT_BINARY_DIR}/record_runs)
  foreach(case seconds kill silent unplugged)
    if(case STREQUAL "seconds")
      set(name hil.record.two_seconds_every_frame_in_order_at_100hz_ends_clean)
    elseif(case STREQUAL "kill")
      set(name hil.record.kill_9_mid_run_leaves_complete_lines_no_clean_end)
    elseif(case STREQUAL "silent")
      set(name hil.record.board_that_stops_sending_ends_it_exit_5_board_silent)
    else()
      set(name hil.record.port_that_goes_away_ends_it_exit_5_link_lost)
    endif()
    add_test(NAME ${name}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hil/record_check.sh ${case}
                     $<TARGET_FILE:hypercube> ${HC_FIRMWARE_ELF} ${HC_RECORD_OUT}/${case})
    set_tests_properties(${name} PROPERTIES LABELS hil TIMEOUT 90 PASS_REGULAR_EXPRESSION "PASS ${case}")
  endforeach()
  set_tests_properties(hil.record.two_seconds_every_frame_in_order_at_100hz_ends_clean
                       PROPERTIES FIXTURES_SETUP hc_recording)
  set_tests_properties(hil.record.kill_9_mid_run_leaves_complete_lines_no_clean_end
                       PROPERTIES FIXTURES_SETUP hc_recording_killed)

  # docs/recording.md: numpy reads a recording as it is (a clean one and a killed one).
  find_program(HC_PYTHON3_NUMPY python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(HC_PYTHON3_NUMPY)
    execute_process(COMMAND ${HC_PYTHON3_NUMPY} -c "import numpy" RESULT_VARIABLE hc_numpy_rc
                    OUTPUT_QUIET ERROR_QUIET)
  endif()
  if(HC_PYTHON3_NUMPY AND hc_numpy_rc EQUAL 0)
    add_test(NAME docs.recording.numpy_reads_a_recording_as_it_is
             COMMAND ${HC_PYTHON3_NUMPY} ${CMAKE_CURRENT_SOURCE_DIR}/docs/recording_numpy.py
                     ${HC_RECORD_OUT}/seconds/run.csv)
    set_tests_properties(docs.recording.numpy_reads_a_recording_as_it_is PROPERTIES LABELS docs
                         FIXTURES_REQUIRED hc_recording)
    add_test(NAME docs.recording.numpy_reads_a_killed_recording_as_it_is
             COMMAND ${HC_PYTHON3_NUMPY} ${CMAKE_CURRENT_SOURCE_DIR}/docs/recording_numpy.py
                     ${HC_RECORD_OUT}/kill/run.csv)
    set_tests_properties(docs.recording.numpy_reads_a_killed_recording_as_it_is PROPERTIES
                         LABELS docs FIXTURES_REQUIRED hc_recording_killed)
  endif()
endif()

# The lab loop with a known answer (docs/mocap.md): record a run driven by the XY-table set, align
# and calibrate it against a mocap export simulated from the set's truth, analyse it.
if(TARGET hc_hil AND HC_FIRMWARE_ELF)
  add_test(NAME hil.record.driven_run_equals_the_host_core_and_aligns_with_its_mocap_within_a_frame
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hil/record_drive_check.sh $<TARGET_FILE:hypercube>
                   ${HC_FIRMWARE_ELF} ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table
                   ${CMAKE_CURRENT_BINARY_DIR}/record_runs/drive)
  set_tests_properties(hil.record.driven_run_equals_the_host_core_and_aligns_with_its_mocap_within_a_frame
                       PROPERTIES LABELS hil TIMEOUT 120 PASS_REGULAR_EXPRESSION "PASS drive")
  add_test(NAME hil.record.driven_run_killed_with_sigkill_is_read_back_and_aligned
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hil/record_drive_check.sh $<TARGET_FILE:hypercube>
                   ${HC_FIRMWARE_ELF} ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table
                   ${CMAKE_CURRENT_BINARY_DIR}/record_runs/drive_kill kill)
  set_tests_properties(hil.record.driven_run_killed_with_sigkill_is_read_back_and_aligned
                       PROPERTIES LABELS hil TIMEOUT 120 PASS_REGULAR_EXPRESSION "PASS drive kill")
endif()

# `hypercube analyze` reads a frame log of `hypercube hil` against its set: the same summary as
# `analyze` on the set (tests/cli/analyze_frame_log.sh).
if(TARGET hc_hil AND HC_FIRMWARE_ELF)
  add_test(NAME cli.analyze.hil_frame_log_with_its_set_gives_the_sets_summary
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/analyze_frame_log.sh $<TARGET_FILE:hypercube>
                   ${HC_FIRMWARE_ELF} ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table
                   ${CMAKE_CURRENT_BINARY_DIR}/record_runs/analyze_frame_log)
  set_tests_properties(cli.analyze.hil_frame_log_with_its_set_gives_the_sets_summary PROPERTIES
                       LABELS cli TIMEOUT 120 PASS_REGULAR_EXPRESSION "PASS: ")
endif()

# Exit codes and messages of the commands on bad input (each writes nothing): 2 bad input,
# 1 a fit that cannot be made. tests/cli/expect_exit.sh checks the code, the message and that no
# output appeared.
set(HC_EXPECT ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.sh)
set(HC_CLI_OUT ${CMAKE_CURRENT_BINARY_DIR}/cli_out)
function(hc_cli_test name code)
  add_test(NAME cli.${name} COMMAND ${HC_EXPECT} ${code} --no-path ${HC_CLI_OUT}/${name} --
           ${ARGN})
  set_tests_properties(cli.${name} PROPERTIES LABELS unit TIMEOUT 60)
endfunction()
hc_cli_test(bad_option_value_is_bad_input 2 $<TARGET_FILE:hypercube> analyze
            ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table --format jpg -o ${HC_CLI_OUT}/bad_option_value_is_bad_input)
hc_cli_test(analyze_nan_in_recorded_run 2 $<TARGET_FILE:hypercube> analyze
            ${CMAKE_CURRENT_SOURCE_DIR}/cli/nan_run.csv -o ${HC_CLI_OUT}/analyze_nan_in_recorded_run)
hc_cli_test(calibrate_missing_column 2 $<TARGET_FILE:hypercube> calibrate
            ${CMAKE_CURRENT_SOURCE_DIR}/cli/missing_column.csv --z-m 1.5 -o ${HC_CLI_OUT}/calibrate_missing_column)
hc_cli_test(calibrate_static_set_cannot_be_fitted 1 $<TARGET_FILE:hypercube> calibrate
            ${PROJECT_SOURCE_DIR}/vectors/sets/lighting_dark -o ${HC_CLI_OUT}/calibrate_static_set_cannot_be_fitted)
hc_cli_test(calibrate_missing_input 2 $<TARGET_FILE:hypercube> calibrate /nonexistent/run.csv
            -o ${HC_CLI_OUT}/calibrate_missing_input)
hc_cli_test(budget_absent_carrier 2 $<TARGET_FILE:hypercube> budget
            ${PROJECT_SOURCE_DIR}/vectors/scenarios/xy_table.toml --carrier 1 --quiet
            --json ${HC_CLI_OUT}/budget_absent_carrier)
hc_cli_test(gen_calibration_file_missing 2 $<TARGET_FILE:hypercube> gen
            ${PROJECT_SOURCE_DIR}/vectors/scenarios/xy_table.toml
            --set firmware.calibration=\"/nonexistent/cal.json\" -o ${HC_CLI_OUT}/gen_calibration_file_missing)

# Numeric options refused before anything runs (tools/numeric_options.hpp): NaN, a negative or an
# overflowing count would otherwise run as "no faults", "never fails" or "no limit". The message
# must name the option; nothing may be written.
function(hc_cli_refused name pattern)
  add_test(NAME cli.${name} COMMAND ${HC_EXPECT} 2 --no-path ${HC_CLI_OUT}/${name} -- ${ARGN})
  set_tests_properties(cli.${name} PROPERTIES LABELS unit TIMEOUT 60
    PASS_REGULAR_EXPRESSION "^exit 2 \\(want 2\\): .*${pattern}"
    FAIL_REGULAR_EXPRESSION "was written|no message on stderr")
endfunction()
set(HC_CLI_SET ${PROJECT_SOURCE_DIR}/vectors/sets/lighting_dark)
hc_cli_refused(analyze_budget_nan_is_refused "--budget-mm: 'nan' is not a finite number"
               $<TARGET_FILE:hypercube> analyze ${HC_CLI_SET} --budget-mm nan
               -o ${HC_CLI_OUT}/analyze_budget_nan_is_refused)
hc_cli_refused(analyze_bins_negative_is_refused "--bins: '-1' is not a whole number"
               $<TARGET_FILE:hypercube> analyze ${HC_CLI_SET} --bins -1
               -o ${HC_CLI_OUT}/analyze_bins_negative_is_refused)
hc_cli_refused(calibrate_holdout_nan_is_refused "--holdout: 'nan' is not a finite number"
               $<TARGET_FILE:hypercube> calibrate ${PROJECT_SOURCE_DIR}/vectors/sets/xy_table
               --holdout nan -o ${HC_CLI_OUT}/calibrate_holdout_nan_is_refused)
hc_cli_refused(gen_jobs_zero_is_refused "--jobs: '0' is not a whole number in \\[1, 64\\]"
               $<TARGET_FILE:hypercube> gen ${PROJECT_SOURCE_DIR}/vectors/scenarios/lighting_dark.toml
               -j 0 --duration 0.05 -o ${HC_CLI_OUT}/gen_jobs_zero_is_refused)
if(HC_FIRMWARE_ELF)
  hc_cli_refused(hil_inject_faults_nan_is_refused "--inject-faults: 'nan' is not a finite number"
                 $<TARGET_FILE:hypercube> hil --vboard ${HC_FIRMWARE_ELF} ${HC_CLI_SET}
                 --inject-faults nan --frames 20 -q -o ${HC_CLI_OUT}/hil_inject_faults_nan_is_refused)
  hc_cli_refused(hil_frames_negative_is_refused "--frames: '-1' is not a whole number"
                 $<TARGET_FILE:hypercube> hil --vboard ${HC_FIRMWARE_ELF} ${HC_CLI_SET}
                 --frames -1 -q -o ${HC_CLI_OUT}/hil_frames_negative_is_refused)
  hc_cli_refused(hil_frames_overflow_is_refused "--frames: '99999999999999999999' is not a whole"
                 $<TARGET_FILE:hypercube> hil --vboard ${HC_FIRMWARE_ELF} ${HC_CLI_SET}
                 --frames 99999999999999999999 -q -o ${HC_CLI_OUT}/hil_frames_overflow_is_refused)
endif()

# Outputs that would collide: two scenarios of one name in one gen (refused before anything is
# written), a gen interrupted by SIGTERM (its temporary folder removed), two sets of one name in
# one hil run (each its own frame log).
hc_cli_refused(gen_two_scenarios_of_one_name_are_refused "both write .*scenario.name \"same\""
               $<TARGET_FILE:hypercube> gen ${PROJECT_SOURCE_DIR}/vectors/scenarios/lighting_dark.toml
               ${PROJECT_SOURCE_DIR}/vectors/scenarios/lighting_daylight.toml --set scenario.name=same
               -j 2 --duration 0.05 --quiet -o ${HC_CLI_OUT}/gen_two_scenarios_of_one_name_are_refused)
add_test(NAME cli.gen_interrupted_leaves_no_temporary_folder
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/gen_interrupted.sh $<TARGET_FILE:hypercube>
                 ${PROJECT_SOURCE_DIR}/vectors/scenarios/xy_table.toml ${HC_CLI_OUT}/gen_interrupted/set)
set_tests_properties(cli.gen_interrupted_leaves_no_temporary_folder PROPERTIES LABELS unit TIMEOUT 90
  PASS_REGULAR_EXPRESSION "interrupted \\(signal 15\\).*interrupted: exit 1, nothing left")
if(HC_FIRMWARE_ELF)
  add_test(NAME cli.hil_sets_of_one_name_keep_their_own_frame_logs
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/hil_same_name.sh $<TARGET_FILE:hypercube>
                   ${HC_FIRMWARE_ELF} ${PROJECT_SOURCE_DIR}/vectors/sets/lighting_dark
                   ${HC_CLI_OUT}/hil_same_name)
  set_tests_properties(cli.hil_sets_of_one_name_keep_their_own_frame_logs PROPERTIES LABELS unit
                       TIMEOUT 120)
endif()

# Inputs that are not plain files of a sane size (sim/input_file.hpp): a named pipe in place of a
# scenario would block gen forever; a recorded run over 256 MiB (sparse here: nothing is written)
# would be read whole.
set(HC_SPECIAL ${CMAKE_CURRENT_SOURCE_DIR}/cli/special_input.sh)
hc_cli_refused(gen_named_pipe_scenario_is_refused "the scenario file is a named pipe"
               ${HC_SPECIAL} fifo ${HC_CLI_OUT}/pipe.toml -- $<TARGET_FILE:hypercube> gen
               ${HC_CLI_OUT}/pipe.toml -o ${HC_CLI_OUT}/gen_named_pipe_scenario_is_refused)
hc_cli_refused(analyze_recorded_run_over_the_size_limit_is_refused "over the 256.0 MiB limit"
               ${HC_SPECIAL} sparse:2100M ${HC_CLI_OUT}/big.csv -- $<TARGET_FILE:hypercube> analyze
               ${HC_CLI_OUT}/big.csv -o ${HC_CLI_OUT}/analyze_recorded_run_over_the_size_limit_is_refused)

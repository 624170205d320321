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

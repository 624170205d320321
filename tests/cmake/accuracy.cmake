# The paper's four standard deviations reproduced within +-30 % (docs/accuracy.md): calibration
# run, fit, evaluation run, analysis and error budget of both experiments (about 35 s).
add_test(NAME accuracy.paper_figures_within_30_percent
         COMMAND ${PROJECT_SOURCE_DIR}/tools/accuracy.sh $<TARGET_FILE:hypercube>
                 ${CMAKE_CURRENT_BINARY_DIR}/accuracy)
set_tests_properties(accuracy.paper_figures_within_30_percent PROPERTIES LABELS accuracy
                     TIMEOUT 300 FIXTURES_SETUP accuracy_runs)
# The budget's terms account for the full simulation (RSS within 15 %).
add_test(NAME accuracy.budget_accounts_for_the_full_simulation
         COMMAND python3 ${PROJECT_SOURCE_DIR}/tests/accuracy/budget_adds_up.py
                 ${CMAKE_CURRENT_BINARY_DIR}/accuracy)
set_tests_properties(accuracy.budget_accounts_for_the_full_simulation PROPERTIES LABELS accuracy
                     FIXTURES_REQUIRED accuracy_runs)

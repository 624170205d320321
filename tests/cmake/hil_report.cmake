# The outputs of a HIL run (hil/report: JSON summary, JUnit XML, frame log, HTML report with
# its plots, console summary) from synthetic results: label unit, about a second (gnuplot runs).
if(NOT TARGET hc_hil OR NOT HC_BUILD_UNIT_TESTS)
  return()
endif()
add_executable(hil_report_check ${CMAKE_CURRENT_SOURCE_DIR}/hil/hil_report_check.cpp)
target_link_libraries(hil_report_check PRIVATE hc_hil_report GTest::gtest GTest::gtest_main
                                               hc_warnings)
target_include_directories(hil_report_check PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(hil_report_check PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O1>)
gtest_discover_tests(hil_report_check PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

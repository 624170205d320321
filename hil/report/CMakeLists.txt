# The outputs of a HIL run (report.hpp): check texts, JSON summary, JUnit XML, frame log, plots,
# HTML report, console summary; used by `hypercube hil` and `hypercube analyze` (frame logs).
file(GLOB HC_HIL_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(hc_hil_report STATIC ${HC_HIL_REPORT_SOURCES})
target_link_libraries(hc_hil_report PUBLIC hc_hil nlohmann_json::nlohmann_json
                                    PRIVATE hc_plot hc_sim hc_warnings)

# HIL transports (libserialport for real boards, termios for ptys, a fault-injecting wrapper)
# and the virtual board (libsimavr ATmega2560 bridged to a pty).
pkg_check_modules(SIMAVR REQUIRED IMPORTED_TARGET simavr)
find_package(Threads REQUIRED)
file(GLOB HC_HIL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(hc_hil STATIC ${HC_HIL_SOURCES})
target_include_directories(hc_hil PUBLIC ${PROJECT_SOURCE_DIR})
# simavr's headers are C with GNU extensions: keep their warnings out of ours.
target_include_directories(hc_hil SYSTEM PRIVATE ${SIMAVR_INCLUDE_DIRS})
target_link_libraries(hc_hil PUBLIC hc_dsp hc_sim PkgConfig::SERIALPORT Threads::Threads
                             PRIVATE PkgConfig::SIMAVR util hc_warnings)

# The monitor's web page (hypercube monitor, docs/monitor.md): Debian's cpp-httplib serves it,
# and web/monitor/ is embedded in the library at build time (cmake/embed_assets.cmake).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
file(GLOB HC_MONITOR_ASSETS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/web/monitor/*)
set(HC_MONITOR_ASSETS_CPP ${CMAKE_CURRENT_BINARY_DIR}/monitor_assets.cpp)
add_custom_command(OUTPUT ${HC_MONITOR_ASSETS_CPP}
                   COMMAND ${CMAKE_COMMAND} -DOUT=${HC_MONITOR_ASSETS_CPP}
                           -DDIR=${PROJECT_SOURCE_DIR}/web/monitor
                           -P ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
                   DEPENDS ${HC_MONITOR_ASSETS} ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
                   COMMENT "embedding web/monitor/ in the monitor" VERBATIM)
target_sources(hc_hil PRIVATE ${HC_MONITOR_ASSETS_CPP})
target_link_libraries(hc_hil PRIVATE PkgConfig::HTTPLIB)
add_subdirectory(report)  # the outputs of a HIL run (hil/report)

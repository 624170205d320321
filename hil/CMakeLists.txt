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

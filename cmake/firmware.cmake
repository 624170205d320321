# Cross-builds the AVR firmware (firmware/) from the host build, when avr-g++ is installed:
# an ExternalProject configured with cmake/avr-toolchain.cmake into <build>/firmware, built with
# every host build (its own Ninja/Make decides what is out of date), sizes printed by its link
# step. Exports for tests and tools:
#   HC_FIRMWARE_ELF, HC_FIRMWARE_HEX    the firmware that is flashed (hypercube_fw.elf / .hex)
#   HC_FIRMWARE_BENCH_ELF               the frame-processing cycle benchmark (frame_cycles_bench.elf)
#   HC_FIRMWARE_BINARY_DIR              the firmware's build folder
# and the target `firmware`. `cmake --build <build> --target firmware_flash -- ` needs PORT:
# configure the host build with -DHC_FIRMWARE_PORT=/dev/ttyACM0 (docs/firmware.md).
find_program(HC_FW_AVR_GXX avr-g++)
if(NOT HC_FW_AVR_GXX)
  message(STATUS "avr-g++ not found: the firmware is not built (install gcc-avr avr-libc)")
  return()
endif()

include(ExternalProject)
set(HC_FIRMWARE_BINARY_DIR ${PROJECT_BINARY_DIR}/firmware CACHE INTERNAL "")
set(HC_FIRMWARE_ELF ${HC_FIRMWARE_BINARY_DIR}/hypercube_fw.elf CACHE INTERNAL "")
set(HC_FIRMWARE_HEX ${HC_FIRMWARE_BINARY_DIR}/hypercube_fw.hex CACHE INTERNAL "")
set(HC_FIRMWARE_BENCH_ELF ${HC_FIRMWARE_BINARY_DIR}/frame_cycles_bench.elf CACHE INTERNAL "")
set(HC_FIRMWARE_PORT /dev/ttyACM0 CACHE STRING "Serial port of the Mega for the firmware_flash target")

ExternalProject_Add(firmware
  SOURCE_DIR ${PROJECT_SOURCE_DIR}/firmware
  BINARY_DIR ${HC_FIRMWARE_BINARY_DIR}
  CMAKE_ARGS -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/avr-toolchain.cmake
             -DCMAKE_BUILD_TYPE=MinSizeRel
             -DPORT=${HC_FIRMWARE_PORT}
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  BUILD_BYPRODUCTS ${HC_FIRMWARE_ELF} ${HC_FIRMWARE_HEX} ${HC_FIRMWARE_BENCH_ELF}
  USES_TERMINAL_BUILD ON)

# Flashing from the host build: the firmware project's own time-limited avrdude target.
add_custom_target(firmware_flash
  COMMAND ${CMAKE_COMMAND} --build ${HC_FIRMWARE_BINARY_DIR} --target flash
  DEPENDS firmware
  USES_TERMINAL)

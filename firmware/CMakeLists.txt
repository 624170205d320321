# HyperCube LPS firmware for the Arduino Mega 2560 (ATmega2560, 16 MHz), bare avr-libc.
# Standalone cross build (docs/firmware.md):
#   cmake -S firmware -B build/fw -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/avr-toolchain.cmake
#   cmake --build build/fw                       # hypercube_fw.elf, .hex, sizes printed
#   cmake --build build/fw --target flash        # avrdude, PORT=/dev/ttyACM0 by default
# The host build does the same through cmake/firmware.cmake (into <build>/firmware).
cmake_minimum_required(VERSION 3.20)
if(NOT CMAKE_TOOLCHAIN_FILE)
  set(CMAKE_TOOLCHAIN_FILE ${CMAKE_CURRENT_LIST_DIR}/../cmake/avr-toolchain.cmake)
endif()
project(hypercube_fw VERSION 1.0.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE MinSizeRel CACHE STRING "" FORCE)
endif()
get_filename_component(HC_REPO_ROOT ${CMAKE_CURRENT_LIST_DIR}/.. ABSOLUTE)

set(PORT /dev/ttyACM0 CACHE STRING "Serial port of the board for the flash target")
set(HC_AVRDUDE_TIMEOUT 90 CACHE STRING "Seconds before the flash target gives up (avrdude spins on a missing port)")
set(HC_FW_BUILD_ID "" CACHE STRING "Build identifier reported by the firmware (default: git short hash)")

# Build id: the git short hash of the source tree, with -dirty for local changes.
if(HC_FW_BUILD_ID)
  set(build_id ${HC_FW_BUILD_ID})
else()
  set(build_id unknown)
  find_package(Git QUIET)
  if(GIT_FOUND)
    execute_process(COMMAND ${GIT_EXECUTABLE} -C ${HC_REPO_ROOT} rev-parse --short=8 HEAD
                    OUTPUT_VARIABLE git_hash OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE git_rc ERROR_QUIET)
    if(git_rc EQUAL 0)
      set(build_id ${git_hash})
      # Re-configure (new id) when a commit moves HEAD or the index changes.
      execute_process(COMMAND ${GIT_EXECUTABLE} -C ${HC_REPO_ROOT} rev-parse --absolute-git-dir
                      OUTPUT_VARIABLE git_dir OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
      execute_process(COMMAND ${GIT_EXECUTABLE} -C ${HC_REPO_ROOT} symbolic-ref -q HEAD
                      OUTPUT_VARIABLE git_ref OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
      foreach(f ${git_dir}/HEAD ${git_dir}/index ${git_dir}/${git_ref})
        if(EXISTS ${f} AND NOT IS_DIRECTORY ${f})
          set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${f})
        endif()
      endforeach()
      execute_process(COMMAND ${GIT_EXECUTABLE} -C ${HC_REPO_ROOT} status --porcelain
                              --untracked-files=no -- firmware
                      OUTPUT_VARIABLE git_dirty OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
      if(git_dirty)
        set(build_id ${build_id}-dirty)
      endif()
    endif()
  endif()
endif()
message(STATUS "HyperCube firmware build id: ${build_id}")

# avr-g++ 5.4: gnu++11, no exceptions, no RTTI, no C++ library; warnings are errors.
set(CMAKE_CXX_STANDARD 11)
set(CMAKE_CXX_EXTENSIONS ON)
add_compile_options(-Wall -Wextra -Wconversion -Wshadow -Werror -ffunction-sections
                    -fdata-sections -fno-fast-math
                    $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions> $<$<COMPILE_LANGUAGE:CXX>:-fno-rtti>
                    $<$<COMPILE_LANGUAGE:CXX>:-fno-threadsafe-statics>)
add_link_options(-Wl,--gc-sections)

file(GLOB HC_FW_DRIVERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/avr/*.cpp)
file(GLOB HC_FW_APP CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/app/*.cpp)
add_library(hc_fw_lib STATIC ${HC_FW_DRIVERS} ${HC_FW_APP})
# The interrupt handlers run 14 000+ times a second: -O2 inlines the slot engine into them and
# spares the call-clobbered register saves of a call (docs/firmware.md, CPU load).
set_source_files_properties(${CMAKE_CURRENT_LIST_DIR}/avr/slot_timer.cpp
                            ${CMAKE_CURRENT_LIST_DIR}/avr/uart0.cpp
                            PROPERTIES COMPILE_OPTIONS -O2)
target_include_directories(hc_fw_lib PUBLIC ${HC_REPO_ROOT})
target_compile_definitions(hc_fw_lib PUBLIC HC_FW_BUILD_ID="${build_id}")

# An AVR executable with its .hex and its sizes printed after every link.
function(hc_avr_executable name)
  add_executable(${name} ${ARGN})
  set_target_properties(${name} PROPERTIES SUFFIX .elf)
  target_link_libraries(${name} PRIVATE hc_fw_lib)
  add_custom_command(TARGET ${name} POST_BUILD
                     COMMAND ${HC_AVR_OBJCOPY} -O ihex -R .eeprom $<TARGET_FILE:${name}>
                             ${CMAKE_CURRENT_BINARY_DIR}/${name}.hex
                     COMMAND ${HC_AVR_SIZE} -C --mcu=${HC_AVR_MCU} $<TARGET_FILE:${name}>
                     BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/${name}.hex
                     COMMENT "${name}: flash and RAM use"
                     VERBATIM)
endfunction()

# The firmware that is flashed.
hc_avr_executable(hypercube_fw ${CMAKE_CURRENT_LIST_DIR}/main.cpp)
# The frame-processing cycle benchmark: runs fw::process_frame on worst-case frames with
# interrupts off, prints the cycle counts on UART0 as text and halts (run it in simavr:
# `simavr -m atmega2560 -f 16000000 build/fw/frame_cycles_bench.elf`, docs/firmware.md).
hc_avr_executable(frame_cycles_bench ${CMAKE_CURRENT_LIST_DIR}/frame_cycles_bench.cpp)

# Flash through the Mega's stk500v2 bootloader (tools/flash.sh): a missing or unusable port fails
# at once naming it; avrdude itself is time-limited (it spins on a port where nothing answers).
if(HC_AVRDUDE)
  add_custom_target(flash
                    COMMAND ${HC_REPO_ROOT}/tools/flash.sh ${HC_AVRDUDE} ${PORT}
                            ${CMAKE_CURRENT_BINARY_DIR}/hypercube_fw.hex ${HC_AVRDUDE_TIMEOUT}
                    DEPENDS hypercube_fw
                    COMMENT "Flashing hypercube_fw.hex (port ${PORT} unless HC_FLASH_PORT is set)"
                    USES_TERMINAL VERBATIM)
endif()

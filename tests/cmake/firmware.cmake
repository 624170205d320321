# Firmware tests (label elf, as every test that builds or runs an AVR ELF): the AVR ELF builds
# with -Werror, fits its flash and RAM budgets, and the frame-processing benchmark runs in simavr. Host tests of the firmware's pure
# application code are tests/firmware/*_test.cpp (globbed by tests/CMakeLists.txt).
#
# This file is also a CMake script: `cmake -DHC_SIZE_ELF=F.elf -DHC_FLASH_MAX=N -DHC_RAM_MAX=N
# -DHC_AVR_SIZE=avr-size -P tests/cmake/firmware.cmake` checks an ELF's sizes (avr-size -A:
# flash = .text + .data, static RAM = .data + .bss + .noinit).
if(CMAKE_SCRIPT_MODE_FILE)
  if(DEFINED HC_SIZE_ELF)
    execute_process(COMMAND ${HC_AVR_SIZE} -A ${HC_SIZE_ELF} OUTPUT_VARIABLE out RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "avr-size failed on ${HC_SIZE_ELF}: build the firmware first (target firmware)")
    endif()
    foreach(sec text data bss noinit)
      set(${sec} 0)
      if(out MATCHES "\n\\.${sec}[ \t]+([0-9]+)")
        set(${sec} ${CMAKE_MATCH_1})
      endif()
    endforeach()
    math(EXPR flash "${text} + ${data}")
    math(EXPR ram "${data} + ${bss} + ${noinit}")
    message("${HC_SIZE_ELF}: flash ${flash} B (budget ${HC_FLASH_MAX}), static RAM ${ram} B "
            "(data ${data} + bss ${bss} + noinit ${noinit}; budget ${HC_RAM_MAX})")
    if(flash GREATER HC_FLASH_MAX)
      message(FATAL_ERROR "flash ${flash} B exceeds the budget of ${HC_FLASH_MAX} B")
    endif()
    if(ram GREATER HC_RAM_MAX)
      message(FATAL_ERROR "static RAM ${ram} B exceeds the budget of ${HC_RAM_MAX} B")
    endif()
  endif()
  return()
endif()

# Host tests of the firmware's application code: the test executables (from the tests/firmware
# glob) also compile the firmware/app sources they exercise.
foreach(t config_store_test board_app_test)
  if(TARGET ${t})
    target_sources(${t} PRIVATE ${PROJECT_SOURCE_DIR}/firmware/app/config_store.cpp)
  endif()
endforeach()
if(TARGET board_app_test)
  target_sources(board_app_test PRIVATE ${PROJECT_SOURCE_DIR}/firmware/app/board_app.cpp)
endif()

if(NOT DEFINED HC_FIRMWARE_ELF)
  return()  # no avr-g++: cmake/firmware.cmake built nothing
endif()
find_program(HC_TEST_AVR_SIZE avr-size)
find_program(HC_TEST_AVR_NM avr-nm)

# The ELF builds (an up-to-date build is a no-op; a stale one is rebuilt, -Werror).
add_test(NAME Firmware.ElfBuilds COMMAND ${CMAKE_COMMAND} --build ${HC_FIRMWARE_BINARY_DIR})
set_tests_properties(Firmware.ElfBuilds PROPERTIES LABELS elf TIMEOUT 600
                     FIXTURES_SETUP firmware_elf RESOURCE_LOCK firmware_build)

# The firmware's budgets (docs/performance.md): flash <= 32 KiB, static RAM (data + bss) <= 4 KiB of the 8 KiB.
add_test(NAME Firmware.FitsFlashAndRamBudgets
         COMMAND ${CMAKE_COMMAND} -DHC_SIZE_ELF=${HC_FIRMWARE_ELF} -DHC_FLASH_MAX=32768
                 -DHC_RAM_MAX=4096 -DHC_AVR_SIZE=${HC_TEST_AVR_SIZE}
                 -P ${CMAKE_CURRENT_LIST_FILE})
set_tests_properties(Firmware.FitsFlashAndRamBudgets PROPERTIES LABELS elf
                     FIXTURES_REQUIRED firmware_elf)

# The hex file for avrdude exists beside the ELF.
add_test(NAME Firmware.HexWritten COMMAND ${CMAKE_COMMAND} -E cat ${HC_FIRMWARE_HEX})
set_tests_properties(Firmware.HexWritten PROPERTIES LABELS elf FIXTURES_REQUIRED firmware_elf
                     PASS_REGULAR_EXPRESSION "^:[0-9A-F]+")

# The frame-processing benchmark runs to completion in simavr and reports its cycle counts (the
# cycle gate itself: Firmware.WorstFrameWithin11500Cycles, tests/cmake/fwperf.cmake).
find_program(HC_TEST_SIMAVR simavr)
if(HC_TEST_SIMAVR)
  add_test(NAME Firmware.FrameCyclesBenchRunsInSimavr
           COMMAND timeout 60 ${HC_TEST_SIMAVR} -m atmega2560 -f 16000000 ${HC_FIRMWARE_BENCH_ELF})
  set_tests_properties(Firmware.FrameCyclesBenchRunsInSimavr PROPERTIES LABELS elf
                       FIXTURES_REQUIRED firmware_elf TIMEOUT 90
                       PASS_REGULAR_EXPRESSION "frame_cycles max=[0-9]+ budget=16000 [a-zA-Z]+.*encode_frame cycles=[0-9]+")
endif()


# The real ELF in libsimavr, every mode, with its cycle figures (tests/firmware/fw_elf_check.cpp).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(HC_FW_SIMAVR QUIET IMPORTED_TARGET simavr)
endif()
if(HC_FW_SIMAVR_FOUND)
  add_executable(fw_elf_check ${CMAKE_CURRENT_LIST_DIR}/../firmware/fw_elf_check.cpp)
  target_include_directories(fw_elf_check PRIVATE ${PROJECT_SOURCE_DIR})
  target_include_directories(fw_elf_check SYSTEM PRIVATE ${HC_FW_SIMAVR_INCLUDE_DIRS})
  target_link_libraries(fw_elf_check PRIVATE PkgConfig::HC_FW_SIMAVR elf hc_warnings)
  add_test(NAME Firmware.ElfRunsAllModesInSimavr
           COMMAND fw_elf_check ${HC_FIRMWARE_ELF} ${HC_TEST_AVR_NM})
  set_tests_properties(Firmware.ElfRunsAllModesInSimavr PROPERTIES LABELS elf TIMEOUT 120
                       FIXTURES_REQUIRED firmware_elf)
endif()

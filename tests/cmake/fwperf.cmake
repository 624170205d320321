# AVR fast paths of dsp/fixed.hpp (fwperf, label elf): tests/avr/fixed_avr_check.cpp, built with
# avr-g++ 5.4 exactly like the firmware's shared code and run in simavr, compares each AVR-only
# routine (the MUL-based 32 x 32 -> 64 multiply, mul64x32_shr_round on it, fw::ratio_q29's 32-bit
# long division) with the generic C expression on edge and
# pseudo-random operands; any mismatch fails the test. It also prints the cycles of both.
if(NOT HC_AVR_GXX)
  return()
endif()
find_program(HC_SIMAVR_FWPERF simavr)
set(HC_FIXED_AVR_CHECK_ELF ${CMAKE_CURRENT_BINARY_DIR}/fixed_avr_check.elf)
add_test(NAME AvrBuild.FixedAvrCheckCompilesForAtmega2560
         COMMAND ${HC_AVR_GXX} -mmcu=atmega2560 -std=gnu++11 -Os -Wall -Wextra -Wpedantic
                 -Wconversion -Wshadow -Werror -fno-exceptions -I${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_SOURCE_DIR}/avr/fixed_avr_check.cpp -o ${HC_FIXED_AVR_CHECK_ELF})
set_tests_properties(AvrBuild.FixedAvrCheckCompilesForAtmega2560 PROPERTIES LABELS elf
                     TIMEOUT 120 FIXTURES_SETUP fixed_avr_check_elf)
if(HC_SIMAVR_FWPERF)
  add_test(NAME AvrRun.FixedAvrPathsMatchGenericInSimavr
           COMMAND timeout 120 ${HC_SIMAVR_FWPERF} -m atmega2560 -f 16000000
                   ${HC_FIXED_AVR_CHECK_ELF})
  set_tests_properties(AvrRun.FixedAvrPathsMatchGenericInSimavr PROPERTIES LABELS elf
                       TIMEOUT 150 FIXTURES_REQUIRED fixed_avr_check_elf
                       PASS_REGULAR_EXPRESSION "fixed_avr_check total_mismatches=0"
                       FAIL_REGULAR_EXPRESSION "first mismatch|mismatches=[1-9]")
endif()

# The frame's cycle gate as a check a user can rely on: the firmware build's benchmark ELF
# (firmware/frame_cycles_bench.cpp: fw::process_frame of two carriers, full calibrations, eight
# frames and headings chosen for the slow paths, interrupts off) in simavr; the test fails when
# the worst frame takes more than 11,500 cycles (the measured worst frame plus about 5 %; the
# budget is 16,000, 1 ms of the 10 ms frame), the bench then printing "gate=11500 OVER".
if(HC_SIMAVR_FWPERF AND DEFINED HC_FIRMWARE_BENCH_ELF)
  add_test(NAME Firmware.WorstFrameWithin11500Cycles
           COMMAND timeout 60 ${HC_SIMAVR_FWPERF} -m atmega2560 -f 16000000 ${HC_FIRMWARE_BENCH_ELF})
  set_tests_properties(Firmware.WorstFrameWithin11500Cycles PROPERTIES LABELS elf TIMEOUT 90
                       FIXTURES_REQUIRED firmware_elf
                       PASS_REGULAR_EXPRESSION "frame_cycles max=[0-9]+ budget=16000 within gate=11500 within"
                       FAIL_REGULAR_EXPRESSION "OVER")
endif()

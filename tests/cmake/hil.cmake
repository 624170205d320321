# HIL group: the transports and the virtual board (hil/). Unit tests (tests/hil/*_test.cpp, label
# unit) come from tests/CMakeLists.txt; this fragment builds the small AVR test programs they run
# and adds the slower checks (label hil).
if(NOT TARGET hc_hil)
  return()
endif()

find_program(HC_AVR_GCC avr-gcc)
find_program(HC_AVR_OBJCOPY_HIL avr-objcopy)
find_program(HC_AVRDUDE_HIL avrdude)
if(NOT HC_AVR_GCC OR NOT HC_AVR_OBJCOPY_HIL)
  message(WARNING "avr-gcc/avr-objcopy not found: the virtual-board tests are skipped (run tools/setup.sh)")
  return()
endif()

# tests/hil/avr/uart_echo.c: the virtual board's own test program (UART echo, ADC reports).
set(HC_UART_ECHO_ELF ${CMAKE_CURRENT_BINARY_DIR}/hil/uart_echo.elf)
set(HC_UART_ECHO_HEX ${CMAKE_CURRENT_BINARY_DIR}/hil/uart_echo.hex)
add_custom_command(
  OUTPUT ${HC_UART_ECHO_ELF} ${HC_UART_ECHO_HEX}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/hil
  COMMAND ${HC_AVR_GCC} -mmcu=atmega2560 -DF_CPU=16000000UL -Os -std=gnu99 -Wall -Wextra
          -Wconversion -Werror -o ${HC_UART_ECHO_ELF} ${CMAKE_CURRENT_SOURCE_DIR}/hil/avr/uart_echo.c
  COMMAND ${HC_AVR_OBJCOPY_HIL} -O ihex -R .eeprom ${HC_UART_ECHO_ELF} ${HC_UART_ECHO_HEX}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hil/avr/uart_echo.c
  COMMENT "avr-gcc: tests/hil/avr/uart_echo.c"
  VERBATIM)
# tests/hil/avr/other_mcu.c for the ATmega328P, with and without its .signature: the virtual board
# must refuse both before running them (an ELF for another AVR would run and only time out).
set(HC_328P_SIG_ELF ${CMAKE_CURRENT_BINARY_DIR}/hil/atmega328p_signature.elf)
set(HC_328P_ELF ${CMAKE_CURRENT_BINARY_DIR}/hil/atmega328p.elf)
add_custom_command(
  OUTPUT ${HC_328P_SIG_ELF} ${HC_328P_ELF}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/hil
  COMMAND ${HC_AVR_GCC} -mmcu=atmega328p -DHC_SIGNATURE -Os -o ${HC_328P_SIG_ELF}
          ${CMAKE_CURRENT_SOURCE_DIR}/hil/avr/other_mcu.c
  COMMAND ${HC_AVR_GCC} -mmcu=atmega328p -Os -o ${HC_328P_ELF}
          ${CMAKE_CURRENT_SOURCE_DIR}/hil/avr/other_mcu.c
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hil/avr/other_mcu.c
  COMMENT "avr-gcc: tests/hil/avr/other_mcu.c for the ATmega328P"
  VERBATIM)
add_custom_target(hil_avr_programs ALL DEPENDS ${HC_UART_ECHO_ELF} ${HC_UART_ECHO_HEX} ${HC_328P_SIG_ELF}
                  ${HC_328P_ELF})

if(TARGET vboard_test)
  add_dependencies(vboard_test hil_avr_programs)
  target_compile_definitions(vboard_test PRIVATE HC_UART_ECHO_ELF="${HC_UART_ECHO_ELF}")
endif()

# Slower checks (label hil): flashing through avrdude and the virtual bootloader, real-time
# throttling, and the real firmware once cmake/firmware.cmake builds it.
add_executable(vboard_hil_check ${CMAKE_CURRENT_SOURCE_DIR}/hil/vboard_hil_check.cpp)
target_link_libraries(vboard_hil_check PRIVATE hc_hil GTest::gtest GTest::gtest_main hc_warnings)
target_include_directories(vboard_hil_check PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(vboard_hil_check hil_avr_programs)
target_compile_definitions(vboard_hil_check PRIVATE HC_UART_ECHO_ELF="${HC_UART_ECHO_ELF}"
                                                    HC_UART_ECHO_HEX="${HC_UART_ECHO_HEX}")
if(HC_AVRDUDE_HIL)
  target_compile_definitions(vboard_hil_check PRIVATE HC_AVRDUDE="${HC_AVRDUDE_HIL}")
endif()
if(HC_FIRMWARE_ELF)
  target_compile_definitions(vboard_hil_check PRIVATE HC_FIRMWARE_ELF="${HC_FIRMWARE_ELF}")
  if(TARGET firmware)
    add_dependencies(vboard_hil_check firmware)
  endif()
endif()
gtest_discover_tests(vboard_hil_check TEST_PREFIX hil. PROPERTIES LABELS hil TIMEOUT 120
                     DISCOVERY_TIMEOUT 60)

# The two commands (label unit: well under a second each).
add_test(NAME hil.cli.vboard_prints_its_pty_and_runs
         COMMAND hypercube vboard ${HC_UART_ECHO_ELF} --seconds 0.3)
set_tests_properties(hil.cli.vboard_prints_its_pty_and_runs PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "on /dev/pts/[0-9]+ \\(free-running\\).*UART0 117647 baud.*cpu sleeping")
add_test(NAME hil.cli.vboard_missing_elf_is_a_clear_error COMMAND hypercube vboard /nonexistent/fw.elf)
set_tests_properties(hil.cli.vboard_missing_elf_is_a_clear_error PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "hypercube: error: firmware ELF /nonexistent/fw.elf: no such file")
add_test(NAME hil.cli.vboard_bad_adc_option_is_a_clear_error
         COMMAND hypercube vboard ${HC_UART_ECHO_ELF} --adc 0:100)
set_tests_properties(hil.cli.vboard_bad_adc_option_is_a_clear_error PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "--adc 0:100: expected CH=MV")
add_test(NAME hil.cli.vboard_adc_channel_out_of_range_is_refused
         COMMAND hypercube vboard ${HC_UART_ECHO_ELF} --adc 16=100)
set_tests_properties(hil.cli.vboard_adc_channel_out_of_range_is_refused PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "channel 16 out of range \\(the ATmega2560 has ADC0..ADC15\\)")
add_test(NAME hil.cli.vboard_refuses_an_atmega328p_elf_by_its_signature
         COMMAND hypercube vboard ${HC_328P_SIG_ELF} --seconds 2)
set_tests_properties(hil.cli.vboard_refuses_an_atmega328p_elf_by_its_signature PROPERTIES LABELS unit
  TIMEOUT 30 PASS_REGULAR_EXPRESSION
  "hypercube: error: firmware ELF .*atmega328p_signature.elf: built for the ATmega328P \\(.signature 1E 95 0F, avr5\\), not the ATmega2560")
add_test(NAME hil.cli.vboard_refuses_an_atmega328p_elf_by_its_architecture
         COMMAND hypercube vboard ${HC_328P_ELF} --seconds 2)
set_tests_properties(hil.cli.vboard_refuses_an_atmega328p_elf_by_its_architecture PROPERTIES
  LABELS unit TIMEOUT 30 PASS_REGULAR_EXPRESSION
  "firmware ELF .*atmega328p.elf: built for avr5 \\(no .mmcu or .signature section names the MCU\\)")
add_test(NAME hil.cli.hil_refuses_an_atmega328p_elf_before_the_handshake
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.sh 2 --no-path ${CMAKE_CURRENT_BINARY_DIR}/hil_out/err_328p
                 -- $<TARGET_FILE:hypercube> hil --vboard ${HC_328P_SIG_ELF}
                 ${PROJECT_SOURCE_DIR}/vectors/sets/lighting_dark --handshake-timeout 20
                 -o ${CMAKE_CURRENT_BINARY_DIR}/hil_out/err_328p)
set_tests_properties(hil.cli.hil_refuses_an_atmega328p_elf_before_the_handshake PROPERTIES
  LABELS unit TIMEOUT 30 PASS_REGULAR_EXPRESSION "^exit 2 \\(want 2\\): .*built for the ATmega328P"
  FAIL_REGULAR_EXPRESSION "was written")
add_test(NAME hil.cli.ports_lists_ports_or_says_there_are_none COMMAND hypercube ports)
set_tests_properties(hil.cli.ports_lists_ports_or_says_there_are_none PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "^/dev/|no serial ports found")

# Analog mode on the real firmware (label hil, a few seconds): tests/hil/analog_hil_check.cpp
# injects 1 s of committed vector sets into the virtual board's ADC pins and lock lines.
if(HC_FIRMWARE_ELF)
  add_executable(analog_hil_check ${CMAKE_CURRENT_SOURCE_DIR}/hil/analog_hil_check.cpp)
  target_link_libraries(analog_hil_check PRIVATE hc_hil GTest::gtest GTest::gtest_main hc_warnings)
  target_include_directories(analog_hil_check PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(analog_hil_check PRIVATE HC_FIRMWARE_ELF="${HC_FIRMWARE_ELF}"
                                                      HC_VECTOR_SETS="${PROJECT_SOURCE_DIR}/vectors/sets")
  if(TARGET firmware)
    add_dependencies(analog_hil_check firmware)
  endif()
  gtest_discover_tests(analog_hil_check TEST_PREFIX hil. PROPERTIES LABELS hil TIMEOUT 120
                       DISCOVERY_TIMEOUT 60)
endif()

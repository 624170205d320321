# Link protocol group (firmware/core/protocol.hpp, cobs.hpp, crc16.hpp). Host unit tests are
# tests/firmware/{cobs,crc16,protocol}_test.cpp (globbed by tests/CMakeLists.txt); the libFuzzer
# target is tests/fuzz/protocol_fuzz.cpp. This fragment adds the AVR build check: the codec
# compiles for the ATmega2560 with avr-g++ 5.4 (gnu++11, no C++ library) and the test log shows
# its flash and RAM cost (avr-size of tests/avr/protocol_check.cpp's ELF).
if(NOT HC_AVR_GXX)
  return()
endif()
find_program(HC_AVR_SIZE_PROTO avr-size)
set(HC_PROTOCOL_CHECK_ELF ${CMAKE_CURRENT_BINARY_DIR}/protocol_check.elf)
set(HC_PROTOCOL_CHECK_CMD
    "'${HC_AVR_GXX}' -mmcu=atmega2560 -std=gnu++11 -Os -Wall -Wextra -Wpedantic -Wconversion \
-Wshadow -Werror -fno-exceptions -I'${PROJECT_SOURCE_DIR}' \
'${CMAKE_CURRENT_SOURCE_DIR}/avr/protocol_check.cpp' -o '${HC_PROTOCOL_CHECK_ELF}'")
if(HC_AVR_SIZE_PROTO)
  string(APPEND HC_PROTOCOL_CHECK_CMD " && '${HC_AVR_SIZE_PROTO}' '${HC_PROTOCOL_CHECK_ELF}'")
endif()
add_test(NAME AvrBuild.ProtocolCompilesForAtmega2560 COMMAND sh -c "${HC_PROTOCOL_CHECK_CMD}")
set_tests_properties(AvrBuild.ProtocolCompilesForAtmega2560 PROPERTIES LABELS unit TIMEOUT 120)

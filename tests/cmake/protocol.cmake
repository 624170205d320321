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
set_tests_properties(AvrBuild.ProtocolCompilesForAtmega2560 PROPERTIES LABELS elf TIMEOUT 120)
set_tests_properties(AvrBuild.ProtocolCompilesForAtmega2560 PROPERTIES FIXTURES_SETUP protocol_check_elf)

# The same ELF run in simavr measures the codec's AVR cycle costs (docs/protocol.md §10):
# Decoder::push over a 93-byte SAMPLES frame, unpacking its 60 codes, encoding a FRAME.
find_program(HC_SIMAVR_PROTO simavr)
if(HC_SIMAVR_PROTO)
  add_test(NAME AvrRun.ProtocolCyclesInSimavr
           COMMAND timeout 60 ${HC_SIMAVR_PROTO} -m atmega2560 -f 16000000 ${HC_PROTOCOL_CHECK_ELF})
  set_tests_properties(AvrRun.ProtocolCyclesInSimavr PROPERTIES LABELS elf TIMEOUT 90
                       FIXTURES_REQUIRED protocol_check_elf
                       PASS_REGULAR_EXPRESSION "protocol_cycles push_total=[0-9]+ push_max=[0-9]+ parse_unpack60=[0-9]+ encode_frame=[0-9]+"
                       FAIL_REGULAR_EXPRESSION "did not decode")
endif()

# docs/protocol.md §9's Python client is run as written: its own assertion (the ACK example of
# §8) and a SAMPLES frame made by the C++ encoder (the seed corpus), decoded and re-encoded
# byte for byte, so the page cannot drift from the codec.
find_program(HC_PYTHON3_PROTO python3)
if(HC_PYTHON3_PROTO)
  add_test(NAME Docs.ProtocolPythonClientMatchesTheCodec
           COMMAND ${HC_PYTHON3_PROTO} -c
                   "import re, sys, struct; s = open(sys.argv[1]).read(); exec(re.search('```python.(.*?)```', s, re.S).group(1)); d = open(sys.argv[2], 'rb').read(); (t, q, p), = messages(d); a = int.from_bytes(p[10:], 'little'); assert samples(q, *struct.unpack('<IIB', p[:9]), [(a >> (10 * i)) & 1023 for i in range(p[9])]) == d; print('python client ok')"
                   ${PROJECT_SOURCE_DIR}/docs/protocol.md
                   ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/protocol/samples60)
  set_tests_properties(Docs.ProtocolPythonClientMatchesTheCodec PROPERTIES LABELS unit TIMEOUT 30
                       PASS_REGULAR_EXPRESSION "python client ok")
endif()

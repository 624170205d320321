# Flashing and recording on the lab's board (docs/firmware.md Flash, docs/recording.md).

# A flash with no board attached fails within seconds, naming the port and what to check.
if(HC_FIRMWARE_HEX)
  find_program(HC_AVRDUDE_FLASH avrdude)
  if(NOT HC_AVRDUDE_FLASH)
    set(HC_AVRDUDE_FLASH avrdude)  # the port check comes first: avrdude is not reached
  endif()
  add_test(NAME cli.flash.missing_port_fails_fast_naming_it
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/flash_fails_fast.sh
                   ${PROJECT_SOURCE_DIR}/tools/flash.sh ${HC_AVRDUDE_FLASH} ${HC_FIRMWARE_HEX})
  set_tests_properties(cli.flash.missing_port_fails_fast_naming_it PROPERTIES LABELS cli TIMEOUT 60)
endif()

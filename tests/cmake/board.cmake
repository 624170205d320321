# The board's stored configuration and the live monitor (docs/board.md, docs/monitor.md).

# push/pull, the EEPROM kept across virtual-board restarts, a reset in the middle of a save
# (label hil, a few seconds): tests/hil/board_config_hil_check.cpp.
if(HC_BUILD_UNIT_TESTS AND TARGET hc_hil AND HC_FIRMWARE_ELF)
  add_executable(board_config_hil_check ${CMAKE_CURRENT_SOURCE_DIR}/hil/board_config_hil_check.cpp)
  target_link_libraries(board_config_hil_check PRIVATE hc_hil GTest::gtest GTest::gtest_main
                                                       hc_warnings)
  target_include_directories(board_config_hil_check PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(board_config_hil_check PRIVATE HC_FIRMWARE_ELF="${HC_FIRMWARE_ELF}")
  if(TARGET firmware)
    add_dependencies(board_config_hil_check firmware)
  endif()
  gtest_discover_tests(board_config_hil_check TEST_PREFIX hil. PROPERTIES LABELS hil TIMEOUT 60
                       DISCOVERY_TIMEOUT 60)
endif()

# Dynamixel driver tests: vendor vectors, parser properties, driver <-> emulator over real ptys.
# bus_emulator_test and arm_servos_test run the emulator's thread against the bus: "concurrency".
foreach(t protocol1_test protocol2_test ax18a_test bus_emulator_test
          arm_servos_test tools_test bus_config_test)
  if(t STREQUAL "bus_emulator_test" OR t STREQUAL "arm_servos_test")
    armplan_add_unit_test(${t} ${t}.cc LABELS concurrency)
  else()
    armplan_add_unit_test(${t} ${t}.cc)
  endif()
  target_link_libraries(${t} PRIVATE armplan::dynamixel util)
endforeach()
foreach(t arm_servos_test bus_config_test)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
target_compile_definitions(tools_test PRIVATE DXL_BINARY="$<TARGET_FILE:dxl>"
                           DXL_EMULATOR_BINARY="$<TARGET_FILE:armplan-dxl-emulator>")
add_dependencies(tools_test dxl armplan-dxl-emulator)

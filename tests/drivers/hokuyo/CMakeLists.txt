foreach(t scip_test emulator_driver_test lidar_pipeline_test driver_noisy_link_test)
  armplan_add_unit_test(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE armplan::hokuyo util)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
target_link_libraries(lidar_pipeline_test PRIVATE armplan::perception)

armplan_add_unit_test(emulator_binary_test emulator_binary_test.cc)
target_link_libraries(emulator_binary_test PRIVATE armplan::hokuyo)
target_compile_definitions(emulator_binary_test PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ARMPLAN_EMULATOR_BINARY="$<TARGET_FILE:armplan-lidar-emulator>")
add_dependencies(emulator_binary_test armplan-lidar-emulator)

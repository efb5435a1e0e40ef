# MuJoCo twin tests: model agreement (against the planner's kinematics), and the twin behind the
# real drivers over real ptys.
foreach(t twin_model_test twin_servo_test twin_lidar_test twin_events_test
          twin_pipeline_test)
  armplan_add_unit_test(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE armplan::twin armplan::perception util)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

armplan_add_unit_test(twin_binary_test twin_binary_test.cc)
target_link_libraries(twin_binary_test PRIVATE armplan::twin)
target_compile_definitions(twin_binary_test PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ARMPLAN_TWIN_BINARY="$<TARGET_FILE:armplan-twin>")
add_dependencies(twin_binary_test armplan-twin)

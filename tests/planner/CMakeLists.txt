foreach(t kinematics_test arm_config_test servo_map_test ik_refinement_test
          calibration_test)
  armplan_add_unit_test(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE armplan::planner)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

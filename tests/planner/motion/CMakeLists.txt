foreach(t collision_world_test time_parameterization_test motion_planner_test
          trajectory_checks_test
          trajectory_optimizer_test)
  armplan_add_unit_test(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE armplan::motion)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

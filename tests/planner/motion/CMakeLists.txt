foreach(t collision_world_test time_parameterization_test motion_planner_test
          trajectory_checks_test
          trajectory_optimizer_test)
  armplan_add_unit_test(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE armplan::motion)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# The hard scene families of issue 19 and the OMPL reference planners (solvability oracle, the
# planning bench's fair baseline and path-quality reference), shared with tests/perf.
find_package(ompl REQUIRED)
add_library(armplan_hard_scenes STATIC hard_scenes.cc ompl_reference.cc)
target_include_directories(armplan_hard_scenes PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(armplan_hard_scenes SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(armplan_hard_scenes PUBLIC armplan::motion PRIVATE armplan_warnings ${OMPL_LIBRARIES})
armplan_add_unit_test(hard_scenes_test hard_scenes_test.cc)
target_link_libraries(hard_scenes_test PRIVATE armplan_hard_scenes)
target_compile_definitions(hard_scenes_test PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The closed-form box distances (planner and reference model) against FCL.
find_package(fcl REQUIRED)
armplan_add_unit_test(analytic_distance_test analytic_distance_test.cc)
target_link_libraries(analytic_distance_test PRIVATE armplan::motion fcl)

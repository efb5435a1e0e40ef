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

# The planner's collision model and the twin's MJCF from the one gripper description, compared
# through MuJoCo's own collision detection.
armplan_add_unit_test(gripper_geometry_test gripper_geometry_test.cc)
target_link_libraries(gripper_geometry_test PRIVATE armplan::twin armplan::collision
  ${MUJOCO_LIBRARY})
target_include_directories(gripper_geometry_test SYSTEM PRIVATE ${MUJOCO_INCLUDE_DIR})
target_compile_definitions(gripper_geometry_test PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Issue 15: how far the gripper may tilt from level gripping and lifting a tall cylinder
# (GrabOptions::grasp_tilt_tolerance_rad's figure, docs/GRAB.md "Beyond the level grasp").
armplan_add_unit_test(grasp_tilt_test grasp_tilt_test.cc)
target_link_libraries(grasp_tilt_test PRIVATE armplan::twin armplan_grab)
target_compile_definitions(grasp_tilt_test PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

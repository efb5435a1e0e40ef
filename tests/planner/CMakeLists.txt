foreach(t kinematics_test arm_config_test servo_map_test ik_refinement_test
          calibration_test tube_section_test)
  armplan_add_unit_test(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE armplan::planner)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# The URDF against outside parsers: urdfdom and KDL's URDF parser (Debian liburdfdom-dev,
# libkdl-parser-dev; their catkin CMake configs want ROS, so the libraries are found directly).
find_package(orocos_kdl REQUIRED)
find_library(ARMPLAN_KDL_PARSER_LIB kdl_parser REQUIRED)
find_library(ARMPLAN_URDFDOM_MODEL_LIB urdfdom_model REQUIRED)
armplan_add_unit_test(urdf_test urdf_test.cc)
target_include_directories(urdf_test PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(urdf_test PRIVATE armplan::planner ${ARMPLAN_KDL_PARSER_LIB}
                      ${ARMPLAN_URDFDOM_MODEL_LIB} ${orocos_kdl_LIBRARIES})
target_compile_definitions(urdf_test PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# armplan::planner - arm model, kinematics (and later motion, perception). No gRPC, no devices.
add_library(armplan_planner
  common/status.cc
  model/arm_model.cc
  model/arm_config.cc
  model/servo_map.cc
  kinematics/forward_kinematics.cc
  kinematics/analytic_ik.cc
  kinematics/ik_refinement.cc
  calibration/calibration.cc
)
add_library(armplan::planner ALIAS armplan_planner)
target_include_directories(armplan_planner PUBLIC ${PROJECT_SOURCE_DIR})
find_package(NLopt 2.7 REQUIRED CONFIG)
target_link_libraries(armplan_planner
  PUBLIC Eigen3::Eigen
  PRIVATE armplan_warnings yaml-cpp NLopt::nlopt)
add_subdirectory(perception)
add_subdirectory(collision)
add_subdirectory(motion)

# armplan::planner - arm model, kinematics (and later motion, perception). No gRPC, no devices.
add_library(armplan_planner
  common/status.cc
  model/arm_model.cc
  model/arm_config.cc
  model/servo_map.cc
  kinematics/forward_kinematics.cc
  kinematics/analytic_ik.cc
)
add_library(armplan::planner ALIAS armplan_planner)
target_include_directories(armplan_planner PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_planner
  PUBLIC Eigen3::Eigen
  PRIVATE armplan_warnings yaml-cpp)

add_subdirectory(collision)
add_subdirectory(motion)

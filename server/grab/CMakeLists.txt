# armplan::grab - trajectory executor and grab state machine: plain C++, no gRPC.
add_library(armplan_grab
  clock.cc
  executor.cc
  grab_config.cc
  grab_controller.cc
  grab_states.cc
  grab_target.cc
  jaw_fit.cc
  scan_obstacles.cc
  grip.cc
  grip_tuning.cc
  placement_check.cc
  arm_moves.cc
  arm_shadow.cc
  calibrate_auto.cc
  cycle_floor.cc
  target_lead.cc
)
add_library(armplan::grab ALIAS armplan_grab)
target_include_directories(armplan_grab PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_grab
  PUBLIC armplan::planner armplan::perception armplan::motion armplan::dynamixel armplan::hokuyo
  PRIVATE armplan_warnings)

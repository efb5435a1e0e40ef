# armplan::perception - LaserScan, the seed's detector and ours, tracking. No devices, no gRPC.
add_library(armplan_perception
  laser_scan.cc
  planar_scene.cc
  circle_fit.cc
  target_detector.cc
  seed_detector.cc
  target_tracker.cc
)
add_library(armplan::perception ALIAS armplan_perception)
target_include_directories(armplan_perception PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_perception
  PUBLIC armplan::planner Eigen3::Eigen
  PRIVATE armplan_warnings)

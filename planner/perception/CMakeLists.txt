# armplan::laser_scan - the LaserScan type and the planar scene a LIDAR sees: what the Hokuyo
# driver and its emulator need, with no kinematics.
add_library(armplan_laser_scan laser_scan.cc planar_scene.cc)
add_library(armplan::laser_scan ALIAS armplan_laser_scan)
target_include_directories(armplan_laser_scan PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_laser_scan PUBLIC armplan::common PRIVATE armplan_warnings)

# armplan::perception - the seed's detector and ours, tracking. No devices, no gRPC.
add_library(armplan_perception
  circle_fit.cc
  target_detector.cc
  seed_detector.cc
  target_tracker.cc
)
add_library(armplan::perception ALIAS armplan_perception)
target_link_libraries(armplan_perception
  PUBLIC armplan::planner armplan::laser_scan Eigen3::Eigen
  PRIVATE armplan_warnings)

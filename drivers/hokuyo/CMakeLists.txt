# armplan::hokuyo - SCIP 2.0 codec, UTM-30LX driver and emulator (no gRPC).
add_library(armplan_drivers_hokuyo
  scip.cc
  urg_driver.cc
  emulator.cc
  scene_file.cc
)
add_library(armplan::hokuyo ALIAS armplan_drivers_hokuyo)
target_include_directories(armplan_drivers_hokuyo PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_drivers_hokuyo
  PUBLIC armplan::laser_scan armplan::serial Threads::Threads
  PRIVATE armplan_warnings yaml-cpp util)

add_executable(armplan-lidar-emulator emulator_main.cc)
target_link_libraries(armplan-lidar-emulator PRIVATE armplan::hokuyo armplan_warnings)

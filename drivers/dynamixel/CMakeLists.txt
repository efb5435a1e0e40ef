# armplan::dynamixel - Dynamixel Protocol 1.0/2.0 driver, AX-18A model, emulator, tools. No gRPC.
add_library(armplan_drivers_dynamixel
  protocol1.cc
  protocol2.cc
  bus.cc
  ax18a.cc
  arm_servos.cc
  bus_config.cc
  emulator.cc
)
add_library(armplan::dynamixel ALIAS armplan_drivers_dynamixel)
target_include_directories(armplan_drivers_dynamixel PUBLIC ${PROJECT_SOURCE_DIR})
# The arm model and its joint <-> tick mapping, not the planner.
target_link_libraries(armplan_drivers_dynamixel
  PUBLIC armplan::model armplan::serial Threads::Threads util
  PRIVATE armplan_warnings yaml-cpp)

add_executable(armplan-dxl-emulator tools/dxl_emulator_main.cc)
target_link_libraries(armplan-dxl-emulator PRIVATE armplan::dynamixel armplan_warnings)

add_executable(dxl tools/dxl_main.cc)
target_link_libraries(dxl PRIVATE armplan::dynamixel armplan_warnings)

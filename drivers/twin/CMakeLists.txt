# armplan::twin - the MuJoCo digital twin behind the Dynamixel and Hokuyo emulators (docs/TWIN.md).
# Debian's mujocoConfig.cmake (2.2.2) names /usr/include/libqhull_r/, which no package ships, so
# CMake refuses its imported target: find the header and library directly.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
add_library(armplan_drivers_twin
  mjcf.cc
  twin.cc
  twin_events.cc
  twin_devices.cc
  sim_world.cc
)
add_library(armplan::twin ALIAS armplan_drivers_twin)
target_include_directories(armplan_drivers_twin PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_drivers_twin
  PUBLIC armplan::dynamixel armplan::hokuyo Eigen3::Eigen
  PRIVATE armplan_warnings ${MUJOCO_LIBRARY})
target_include_directories(armplan_drivers_twin SYSTEM PRIVATE ${MUJOCO_INCLUDE_DIR})

add_executable(armplan-twin twin_main.cc)
target_link_libraries(armplan-twin PRIVATE armplan::twin armplan_warnings)

add_subdirectory(planner)
<<<<<<< HEAD
if(ARMPLAN_BUILD_SERVICE)
  add_subdirectory(integration)
endif()
=======
add_subdirectory(drivers/dynamixel)
>>>>>>> dxl
if(ARMPLAN_BUILD_BENCHMARKS)
  add_subdirectory(perf)
endif()

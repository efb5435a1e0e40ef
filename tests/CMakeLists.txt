add_subdirectory(planner)
if(ARMPLAN_BUILD_BENCHMARKS)
  add_subdirectory(perf)
endif()

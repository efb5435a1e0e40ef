# Benchmarks (docs/PERFORMANCE.md): run them all with scripts/bench.
find_package(benchmark REQUIRED)
add_library(armplan_bench_metrics STATIC bench_metrics.cc)
target_include_directories(armplan_bench_metrics PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_bench_metrics PUBLIC benchmark::benchmark PRIVATE armplan_warnings)

# armplan_add_benchmark(name sources...): a binary named armplan_bench_<name> that scripts/bench
# finds and runs.
function(armplan_add_benchmark name)
  add_executable(armplan_bench_${name} ${ARGN})
  target_link_libraries(armplan_bench_${name} PRIVATE armplan_bench_metrics armplan_warnings)
endfunction()

# Motion planning against the OMPL-defaults baseline (docs/MOTION.md).
find_package(ompl REQUIRED)
find_package(fcl REQUIRED)
armplan_add_benchmark(plan plan_bench.cc plan_hard_bench.cc)
target_include_directories(armplan_bench_plan SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(armplan_bench_plan PRIVATE armplan::motion armplan_hard_scenes fcl ${OMPL_LIBRARIES})
target_compile_definitions(armplan_bench_plan PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# orocos KDL is the same-run baseline of the IK benchmarks.
find_package(orocos_kdl REQUIRED)

# NLopt refinement vs orocos KDL NR_JL (issue 3).
armplan_add_benchmark(refine refine_bench.cc refine_constrained_bench.cc)
target_include_directories(armplan_bench_refine PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(armplan_bench_refine PRIVATE armplan::planner ${orocos_kdl_LIBRARIES})
target_compile_definitions(armplan_bench_refine PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Analytic IK vs KDL LMA, and ComputeIk through gRPC (issue 2).
if(ARMPLAN_BUILD_SERVICE)
  armplan_add_benchmark(ik ik_bench.cc)
  target_include_directories(armplan_bench_ik PRIVATE ${orocos_kdl_INCLUDE_DIRS})
  target_link_libraries(armplan_bench_ik PRIVATE armplan::service ${orocos_kdl_LIBRARIES})
  target_compile_definitions(armplan_bench_ik PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# Dynamixel control cycle on the baud-timed emulator (issue 5).
armplan_add_benchmark(dxl dxl_bench.cc)
target_link_libraries(armplan_bench_dxl PRIVATE armplan::dynamixel)

# Perception on synthetic scans, ours vs the seed's method (issue 6).
armplan_add_benchmark(perception perception_bench.cc)
target_link_libraries(armplan_bench_perception PRIVATE armplan::perception)
target_compile_definitions(armplan_bench_perception PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# MuJoCo twin, simulated seconds per wall second (issue 7).
armplan_add_benchmark(twin twin_bench.cc)
target_link_libraries(armplan_bench_twin PRIVATE armplan::twin)
target_compile_definitions(armplan_bench_twin PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Executor cycle, Stop latency and lockstep grab speed (issue 8).
armplan_add_benchmark(grab grab_bench.cc)
target_link_libraries(armplan_bench_grab PRIVATE armplan::grab)
target_compile_definitions(armplan_bench_grab PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

if(ARMPLAN_BUILD_SERVICE)
  # A benchmark that starts armplan-server processes and talks to them (server_process.h).
  function(armplan_add_server_benchmark name)
    armplan_add_benchmark(${name} ${ARGN})
    target_link_libraries(armplan_bench_${name} PRIVATE armplan::common armplan::proto gRPC::grpc++
                          Threads::Threads)
    target_compile_definitions(armplan_bench_${name} PRIVATE
                               ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                               ARMPLAN_SERVER_BIN="$<TARGET_FILE:armplan-server>")
    add_dependencies(armplan_bench_${name} armplan-server)
  endfunction()
  # Load and soak: 64 clients, mixed calls, server RSS (issue 9).
  armplan_add_server_benchmark(load load_bench.cc)
  # The live view's cost on the control loop: 4 Foxglove clients (issue 18, docs/VIEW.md).
  armplan_add_benchmark(view view_bench.cc)
  target_link_libraries(armplan_bench_view PRIVATE armplan::view armplan::foxglove armplan::grab)
  target_compile_definitions(armplan_bench_view PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Fault campaign: faults injected during grabs on armplan-server --sim (issue 9, docs/FAULTS.md).
  armplan_add_server_benchmark(faults fault_campaign.cc)
endif()

# Grab campaign in the twin, in families: lockstep, and a fifth through armplan-server --sim
# (issues 8 and 15, docs/GRAB.md).
if(ARMPLAN_BUILD_SERVICE)
  armplan_add_server_benchmark(grab_campaign grab_campaign.cc)
  target_link_libraries(armplan_bench_grab_campaign PRIVATE armplan::grab armplan::twin)
endif()

# Self-calibration against perturbed twins (issue 17, docs/CALIBRATION.md): a Python bench that
# drives real `armplan-server --sim --sim-arm` processes through the client (needs the server and
# the Python stubs of this build tree); copied here so that scripts/bench finds it by its name.
configure_file(calib_auto_bench.py ${CMAKE_CURRENT_BINARY_DIR}/armplan_bench_calib_auto COPYONLY)

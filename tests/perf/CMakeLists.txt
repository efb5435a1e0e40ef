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

armplan_add_benchmark(perception perception_bench.cc)
target_link_libraries(armplan_bench_perception PRIVATE armplan::perception)
target_compile_definitions(armplan_bench_perception PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

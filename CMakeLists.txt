# armplan: planner-and-control service for a LIDAR-guided CrustCrawler AX-18A arm.
cmake_minimum_required(VERSION 3.22)
project(armplan VERSION 0.2.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ARMPLAN_WERROR "Treat compiler warnings as errors" OFF)
set(ARMPLAN_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
option(ARMPLAN_BUILD_SERVICE "Build the gRPC service, clients and their tests" ON)
option(ARMPLAN_BUILD_BENCHMARKS "Build the benchmarks under tests/perf" ON)
# The MuJoCo digital twin (drivers/twin/, armplan-server --sim) and everything that needs it: OFF
# builds the service for a robot without MuJoCo.
option(ARMPLAN_WITH_TWIN "Build the MuJoCo twin and the server's --sim mode" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Warnings for the project's own targets (not for generated code).
add_library(armplan_warnings INTERFACE)
target_compile_options(armplan_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${ARMPLAN_WERROR}>:-Werror>)

if(ARMPLAN_SANITIZE)
  add_compile_options(-fsanitize=${ARMPLAN_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${ARMPLAN_SANITIZE})
endif()
if(ARMPLAN_SANITIZE MATCHES "address")
  # Under ASan Eigen switches to its hand-made aligned allocator (Eigen/src/Core/util/Memory.h),
  # while OMPL, built without ASan, allocates with plain malloc: the template instances the two
  # share (JacobiSVD in ProjectionMatrix::ComputeRandom) then free each other's blocks ("bad-free"
  # in MotionPlanner::Create). glibc's malloc is 16-byte aligned on x86-64, all Eigen needs here.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

enable_testing()
include(GoogleTest)

# Every unit-test executable joins this target so sanitizer builds can build just them.
add_custom_target(armplan_unit_tests)
# armplan_add_unit_test(name sources... [LABELS extra...]): a gtest binary whose cases are labelled
# "unit"; with extra labels (e.g. "concurrency", which the TSan job runs) the whole binary is also
# one test named <name>_all under those labels.
function(armplan_add_unit_test name)
  cmake_parse_arguments(ARG "" "" "LABELS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE armplan_warnings GTest::gtest GTest::gtest_main)
  # No ctest kill at its default 1500 s: under ASan the hard-scene checks run that long.
  gtest_discover_tests(${name} PROPERTIES LABELS unit TIMEOUT 3600 DISCOVERY_TIMEOUT 60)
  if(ARG_LABELS)
    add_test(NAME ${name}_all COMMAND ${name})
    set_tests_properties(${name}_all PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT 600)
  endif()
  add_dependencies(armplan_unit_tests ${name})
endfunction()

add_subdirectory(common)
add_subdirectory(planner)
add_subdirectory(drivers)
# The executor and grab state machine are plain C++ (no gRPC): built and unit-tested without the
# service too, so the sanitizer build covers them.
add_subdirectory(server/grab)
if(ARMPLAN_BUILD_SERVICE)
  find_package(Protobuf REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(clients)
endif()
add_subdirectory(tests)

# armplan::service - the gRPC service (the only module that knows gRPC) and armplan-server.
add_library(armplan_service
  rpc/status_mapping.cc
  rpc/auth.cc
  rpc/limits.cc
  rpc/arm_planner_service.cc
  rpc/server.cc
  rpc/motion_rpcs.cc
  rpc/sim_rpcs.cc
)
add_library(armplan::service ALIAS armplan_service)
target_include_directories(armplan_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_service
  PUBLIC armplan::planner armplan::perception armplan::motion armplan::hokuyo armplan::grab armplan::twin armplan::proto gRPC::grpc++ gRPC::grpc++_reflection
  PRIVATE armplan_warnings)

add_executable(armplan-server main.cc)
target_compile_definitions(armplan-server PRIVATE ARMPLAN_VERSION="${PROJECT_VERSION}"
  ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(armplan-server PRIVATE armplan::service armplan_warnings Threads::Threads)

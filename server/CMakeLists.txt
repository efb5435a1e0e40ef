# armplan::service - the gRPC service (the only module that knows gRPC) and armplan-server. The
# service links no simulator: the MuJoCo twin reaches it only through SimControl
# (server/sim_control.h), wired in by armplan-server when ARMPLAN_WITH_TWIN is on.
# The flight recorder (--record, Record): the MCAP writer and the recorder.
add_subdirectory(record)

add_library(armplan_service
  rpc/status_mapping.cc
  rpc/request_checks.cc
  rpc/conversions.cc
  rpc/auth.cc
  rpc/limits.cc
  rpc/arm_planner_service.cc
  rpc/kinematics_rpcs.cc
  rpc/perception_rpcs.cc
  rpc/motion_rpcs.cc
  rpc/grab_rpcs.cc
  rpc/grip_rpcs.cc
  rpc/move_requests.cc
  rpc/move_rpcs.cc
  rpc/calibrate_auto_rpc.cc
  rpc/sim_rpcs.cc
  rpc/record_rpcs.cc
  rpc/rpc_recording.cc
  rpc/description_rpcs.cc
  rpc/view_rpcs.cc
  rpc/server.cc
)
add_library(armplan::service ALIAS armplan_service)
target_include_directories(armplan_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_service
  PUBLIC armplan::planner armplan::perception armplan::motion armplan::hokuyo armplan::grab
         armplan::view armplan::record armplan::proto gRPC::grpc++ gRPC::grpc++_reflection
  PRIVATE armplan_warnings)

# armplan::view - the telemetry hub the service publishes into (server/view/).
add_subdirectory(view)

# armplan::page - the page armplan-server --http serves (server/page/, docs/VIEW.md): its HTTP
# server (cpp-httplib, Debian's shared build: its flags come from pkg-config) and the files in
# server/page/www, installed with the npm packages the page imports.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(armplan_page page/page_server.cc page/page_actions.cc page/page_events.cc)
add_library(armplan::page ALIAS armplan_page)
target_include_directories(armplan_page PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_page
  PUBLIC armplan::proto gRPC::grpc++
  PRIVATE armplan::view armplan_warnings PkgConfig::CPP_HTTPLIB Threads::Threads)
install(DIRECTORY page/www/ DESTINATION share/armplan/www)
set(ARMPLAN_NODE_MODULES ${PROJECT_SOURCE_DIR}/scripts/node/node_modules)
install(DIRECTORY ${ARMPLAN_NODE_MODULES}/three/build ${ARMPLAN_NODE_MODULES}/three/examples
        DESTINATION share/armplan/vendor/three OPTIONAL)
install(FILES ${ARMPLAN_NODE_MODULES}/three/package.json ${ARMPLAN_NODE_MODULES}/three/LICENSE
        DESTINATION share/armplan/vendor/three OPTIONAL)
install(DIRECTORY ${ARMPLAN_NODE_MODULES}/urdf-loader/src
        DESTINATION share/armplan/vendor/urdf-loader OPTIONAL)
install(FILES ${ARMPLAN_NODE_MODULES}/urdf-loader/package.json DESTINATION share/armplan/vendor/urdf-loader OPTIONAL)

add_executable(armplan-server main.cc)
target_compile_definitions(armplan-server PRIVATE ARMPLAN_VERSION="${PROJECT_VERSION}"
  ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ARMPLAN_WITH_TWIN=$<BOOL:${ARMPLAN_WITH_TWIN}>)
target_link_libraries(armplan-server PRIVATE armplan::service armplan::page armplan::foxglove
                      armplan_warnings Threads::Threads)
install(TARGETS armplan-server RUNTIME DESTINATION bin)

if(ARMPLAN_WITH_TWIN)
  # armplan::twin_sim_control - the twin behind SimControl, for armplan-server --sim.
  add_library(armplan_twin_sim_control sim/twin_sim_control.cc)
  add_library(armplan::twin_sim_control ALIAS armplan_twin_sim_control)
  target_link_libraries(armplan_twin_sim_control
    PUBLIC armplan::service armplan::twin
    PRIVATE armplan_warnings)
  target_link_libraries(armplan-server PRIVATE armplan::twin_sim_control)
endif()

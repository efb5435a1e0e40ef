# armplan::record - the flight recorder: an MCAP writer of our own and the recorder that feeds it
# the telemetry hub's channels and the RPC records (no gRPC here).
add_library(armplan_record mcap_writer.cc flight_recorder.cc)
add_library(armplan::record ALIAS armplan_record)
target_include_directories(armplan_record PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_record PUBLIC armplan::common armplan::view Threads::Threads
  PRIVATE armplan_warnings)

# armplan::record - the flight recorder: an MCAP writer of our own (no gRPC, no hub).
add_library(armplan_record mcap_writer.cc)
add_library(armplan::record ALIAS armplan_record)
target_include_directories(armplan_record PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_record PUBLIC armplan::common PRIVATE armplan_warnings)

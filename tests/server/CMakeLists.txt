# The service's own pieces (limits, token checks) and an in-process server hit from many threads:
# labelled "concurrency" for the ThreadSanitizer job.
armplan_add_unit_test(server_test server_test.cc LABELS concurrency)
target_link_libraries(server_test PRIVATE armplan::service)
target_compile_definitions(server_test PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The telemetry hub (server/view/): fan-out, bounded queues, many threads at once.
armplan_add_unit_test(view_hub_test view/hub_test.cc LABELS concurrency)
target_link_libraries(view_hub_test PRIVATE armplan::view)
armplan_add_unit_test(view_messages_test view/messages_test.cc)
target_link_libraries(view_messages_test PRIVATE armplan::view)
target_compile_definitions(view_messages_test PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The Foxglove protocol's encoding, and a live server with a client that never reads.
armplan_add_unit_test(foxglove_test view/foxglove_protocol_test.cc view/foxglove_server_test.cc
                      LABELS concurrency)
target_link_libraries(foxglove_test PRIVATE armplan::foxglove)

# The MCAP writer against foxglove/mcap's conformance files and a reader of our own; the recorder
# with a real hub and publishers on other threads (labelled "concurrency" for the TSan job).
armplan_add_unit_test(mcap_writer_test mcap_writer_test.cc)
target_link_libraries(mcap_writer_test PRIVATE armplan::record)
armplan_add_unit_test(flight_recorder_test flight_recorder_test.cc LABELS concurrency)
target_link_libraries(flight_recorder_test PRIVATE armplan::record)

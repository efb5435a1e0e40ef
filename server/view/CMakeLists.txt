# armplan::view - the telemetry hub (channels, fan-out through bounded per-subscriber queues) and
# the JSON messages of the standard channels. No gRPC: the service publishes into it; the
# Foxglove server, the MCAP recorder and the page subscribe.
find_package(nlohmann_json 3 REQUIRED)
add_library(armplan_view
  hub.cc
  schemas.cc
  channels.cc
)
add_library(armplan::view ALIAS armplan_view)
target_include_directories(armplan_view PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_view
  PUBLIC armplan::common Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json armplan_warnings)

# armplan::view - the telemetry hub (channels, fan-out through bounded per-subscriber queues) and
# the JSON messages of the standard channels and their producer. No gRPC: the service publishes into it; the
# Foxglove server, the MCAP recorder and the page subscribe.
find_package(nlohmann_json 3 REQUIRED)
add_library(armplan_view
  hub.cc
  schemas.cc
  channels.cc
  messages.cc
  arm_publisher.cc
)
add_library(armplan::view ALIAS armplan_view)
target_include_directories(armplan_view PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_view
  PUBLIC armplan::common armplan::planner armplan::perception armplan::motion armplan::grab
         Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json armplan_warnings)

# armplan::foxglove - the Foxglove WebSocket protocol server over the hub (websocketpp on
# Boost.Asio, OpenSSL for wss://). Shares the token and bind policy with gRPC (server/rpc/).
find_package(websocketpp REQUIRED)
find_package(Boost REQUIRED COMPONENTS system)
find_package(OpenSSL REQUIRED)
# The protocol's messages and the upgrade's token check (C++20, no websocketpp).
add_library(armplan_foxglove_protocol STATIC foxglove_protocol.cc)
target_include_directories(armplan_foxglove_protocol PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_foxglove_protocol
  PUBLIC armplan::view
  PRIVATE armplan::service nlohmann_json::nlohmann_json armplan_warnings)
# websocketpp 0.8.2's headers are not C++20 (template-ids on constructors): the transport is
# its own C++17 library, and no other file includes them.
add_library(armplan_foxglove_transport STATIC internal/foxglove_transport.cc)
set_target_properties(armplan_foxglove_transport PROPERTIES CXX_STANDARD 17)
target_include_directories(armplan_foxglove_transport PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_foxglove_transport
  PUBLIC armplan::common armplan_foxglove_protocol Threads::Threads
  PRIVATE websocketpp::websocketpp Boost::system OpenSSL::SSL OpenSSL::Crypto
          nlohmann_json::nlohmann_json armplan_warnings)
add_library(armplan_foxglove foxglove_server.cc)
add_library(armplan::foxglove ALIAS armplan_foxglove)
target_include_directories(armplan_foxglove PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_foxglove
  PUBLIC armplan::view armplan_foxglove_protocol
  PRIVATE armplan_foxglove_transport armplan::service armplan_warnings)

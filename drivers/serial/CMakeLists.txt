# armplan::serial - the one raw serial port both device drivers use (termios2, ppoll). No gRPC.
add_library(armplan_drivers_serial port.cc)
add_library(armplan::serial ALIAS armplan_drivers_serial)
target_include_directories(armplan_drivers_serial PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_drivers_serial PUBLIC armplan::common PRIVATE armplan_warnings)

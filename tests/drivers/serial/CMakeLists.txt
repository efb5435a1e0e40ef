# The serial port itself over real pseudo-terminals: bytes, timeouts, hang-up, reopen, line rates.
armplan_add_unit_test(port_test port_test.cc line_rate_probe.cc)
target_link_libraries(port_test PRIVATE armplan::serial util)

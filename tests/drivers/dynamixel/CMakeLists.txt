# Dynamixel driver tests: vendor vectors, parser properties, driver <-> emulator over real ptys.
foreach(t protocol1_test protocol2_test ax18a_test serial_port_test bus_emulator_test
          arm_servos_test tools_test bus_config_test)
  armplan_add_unit_test(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE armplan::dynamixel util)
endforeach()
foreach(t arm_servos_test bus_config_test)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
target_compile_definitions(tools_test PRIVATE DXL_BINARY="$<TARGET_FILE:dxl>"
                           DXL_EMULATOR_BINARY="$<TARGET_FILE:armplan-dxl-emulator>")
add_dependencies(tools_test dxl armplan-dxl-emulator)

# libFuzzer target for the status-packet parser (clang only). The ctest entry runs a bounded
# number of executions over the seed corpus; run the binary by hand for longer.
if(CMAKE_CXX_COMPILER_ID MATCHES Clang)
  # The parser is compiled into the target itself so libFuzzer sees its coverage.
  add_executable(dxl_status_fuzz ${PROJECT_SOURCE_DIR}/tests/fuzz/dxl_status_fuzz.cc
                                 ${PROJECT_SOURCE_DIR}/drivers/dynamixel/protocol1.cc)
  target_include_directories(dxl_status_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(dxl_status_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(dxl_status_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(dxl_status_fuzz PRIVATE armplan_warnings)
  # New inputs go to the build tree; the seed corpus in the source tree is only read.
  set(work_corpus ${CMAKE_CURRENT_BINARY_DIR}/dxl_status_corpus)
  file(MAKE_DIRECTORY ${work_corpus})
  add_test(NAME dxl_status_fuzz
           COMMAND dxl_status_fuzz -runs=200000 -max_len=600 ${work_corpus}
                   ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/dxl_status)
  set_tests_properties(dxl_status_fuzz PROPERTIES LABELS fuzz TIMEOUT 300)
endif()

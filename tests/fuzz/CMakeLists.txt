# libFuzzer targets: clang only (-fsanitize=fuzzer). The codec is compiled into the target so
# libFuzzer's coverage instrumentation sees it.
if(CMAKE_CXX_COMPILER_ID MATCHES Clang)
  add_executable(armplan_fuzz_scip_reply
    scip_reply_fuzz.cc
    ${PROJECT_SOURCE_DIR}/drivers/hokuyo/scip.cc
    ${PROJECT_SOURCE_DIR}/planner/common/status.cc)
  target_include_directories(armplan_fuzz_scip_reply PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(armplan_fuzz_scip_reply PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(armplan_fuzz_scip_reply PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(armplan_fuzz_scip_reply PRIVATE armplan_warnings)
endif()

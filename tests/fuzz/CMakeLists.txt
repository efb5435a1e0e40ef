# libFuzzer targets (clang only: -fsanitize=fuzzer). Each compiles the code under test into the
# target itself so that libFuzzer's coverage instrumentation sees it. The ctest entry (label
# `fuzz`) runs a bounded number of executions over the seed corpus in tests/fuzz/corpus/NAME;
# new inputs go to the build tree. Run a binary by hand for longer.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES Clang)
  return()
endif()

# armplan_add_fuzzer(name runs sources... [LIBS libraries...])
function(armplan_add_fuzzer name runs)
  cmake_parse_arguments(PARSE_ARGV 2 arg "" "" "LIBS")
  add_executable(armplan_fuzz_${name} ${arg_UNPARSED_ARGUMENTS}
                 ${PROJECT_SOURCE_DIR}/common/status.cc ${PROJECT_SOURCE_DIR}/common/str_format.cc)
  target_include_directories(armplan_fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(armplan_fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(armplan_fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(armplan_fuzz_${name} PRIVATE armplan_warnings ${arg_LIBS})
  set(work_corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
  file(MAKE_DIRECTORY ${work_corpus})
  add_test(NAME fuzz_${name}
           COMMAND armplan_fuzz_${name} -runs=${runs} -max_len=4096 ${work_corpus}
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 300)
endfunction()

armplan_add_fuzzer(dxl_status 200000 dxl_status_fuzz.cc ${PROJECT_SOURCE_DIR}/drivers/dynamixel/protocol1.cc)
armplan_add_fuzzer(scip_reply 200000 scip_reply_fuzz.cc ${PROJECT_SOURCE_DIR}/drivers/hokuyo/scip.cc)
armplan_add_fuzzer(dxl2_packet 200000 dxl2_packet_fuzz.cc
                   ${PROJECT_SOURCE_DIR}/drivers/dynamixel/protocol2.cc)
armplan_add_fuzzer(arm_config 20000 arm_config_fuzz.cc
                   ${PROJECT_SOURCE_DIR}/planner/model/arm_config.cc
                   ${PROJECT_SOURCE_DIR}/planner/model/arm_model.cc
                   LIBS yaml-cpp Eigen3::Eigen)

# Each RPC's request validation: protobuf bytes into the handler's core. The service and the
# libraries under it are instrumented when the fuzz build sets ARMPLAN_SANITIZE to
# fuzzer-no-link,address,undefined (.ci/run, scripts/fuzz); runs are few per CI test because a
# served call does real IK, planning or fitting.
if(TARGET armplan::service)
  foreach(rpc ComputeFk ComputeIk ComputeIkBatch ComputeIkPacked Calibrate DetectTargets
              PlanMotion CheckState MoveToJoints MoveToPoint ExecuteTrajectory)
    armplan_add_fuzzer(rpc_${rpc} 5000 rpc_request_fuzz.cc LIBS armplan::service)
    target_compile_definitions(armplan_fuzz_rpc_${rpc} PRIVATE ARMPLAN_FUZZ_RPC=${rpc}
                               ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/corpus/rpc_${rpc})
  endforeach()
endif()

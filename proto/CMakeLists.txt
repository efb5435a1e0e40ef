# armplan::proto - the public API (package armplan.v1): C++ library and Python stubs.

set(ARMPLAN_PROTOS armplan/v1/arm_planner.proto)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR})
set(gen_srcs)
foreach(proto ${ARMPLAN_PROTOS})
  get_filename_component(dir ${proto} DIRECTORY)
  get_filename_component(stem ${proto} NAME_WE)
  set(out ${gen_dir}/${dir}/${stem}.pb.cc ${gen_dir}/${dir}/${stem}.pb.h
          ${gen_dir}/${dir}/${stem}.grpc.pb.cc ${gen_dir}/${dir}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${Protobuf_PROTOC_EXECUTABLE}
      -I ${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${gen_dir} --grpc_out=${gen_dir}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
      ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    COMMENT "protoc (C++) ${proto}")
  list(APPEND gen_srcs ${out})
endforeach()

add_library(armplan_proto ${gen_srcs})
add_library(armplan::proto ALIAS armplan_proto)
target_include_directories(armplan_proto PUBLIC ${gen_dir})
target_link_libraries(armplan_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)

# Python stubs for clients/python (run by /usr/bin/python3). Debian's grpc-tools is too old, so
# protoc runs with Debian's grpc_python_plugin. The standard health and reflection protos come
# from Debian's grpc-proto package; they are generated under armplan/_std with their
# grpc/ prefix stripped so that they cannot shadow the real `grpc` Python package.
set(py_root ${PROJECT_SOURCE_DIR}/clients/python)
set(std_root ${py_root}/armplan/_std)
set(GRPC_PROTO_DIR /usr/share/grpc-proto/grpc CACHE PATH "Debian grpc-proto: health and reflection")
find_program(GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
set(py_outputs
  ${py_root}/armplan/v1/arm_planner_pb2.py ${py_root}/armplan/v1/arm_planner_pb2_grpc.py
  ${std_root}/health/v1/health_pb2.py ${std_root}/health/v1/health_pb2_grpc.py
  ${std_root}/reflection/v1alpha/reflection_pb2.py
  ${std_root}/reflection/v1alpha/reflection_pb2_grpc.py)
add_custom_command(
  OUTPUT ${py_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${std_root}
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} -I ${CMAKE_CURRENT_SOURCE_DIR}
    --python_out=${py_root} --pyi_out=${py_root} --grpc_python_out=${py_root}
    --plugin=protoc-gen-grpc_python=${GRPC_PYTHON_PLUGIN}
    ${CMAKE_CURRENT_SOURCE_DIR}/armplan/v1/arm_planner.proto
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} -I ${GRPC_PROTO_DIR}
    --python_out=${std_root} --pyi_out=${std_root} --grpc_python_out=${std_root}
    --plugin=protoc-gen-grpc_python=${GRPC_PYTHON_PLUGIN}
    ${GRPC_PROTO_DIR}/health/v1/health.proto ${GRPC_PROTO_DIR}/reflection/v1alpha/reflection.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/armplan/v1/arm_planner.proto
  COMMENT "protoc (Python) armplan.v1, grpc.health.v1, grpc.reflection.v1alpha")
add_custom_target(armplan_python_stubs ALL DEPENDS ${py_outputs})

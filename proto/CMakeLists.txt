# armplan::proto: the public API (armplan.v1) as a C++ library; clients/ makes the Python stubs.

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

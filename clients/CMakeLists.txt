# Python client (package armplan, CLI armctl): its protoc stubs, generated into the build tree.
#
# The hand-written package stays in clients/python/armplan; the stubs go to
# <build>/clients/python/armplan/{v1,_std}, a second portion of the same package that
# armplan/__init__.py joins (pkgutil.extend_path). clients/python/armctl, tests/integration and
# clients/python/setup.py (pip install -e) look for them there. Debian's grpc-tools is too old,
# so protoc runs with Debian's grpc_python_plugin.
set(ARMPLAN_PYTHON_STUBS_DIR ${CMAKE_CURRENT_BINARY_DIR}/python)
set(ARMPLAN_PYTHON_STUBS_DIR ${ARMPLAN_PYTHON_STUBS_DIR} PARENT_SCOPE)  # for tests/integration
set(GRPC_PROTO_DIR /usr/share/grpc-proto/grpc CACHE PATH "Debian grpc-proto: health and reflection")
find_program(GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)

# Builds before the move wrote the stubs into the source tree, where they would shadow these.
foreach(stale v1 _std)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/armplan/${stale})
    message(STATUS "removing the stale generated clients/python/armplan/${stale}")
    file(REMOVE_RECURSE ${CMAKE_CURRENT_SOURCE_DIR}/python/armplan/${stale})
  endif()
endforeach()

set(py_pkg ${ARMPLAN_PYTHON_STUBS_DIR}/armplan)
# The standard health and reflection protos become armplan._std.* (protoc's VIRTUAL=DISK
# include path) so that they import each other inside the package and cannot shadow the real
# `grpc` package; their proto package stays grpc.health.v1 / grpc.reflection.v1alpha.
set(py_dirs ${py_pkg}/v1 ${py_pkg}/_std ${py_pkg}/_std/health ${py_pkg}/_std/health/v1
            ${py_pkg}/_std/reflection ${py_pkg}/_std/reflection/v1alpha)
set(py_inits)
foreach(dir ${py_dirs})
  list(APPEND py_inits ${dir}/__init__.py)
endforeach()
set(py_outputs
  ${py_pkg}/v1/arm_planner_pb2.py ${py_pkg}/v1/arm_planner_pb2_grpc.py
  ${py_pkg}/_std/health/v1/health_pb2.py ${py_pkg}/_std/health/v1/health_pb2_grpc.py
  ${py_pkg}/_std/reflection/v1alpha/reflection_pb2.py
  ${py_pkg}/_std/reflection/v1alpha/reflection_pb2_grpc.py
  ${py_inits})
set(protoc_python ${Protobuf_PROTOC_EXECUTABLE}
  --python_out=${ARMPLAN_PYTHON_STUBS_DIR} --pyi_out=${ARMPLAN_PYTHON_STUBS_DIR}
  --grpc_python_out=${ARMPLAN_PYTHON_STUBS_DIR}
  --plugin=protoc-gen-grpc_python=${GRPC_PYTHON_PLUGIN})
add_custom_command(
  OUTPUT ${py_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${py_dirs}
  COMMAND ${protoc_python} -I ${PROJECT_SOURCE_DIR}/proto
    ${PROJECT_SOURCE_DIR}/proto/armplan/v1/arm_planner.proto
  COMMAND ${protoc_python} -I armplan/_std=${GRPC_PROTO_DIR}
    ${GRPC_PROTO_DIR}/health/v1/health.proto ${GRPC_PROTO_DIR}/reflection/v1alpha/reflection.proto
  COMMAND ${CMAKE_COMMAND} -E touch ${py_inits}
  DEPENDS ${PROJECT_SOURCE_DIR}/proto/armplan/v1/arm_planner.proto
  COMMENT "protoc (Python) armplan.v1, grpc.health.v1, grpc.reflection.v1alpha")
add_custom_target(armplan_python_stubs ALL DEPENDS ${py_outputs})

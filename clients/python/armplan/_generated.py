"""The protoc-generated modules, which the CMake build writes into its own tree (target
armplan_python_stubs, <build>/clients/python/armplan), with a clear message when they are missing."""
try:
    from armplan.v1 import arm_planner_pb2 as pb
    from armplan.v1 import arm_planner_pb2_grpc as pb_grpc
    from armplan._std.health.v1 import health_pb2, health_pb2_grpc
    from armplan._std.reflection.v1alpha import reflection_pb2, reflection_pb2_grpc
except ImportError as e:  # pragma: no cover - only without a build
    raise ImportError(
        f"armplan Python stubs are missing ({e}); build them with "
        "'cmake --build build --target armplan_python_stubs' (scripts/build does this) and put "
        "build/clients/python on PYTHONPATH (clients/python/armctl does)") from e

__all__ = ["pb", "pb_grpc", "health_pb2", "health_pb2_grpc", "reflection_pb2",
           "reflection_pb2_grpc"]

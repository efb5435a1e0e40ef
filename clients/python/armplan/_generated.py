"""Imports the protoc-generated modules, with a clear message when the build has not made them yet."""
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
_STD = os.path.join(_HERE, "_std")

try:
    from armplan.v1 import arm_planner_pb2 as pb  # noqa: F401
    from armplan.v1 import arm_planner_pb2_grpc as pb_grpc  # noqa: F401
    # health/reflection were generated with their grpc/ prefix stripped (proto/CMakeLists.txt)
    # so they cannot shadow the grpc package; they import each other as top-level modules.
    if _STD not in sys.path:
        sys.path.append(_STD)
    from health.v1 import health_pb2, health_pb2_grpc  # noqa: F401,E402
    from reflection.v1alpha import reflection_pb2, reflection_pb2_grpc  # noqa: F401,E402
except ImportError as e:  # pragma: no cover - only without a build
    raise ImportError(
        f"armplan Python stubs are missing ({e}); build them with "
        "'cmake --build build --target armplan_python_stubs' (scripts/build does this)") from e

"""Python client for the armplan gRPC service (package armplan.v1).

    from armplan import ArmPlannerClient
    with ArmPlannerClient("127.0.0.1:50051") as arm:
        print(arm.health())
        res = arm.ik(0.25, 0.0, 0.0)

Runs under Debian's /usr/bin/python3 with python3-grpcio and python3-protobuf. The package has
two halves: this directory, and the protoc stubs (armplan.v1, armplan._std) that the CMake build
generates into <build>/clients/python/armplan (target armplan_python_stubs). With both
directories on PYTHONPATH they form one package; `pip install -e clients/python` maps both.
"""
import pkgutil

# Join every armplan/ directory on the path (the build tree's stubs) into this package.
__path__ = pkgutil.extend_path(__path__, __name__)

from armplan.client import ArmPlannerClient, ArmplanError  # noqa: E402

__all__ = ["ArmPlannerClient", "ArmplanError"]

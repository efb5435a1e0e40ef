"""Where the package's halves live: the hand-written armplan/ here, the protoc stubs (armplan.v1,
armplan._std) in the CMake build tree, ARMPLAN_PYTHON_STUBS_DIR (default build/clients/python at
the repository root, what `cmake --build build --target armplan_python_stubs` writes). An editable
install maps both directories, so a rebuilt proto needs no reinstall."""
import os
import pathlib

from setuptools import setup

HERE = pathlib.Path(__file__).resolve().parent
STUBS = pathlib.Path(os.environ.get("ARMPLAN_PYTHON_STUBS_DIR",
                                    HERE.parents[1] / "build" / "clients" / "python"))
# Each generated directory has an __init__.py (clients/CMakeLists.txt), so these are packages.
STUB_PACKAGES = ["armplan.v1", "armplan._std", "armplan._std.health", "armplan._std.health.v1",
                 "armplan._std.reflection", "armplan._std.reflection.v1alpha"]

if not (STUBS / "armplan" / "v1" / "arm_planner_pb2.py").is_file():
    raise SystemExit(f"armplan: expected the protoc stubs in {STUBS}/armplan, got none; build "
                     "them first (cmake --build build --target armplan_python_stubs) or set "
                     "ARMPLAN_PYTHON_STUBS_DIR to <build>/clients/python")

setup(
    packages=["armplan", *STUB_PACKAGES],
    # Only the two stub roots: setuptools finds the packages below them.
    package_dir={"armplan": "armplan",
                 "armplan.v1": os.path.relpath(STUBS / "armplan" / "v1", HERE),
                 "armplan._std": os.path.relpath(STUBS / "armplan" / "_std", HERE)},
    package_data={"armplan.v1": ["*.pyi"], "armplan._std.health.v1": ["*.pyi"],
                  "armplan._std.reflection.v1alpha": ["*.pyi"]},
)

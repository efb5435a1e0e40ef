"""The URDF from the outside: GetRobotDescription through `armctl urdf`, parsed by urdfdom's
check_urdf (Debian liburdfdom-tools), and the same text as the file the build writes for the
install (build/share/armplan/crustcrawler_ax18a.urdf). tests/planner/urdf_test.cc proves its
kinematics against ours with KDL's parser."""
import json
import pathlib
import shutil
import subprocess

import pytest

from conftest import SERVER_BIN

BUILD_URDF = (pathlib.Path(SERVER_BIN).resolve().parents[1] / "share" / "armplan" /
              "crustcrawler_ax18a.urdf")


def test_armctl_urdf_is_what_check_urdf_parses_and_what_the_build_installs(armctl, tmp_path):
    r = armctl("urdf")
    assert r.returncode == 0, r.stderr
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(r.stdout)
    assert shutil.which("check_urdf"), "check_urdf (liburdfdom-tools) is needed"
    check = subprocess.run(["check_urdf", str(urdf)], capture_output=True, text=True, timeout=30)
    assert check.returncode == 0, check.stdout + check.stderr
    assert "robot name is: crustcrawler_ax18a" in check.stdout, check.stdout
    assert "root Link: vehicle has 1 child(ren)" in check.stdout, check.stdout
    # The tree as check_urdf prints it: each link under its parent.
    tree = [line.strip() for line in check.stdout.splitlines() if line.strip().startswith("child(")]
    assert tree == ["child(1):  base", "child(1):  turntable", "child(1):  upper_arm",
                    "child(1):  forearm", "child(1):  gripper", "child(1):  left_finger",
                    "child(1):  left_finger_center", "child(2):  right_finger",
                    "child(1):  right_finger_center", "child(2):  lidar"], check.stdout
    assert BUILD_URDF.read_text() == r.stdout, f"{BUILD_URDF} differs from GetRobotDescription"


def test_armctl_urdf_json_names_the_api_joints(armctl):
    r = armctl("--json", "urdf")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["joint_names"] == ["base_yaw", "shoulder", "elbow", "wrist_roll", "gripper"]
    for name in d["joint_names"]:
        assert f'<joint name="{name}" type="revolute">' in d["urdf"], name
    assert '<mimic joint="gripper" multiplier="-1" offset="0"/>' in d["urdf"]


def test_check_urdf_refuses_a_broken_description(armctl, tmp_path):
    # The check can fail: the same text with the right finger's parent link gone.
    text = armctl("urdf").stdout.replace('<link name="gripper">', '<link name="gripper_missing">')
    bad = tmp_path / "bad.urdf"
    bad.write_text(text)
    check = subprocess.run(["check_urdf", str(bad)], capture_output=True, text=True, timeout=30)
    assert check.returncode != 0, check.stdout

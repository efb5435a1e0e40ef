"""Issue 15, "One gripper, one geometry": through a real `armplan-server --sim --scene FILE` and
the Python client, judged by the twin's truth (GetSimTruth). A cylinder too wide for the jaws, or
standing too close to another one for a finger to pass beside it, is refused before any motion
with its reason and numbers (OUT_OF_RANGE / FAILED_PRECONDITION, docs/API.md), and the arm does
not move; a 25 mm cylinder, wider than the old palm capsule allowed (16 mm), is grabbed and
placed upright.
"""
import math
import os
import tempfile

import pytest

from armplan import ArmPlannerClient, ArmplanError
from armplan._generated import pb
from test_grab_sim import SimServer, cylinder, run_grab

# LIDAR frame: the LIDAR is 0.10 m behind the arm's yaw axis (config/crustcrawler_ax18a.yaml),
# so x = 0.35 is 0.25 m in front of the arm. 20 deg left keeps the upper arm at neutral from
# shadowing the targets (config/scenes/sim_default.yaml).
SCENE = """frame: lidar
noise: {{sigma_m: 0.005, bias_m: 0.0, seed: 42, max_range_m: 30.0}}
cylinders:
{cylinders}
boxes: []
walls:
  - {{x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}}
"""


def scene_file(cylinders):
    """A scene YAML with these (x, y, radius) cylinders in the LIDAR frame; returns its path."""
    lines = "\n".join(f"  - {{x_m: {x}, y_m: {y}, radius_m: {r}}}" for x, y, r in cylinders)
    f = tempfile.NamedTemporaryFile("w", prefix="armplan_fit_", suffix=".yaml", delete=False)
    f.write(SCENE.format(cylinders=lines))
    f.close()
    return f.name


def start_homed(path, started):
    """A --sim server on the scene file at path and a homed client on it; (server, client, path)
    is appended to started for stop_all."""
    server = SimServer("--scene", path)
    client = ArmPlannerClient(server.address, timeout_s=10.0)
    started.append((server, client, path))
    client.home()
    return client


def stop_all(started):
    """Closes the clients, stops the servers (each must exit 0) and removes their scene files."""
    for server, client, path in started:
        client.close()
        code, log = server.stop()
        os.unlink(path)
        assert code == 0, log[-2000:]


@pytest.fixture
def sim_with():
    """sim_with([(x, y, r), ...]) -> a homed client on a --sim server with that scene."""
    started = []
    yield lambda cylinders: start_homed(scene_file(cylinders), started)
    stop_all(started)


def arm_joints(c):
    return list(c.sim_truth(events_after=2**63).joints_rad)


def assert_refused_and_still(c, code, words, **grab):
    before = arm_joints(c)
    with pytest.raises(ArmplanError) as e:
        run_grab(c, **grab)
    assert e.value.code == code, e.value
    for w in words:
        assert w in e.value.details, e.value.details
    after = arm_joints(c)
    assert max(abs(a - b) for a, b in zip(before, after)) < 0.01, (before, after)
    assert not any(ev.kind in ("pushed", "tipped", "grasped", "collision")
                   for ev in c.sim_truth().events), list(c.sim_truth().events)
    return e.value.details


def test_a_cylinder_too_wide_for_the_jaws_is_refused_before_any_motion(sim_with):
    # 40 mm radius: 80 + 20 mm clearance = 100 mm fits the jaws' 117 mm, but a level grasp would
    # put the cylinder into the palm (the widest that fits is about 33 mm radius).
    c = sim_with([(0.33, 0.12, 0.04)])
    details = assert_refused_and_still(c, "OUT_OF_RANGE", ["too wide for the jaws", "mm radius"],
                                       nearest=True, place_m=(0.22, -0.12, 0.0))
    assert "fits at most 33." in details, details
    # The same cylinder named by its position.
    assert_refused_and_still(c, "OUT_OF_RANGE", ["too wide for the jaws"],
                             point_m=(0.23, 0.12, 0.0), place_m=(0.22, -0.12, 0.0))


def test_a_cylinder_wider_than_the_jaws_open_is_refused_before_any_motion(sim_with):
    # 60 mm radius: 120 + 20 mm is more than the jaws open (117 mm); the scan itself says so.
    c = sim_with([(0.36, 0.13, 0.06)])
    assert_refused_and_still(c, "OUT_OF_RANGE", ["too wide", "the jaws open to 0.117 m"],
                             nearest=True, place_m=(0.22, -0.12, 0.0))


def test_no_room_for_a_finger_beside_the_target_is_refused_before_any_motion(sim_with):
    # Target 15 mm radius at 0.25 m, 20 deg left; a second 15 mm cylinder 40 mm to its side
    # (10 mm between them, across the approach): a finger at a 50 mm jaw opening sweeps out to
    # about 36 mm from the target's axis.
    t = (0.10 + 0.25 * math.cos(0.35), 0.25 * math.sin(0.35))
    side = (-math.sin(0.35), math.cos(0.35))
    other = (t[0] + 0.040 * side[0] + 0.003 * math.cos(0.35),
             t[1] + 0.040 * side[1] + 0.003 * math.sin(0.35))
    c = sim_with([(round(t[0], 4), round(t[1], 4), 0.015),
                  (round(other[0], 4), round(other[1], 4), 0.015)])
    assert_refused_and_still(c, "FAILED_PRECONDITION",
                             ["no room for a finger beside the target", "sweeps out to"],
                             nearest=True, place_m=(0.22, -0.12, 0.0))


def test_a_25_mm_cylinder_is_grabbed_and_placed_upright(sim_with):
    c = sim_with([(0.32, 0.12, 0.025)])
    events = run_grab(c, nearest=True, place_m=(0.22, -0.12, 0.0))
    final = events[-1]
    assert final.outcome == pb.GRAB_OUTCOME_SUCCEEDED, final.message
    truth = c.sim_truth()
    placed = cylinder(truth)
    assert math.hypot(placed.position.x_m - 0.22, placed.position.y_m + 0.12) < 0.02, placed
    assert not placed.tipped, placed
    assert not any(ev.kind == "tipped" for ev in truth.events), list(truth.events)

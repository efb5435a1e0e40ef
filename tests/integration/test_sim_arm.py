"""`armplan-server --sim --sim-arm FILE`: the twin is built from a second ("true") arm config
while the planner and the servo map keep --config. Judged by the twin's truth: its joint angles
differ from what the server reads back by the true arm's zero offsets, and the scene's cylinder
stands where the true LIDAR mount puts it, not where the nominal one would.
"""
import math
import subprocess

import pytest

import perturbed_arms as pa
from conftest import CONFIG, SERVER_BIN, wait_sim_s
from test_grab_sim import SimServer, cylinder
from armplan import ArmPlannerClient

# The scene's cylinder (config/scenes/sim_default.yaml), LIDAR frame [m].
SCENE_CYLINDER = (0.32, 0.12)
TICK = pa.RAD_PER_TICK


@pytest.fixture
def true_arm(tmp_path):
    doc = pa.load(CONFIG)
    pa.set_zero_offset(doc, "base_yaw", 7)     # +2.05 deg on servo 1
    pa.set_zero_offset(doc, "shoulder", -10)   # both servos of the pair, consistently
    pa.set_zero_offset(doc, "elbow", 9)
    doc["lidar_mount"]["x_m"] = -0.09          # 10 mm forward of the nominal -0.10
    doc["lidar_mount"]["yaw_rad"] = 0.03
    doc["geometry"]["upper_arm_m"] = 0.224
    path = tmp_path / "true_arm.yaml"
    pa.save(doc, path)
    return doc, str(path)


def readback(c):
    stream = c.watch(20.0)
    state = next(iter(stream))
    stream.cancel()
    return list(state.joints_rad)


def test_the_twin_follows_the_true_arm_and_the_server_the_nominal_one(true_arm):
    doc, path = true_arm
    server = SimServer("--sim-arm", path)
    try:
        with ArmPlannerClient(server.address, timeout_s=10.0) as c:
            # The server's model is the nominal one.
            m = c.model()
            assert abs(m.upper_arm_m - 0.22) < 1e-9, m.upper_arm_m
            c.home()
            goal = [0.3, 0.4, 0.9, 0.0]
            events = list(c.move_to_joints(goal))
            assert events[-1].final, events[-1]
            wait_sim_s(c, 1.0)  # at rest
            measured = readback(c)
            truth = list(c.sim_truth(events_after=2**63).joints_rad)
            # The same ticks stand for different angles: truth = read back + correction, to the
            # rounding of one tick (plus what the two reads moved apart at rest).
            for i, joint in enumerate(("base_yaw", "shoulder", "elbow")):
                expected = pa.true_angle_correction_rad(doc, joint)
                assert abs(expected) > 5 * TICK
                got = truth[i] - measured[i]
                assert abs(got - expected) < 1.5 * TICK, (joint, got, expected)
            # The standing cylinder: the twin put it through the true mount.
            cyl = cylinder(c.sim_truth())
            true_xy = pa.from_lidar(doc, SCENE_CYLINDER)
            nominal_xy = pa.from_lidar(pa.load(CONFIG), SCENE_CYLINDER)
            assert math.dist((cyl.position.x_m, cyl.position.y_m), true_xy) < 0.002, cyl.position
            assert math.dist(true_xy, nominal_xy) > 0.01
            # And the LIDAR sees it where the true arm's mount says (the scene file's place).
            d = c.detect()
            centres = [(t.center_sensor.x_m, t.center_sensor.y_m) for t in d.targets
                       if t.shape == "circle"]
            assert any(math.dist(p, SCENE_CYLINDER) < 0.01 for p in centres), centres
    finally:
        code, log = server.stop()
    assert code == 0, log[-2000:]
    assert "true arm " + path in log, log[-2000:]


def test_sim_arm_is_refused_without_sim_and_with_a_bad_file(tmp_path):
    r = subprocess.run([SERVER_BIN, "--config", CONFIG, "--sim-arm", CONFIG],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "expected --sim too" in r.stderr, r.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("geometry: {}\n")
    r = subprocess.run([SERVER_BIN, "--config", CONFIG, "--listen", "127.0.0.1:0", "--sim",
                        "--sim-arm", str(bad)], capture_output=True, text=True, timeout=30)
    assert r.returncode == 1 and "--sim-arm" in r.stderr, r.stderr

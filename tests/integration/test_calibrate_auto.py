"""CalibrateAuto's refusals against a perturbed twin (`--sim-arm`) started at the hand-off
pose (perturbed_arms.hand_off_scene) with nothing between the jaws: the jaws close on air, a
level-only pose set (refused with the reason), a
tube that never crosses the scan plane, a malformed request. Each leaves the arm's joints where
they were.

And the whole loop (test_calibrate_auto_calibrates_a_perturbed_twin_back): a perturbed twin
calibrated back, judged by the written config's parameters against the true arm and by a grab
with it afterwards, judged by the twin.
"""
import math

import pytest

import perturbed_arms as pa
from conftest import CONFIG
from test_grab_sim import SimServer
from armplan import ArmPlannerClient, ArmplanError


@pytest.fixture
def perturbed(tmp_path):
    doc = pa.perturbed(pa.load(CONFIG), seed=3)
    scene = tmp_path / "scene.yaml"
    pa.hand_off_scene(doc, scene)  # the twin starts at the hand-off pose
    empty = pa.load(scene)
    empty["cylinders"] = []  # and nothing is handed in
    pa.save(empty, scene)
    path = tmp_path / "true_arm.yaml"
    pa.save(doc, path)
    s = SimServer("--sim-arm", str(path), "--scene", str(scene))
    with ArmPlannerClient(s.address, timeout_s=20.0) as c:
        c.doc = doc
        yield c
    code, log = s.stop()
    assert code == 0, log[-2000:]


# The arm held where it was: the grip's hold re-commands the joints read back, and the servos'
# compliance under the arm's weight settles them lower each time (measured at the hand-off pose,
# reaching 0.33 m out: 0.06 rad on the shoulder pair over the close and the re-open; at neutral
# 0.016 rad). A move to a calibration pose changes the joints by 0.3 to 1 rad.
HELD_RAD = 0.1


def joints(c):
    return list(c.sim_truth(events_after=2**63).joints_rad)


def test_calibrate_auto_refuses_empty_jaws_and_bad_requests_without_moving(perturbed):
    c = perturbed
    before = joints(c)
    # The tube the hand-off would have given: standing on the ground, the jaws at its height.
    q = pa.start_joints(c.doc)
    zg = pa.gripper_centre(c.doc, q, 2 * (0.012 + 0.05 * math.sin(q[4])))[2]
    below = zg - c.doc["collision"]["ground_z_m"]
    tube = dict(tube_below_m=below, tube_above_m=pa.CALIBRATION_TUBE_HEIGHT_M - below)
    with pytest.raises(ArmplanError) as e:
        list(c.calibrate_auto(**tube))  # nothing between the jaws: they close on air
    assert e.value.code == "FAILED_PRECONDITION" and "expected a tube" in e.value.details
    after = joints(c)
    assert all(abs(a - b) < HELD_RAD for a, b in zip(after[:4], before[:4])), (before, after)
    assert abs(after[4] - before[4]) < 0.05, (before, after)  # the jaws opened again
    # A tube that never reaches the scan plane: no pose sees it; refused before the jaws move.
    with pytest.raises(ArmplanError) as e:
        list(c.calibrate_auto(tube_below_m=0.05, tube_above_m=0.06))
    assert e.value.code == "FAILED_PRECONDITION" and "candidate poses" in e.value.details
    # Level poses only: from this hand-off height every level candidate has the tube's bottom
    # too near the ground or hidden by a joint (and a level set could not tell alpha from the
    # shoulder's zero); refused with the counts of why, before the jaws move.
    with pytest.raises(ArmplanError) as e:
        list(c.calibrate_auto(max_tilt_rad=0.0, **tube))
    assert e.value.code == "FAILED_PRECONDITION", e.value
    assert ("no identifiable pose set" in e.value.details
            or "by gripper tilt [rad] +0.00: " in e.value.details), e.value.details
    with pytest.raises(ArmplanError) as e:
        list(c.calibrate_auto(poses=3, **tube))
    assert e.value.code == "INVALID_ARGUMENT" and "poses" in e.value.details
    final = joints(c)
    assert all(abs(a - b) < HELD_RAD for a, b in zip(final, after)), (after, final)



class ConfigServer(SimServer):
    """SimServer with a --config of its own (the written, calibrated one)."""

    def __init__(self, config, *extra_args):
        import subprocess
        import tempfile
        from conftest import SERVER_BIN
        from test_grab_sim import SPEED
        self.client_options = {}
        self.log = tempfile.NamedTemporaryFile("w+", prefix="armplan_calib_", suffix=".log")
        self.proc = subprocess.Popen(
            [SERVER_BIN, "--config", str(config), "--listen", "127.0.0.1:0", "--sim",
             "--sim-speed", SPEED, *extra_args], stdout=subprocess.PIPE, stderr=self.log, text=True)
        self.address = self._wait_listening(timeout_s=30.0)
        self._wait_serving(timeout_s=20.0)


def test_calibrate_auto_calibrates_a_perturbed_twin_back(tmp_path):
    """The tube handed in at the hand-off pose of a perturbed twin (seed 3: links, alpha, zero
    offsets, the LIDAR mount, and the shoulder pair mismatched by 3 ticks); calibrate auto fits
    and writes a config. Judged against the true arm: the written config predicts the held-out
    poses to under 1.5 mm (the nominal one misses by centimetres); the LIDAR mount's x, y, the
    base bearing (mount yaw minus base zero), |B| and the pair's mismatch come out closer to the
    true arm than nominal. Then a grab with the written config on the same twin, judged by the
    twin's truth. Not asserted, because it is not so: the shoulder and elbow zeros themselves
    (the gripper's pitch and the tube's lean in the jaws trade; docs/CALIBRATION.md)."""
    import yaml
    from armplan._generated import pb
    nominal = pa.load(CONFIG)
    doc = pa.perturbed(nominal, seed=3)
    truth, nominal_p = pa.true_parameters(doc), pa.true_parameters(nominal)
    hand_off, s = hand_off_server(doc, tmp_path)
    try:
        with ArmPlannerClient(s.address, timeout_s=60.0) as c:
            below, above = pa.tube_extent(c, hand_off)
            events = list(c.calibrate_auto(tube_below_m=below, tube_above_m=above))
            truth_after = c.sim_truth()
    finally:
        code, log = s.stop()
    assert code == 0, log[-2000:]
    final = events[-1]
    assert final.final and final.phase == pb.CALIBRATE_AUTO_PHASE_DONE, final
    assert final.HasField("report") and final.report.calibrated_config_yaml, final.message
    samples = [e for e in events if e.phase == pb.CALIBRATE_AUTO_PHASE_SAMPLE]
    assert len(samples) >= 14, [e.message for e in events]
    assert final.held_out_samples >= 3
    assert final.held_out_rms_before_m > 0.01, final.message
    assert final.held_out_rms_after_m < 0.0015, final.message
    assert not pa.tube(truth_after).tipped and not pa.tube(truth_after).grasped
    written_path = tmp_path / "calibrated.yaml"
    written_path.write_text(final.report.calibrated_config_yaml)
    fitted = pa.true_parameters(yaml.safe_load(final.report.calibrated_config_yaml))

    def bearing(p):  # what the LIDAR's bearing of a target needs: mount yaw minus base zero
        return p["lidar_mount.yaw_rad"] - p["joints.base_yaw.zero_offset_rad"]

    for k in ("lidar_mount.x_m", "lidar_mount.y_m", "geometry.upper_arm_m",
              "joints.shoulder.pair_mismatch_rad"):
        assert abs(fitted[k] - truth[k]) < abs(nominal_p[k] - truth[k]), (k, fitted[k], truth[k])
    assert abs(fitted["joints.shoulder.pair_mismatch_rad"]
               - truth["joints.shoulder.pair_mismatch_rad"]) <= 1.5 * pa.RAD_PER_TICK, fitted
    assert abs(bearing(fitted) - bearing(truth)) < abs(bearing(nominal_p) - bearing(truth))

    # A grab with the written config on the true twin (not at the hand-off pose): a 30 mm tube
    # 0.24 m out, 0.5 rad to the left, placed at its mirror image; judged by the twin's truth.
    arm = tmp_path / "true_arm.yaml"
    pa.save(doc, arm)
    reach, b = 0.24, 0.5
    lx, ly = pa.to_lidar(doc, (reach * math.cos(b), reach * math.sin(b)))
    grab_scene = pa.load(pa.ROOT / "config" / "scenes" / "sim_default.yaml")
    tube = dict(grab_scene["cylinders"][0])
    tube.update({"x_m": round(lx, 6), "y_m": round(ly, 6), "radius_m": 0.015})
    grab_scene["cylinders"], grab_scene["boxes"] = [tube], []
    pa.save(grab_scene, tmp_path / "grab_scene.yaml")
    place = (reach * math.cos(-b), reach * math.sin(-b), 0.0)
    s = ConfigServer(written_path, "--sim-arm", str(arm), "--scene", str(tmp_path / "grab_scene.yaml"))
    try:
        with ArmPlannerClient(s.address, timeout_s=60.0) as c:
            c.home()
            grab = list(c.grab(nearest=True, place_m=place))
            t = pa.tube(c.sim_truth(events_after=2**63))
    finally:
        code, log = s.stop()
    assert code == 0, log[-2000:]
    assert grab, "no grab events"
    trail = [(pb.GrabState.Name(e.state), e.condition) for e in grab]
    # Placed with the written config: released, and by the twin's truth upright at the place.
    assert pb.GRAB_STATE_RELEASE in [e.state for e in grab], trail
    # SUCCEEDED, but for a known defect of the way back (not of the calibration): one run in two
    # here the path to neutral after the release failed its time parameterisation ("limits still
    # exceeded after 8 time stretches", FAULT no_path_to_neutral), the tube already placed.
    assert (grab[-1].outcome == pb.GRAB_OUTCOME_SUCCEEDED
            or grab[-1].condition == "no_path_to_neutral"), (grab[-1].message, trail)
    assert not t.tipped
    assert math.hypot(t.position.x_m - place[0], t.position.y_m - place[1]) <= 0.025, t.position


def test_calibrate_auto_keeps_the_held_tube_seated(tmp_path):
    """The samples assume the tube stays where the jaws took it. Every move's accelerations slide
    it along the gripper's axis (the twin's truth: 3.2 mm over the 28 poses at the configured
    limits, seed 3, which biased the fit by how many moves came before each pose and left the
    held-out poses, measured last, 1.3 mm off); calibrate auto moves at a quarter of the
    acceleration (CalibrateAutoRequest::acceleration_scaling): under 2.5 mm from the grip to the
    end, measured with the tube still held at the start pose."""
    from armplan._generated import pb
    hand_off, s = hand_off_server(pa.perturbed(pa.load(CONFIG), seed=3), tmp_path)
    seats, final = [], None
    try:
        with ArmPlannerClient(s.address, timeout_s=60.0) as c:
            below, above = pa.tube_extent(c, hand_off)
            for e in c.calibrate_auto(tube_below_m=below, tube_above_m=above, keep_holding=True):
                if e.phase in (pb.CALIBRATE_AUTO_PHASE_GRIPPED, pb.CALIBRATE_AUTO_PHASE_DONE):
                    truth = c.sim_truth(events_after=2**63)
                    assert pa.tube(truth).grasped, e.message
                    seats.append(pa.tube_seat_m(truth, hand_off))
                if e.final:
                    final = e
    finally:
        code, log = s.stop()
    assert code == 0, log[-2000:]
    assert final is not None and final.HasField("report"), final
    assert len(seats) == 2, seats
    assert abs(seats[1] - seats[0]) < 0.0025, (seats, final.message)


def hand_off_server(doc, tmp_path):
    """A --sim server whose twin is the true arm doc at the hand-off pose with the tube in the
    jaws (perturbed_arms.hand_off_scene); the copy of doc that pose was written into."""
    hand_off = json_copy(doc)
    scene = tmp_path / "scene.yaml"
    pa.hand_off_scene(hand_off, scene)
    path = tmp_path / "true_hand_off.yaml"
    pa.save(hand_off, path)
    return hand_off, SimServer("--sim-arm", str(path), "--scene", str(scene))


def json_copy(doc):
    import json
    return json.loads(json.dumps(doc))

"""CalibrateAuto's refusals against a perturbed twin (`--sim-arm`) started at the hand-off
pose (perturbed_arms.hand_off_scene) with nothing between the jaws: the jaws close on air, a
level-only pose set (refused with the reason), a
tube that never crosses the scan plane, a malformed request. Each leaves the arm's joints where
they were.

Not covered: the whole loop on a perturbed twin. It runs (armplan_bench_calib_auto), but not
reliably enough to assert: the elbow's zero and the tube's lean in the jaws trade against each
other, and on one run of seed 3 the fitted elbow zero put the joint limit outside the servo's
ticks, so the fit was refused as an invalid config (docs/CALIBRATION.md "Where it stands").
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


"""CalibrateAuto's refusals against a perturbed twin (`--sim-arm`): nothing between the jaws,
a tube that never crosses the scan plane, a malformed request. Each leaves the arm's joints where
they were.

Not covered yet: the end-to-end fit (docs/CALIBRATION.md "calibrate auto": the tube is not
detected at about half of the chosen poses, so the fit is refused for too few samples).
"""
import pytest

import perturbed_arms as pa
from conftest import CONFIG
from test_grab_sim import SimServer
from armplan import ArmPlannerClient, ArmplanError


@pytest.fixture
def perturbed(tmp_path):
    doc = pa.perturbed(pa.load(CONFIG), seed=3)
    path = tmp_path / "true_arm.yaml"
    pa.save(doc, path)
    s = SimServer("--sim-arm", str(path), "--scene", str(pa.ROOT / pa.CALIBRATION_SCENE))
    with ArmPlannerClient(s.address, timeout_s=20.0) as c:
        c.home()
        yield c
    code, log = s.stop()
    assert code == 0, log[-2000:]


# The arm held where it was: the grip's hold re-commands the joints read back, so the servos'
# compliance under the arm's weight may settle them by up to a few ticks-per-joint more (measured:
# 0.016 rad on the elbow pair); a move would be tenths of a radian.
HELD_RAD = 0.03


def joints(c):
    return list(c.sim_truth(events_after=2**63).joints_rad)


def test_calibrate_auto_refuses_empty_jaws_and_bad_requests_without_moving(perturbed):
    c = perturbed
    before = joints(c)
    with pytest.raises(ArmplanError) as e:
        list(c.calibrate_auto())  # nothing between the jaws: they close on air
    assert e.value.code == "FAILED_PRECONDITION" and "expected a tube" in e.value.details
    after = joints(c)
    assert all(abs(a - b) < HELD_RAD for a, b in zip(after[:4], before[:4])), (before, after)
    assert abs(after[4] - before[4]) < 0.05, (before, after)  # the jaws opened again
    # A tube that never reaches the scan plane: no pose sees it; refused before the jaws move.
    with pytest.raises(ArmplanError) as e:
        list(c.calibrate_auto(tube_below_m=0.05, tube_above_m=0.06))
    assert e.value.code == "FAILED_PRECONDITION" and "candidate poses" in e.value.details
    with pytest.raises(ArmplanError) as e:
        list(c.calibrate_auto(poses=3))
    assert e.value.code == "INVALID_ARGUMENT" and "poses" in e.value.details
    final = joints(c)
    assert all(abs(a - b) < HELD_RAD for a, b in zip(final, after)), (after, final)

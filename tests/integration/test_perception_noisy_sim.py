"""Issue 15, "see the target under real noise": a thin cylinder in plain view through a real
`armplan-server --sim` whose LIDAR has sigma = 10 mm range noise and an 8 mm range bias (the scene
file's `noise:`, docs/LIDAR.md), judged by the twin's ground truth (GetSimTruth).

Before the fix, such a cylinder was classified `flat_face` in about two scans of three and the
grab reported NOT_FOUND.
"""
import math
import tempfile

import pytest

from armplan import ArmPlannerClient
from armplan._generated import pb
from test_grab_sim import SimServer, cylinder

# A 12 mm cylinder 0.2 m from the yaw axis, 20 deg left (out of the upper arm's shadow at
# neutral); the LIDAR is 0.10 m behind the yaw axis, so LIDAR frame x = arm x + 0.10.
BEARING = math.radians(20)
TARGET_ARM = (0.2 * math.cos(BEARING), 0.2 * math.sin(BEARING))
SCENE = f"""frame: lidar
noise: {{sigma_m: 0.01, bias_m: 0.008, seed: 15, max_range_m: 30.0}}
cylinders:
  - {{x_m: {TARGET_ARM[0] + 0.10:.4f}, y_m: {TARGET_ARM[1]:.4f}, radius_m: 0.012}}
boxes: []
walls:
  - {{x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}}
"""
PLACE = (0.22, -0.12, 0.0)


@pytest.fixture(scope="module")
def noisy():
    scene = tempfile.NamedTemporaryFile("w", prefix="armplan_noisy_", suffix=".yaml")
    scene.write(SCENE)
    scene.flush()
    s = SimServer("--scene", scene.name)
    with ArmPlannerClient(s.address, timeout_s=20.0) as c:
        c.home()
        yield c
    code, log = s.stop()
    scene.close()
    assert code == 0, log[-2000:]


def truth_xy(c):
    p = cylinder(c.sim_truth()).position
    return p.x_m, p.y_m


def test_detect_fused_finds_the_thin_cylinder_every_time(noisy):
    tx, ty = truth_xy(noisy)
    found, singles = 0, 0
    for _ in range(10):
        r = noisy.detect(fuse_scans=8)
        assert r.scans_fused == 8
        if r.chosen_index >= 0:
            t = r.targets[r.chosen_index]
            assert t.fused_scans_seen >= 4, t
            err = math.hypot(t.fused_center_arm.x_m - tx, t.fused_center_arm.y_m - ty)
            assert 0 < t.fused_center_sigma_m < 0.02, t
            found += err < 0.015
        one = noisy.detect()  # a single scan, for the record
        if one.chosen_index >= 0:
            c = one.targets[one.chosen_index].center_arm
            singles += math.hypot(c.x_m - tx, c.y_m - ty) < 0.015
    print(f"fused: {found} of 10; single scans: {singles} of 10")
    assert found == 10


def test_detect_refuses_fusion_on_a_request_scan(noisy):
    scan = noisy.detect().live_scan
    with pytest.raises(Exception) as e:
        noisy.detect(scan, fuse_scans=8)
    assert "fuse_scans" in str(e.value)


def test_grab_nearest_takes_the_thin_cylinder_and_reports_its_uncertainty(noisy):
    tx, ty = truth_xy(noisy)
    events = list(noisy.grab(nearest=True, place_m=PLACE))
    final = events[-1]
    accepted = next(e for e in events if e.condition == "grab_accepted")
    assert 0 < accepted.target_sigma_m < 0.02, accepted
    assert math.hypot(accepted.target.x_m - tx, accepted.target.y_m - ty) < 0.015, accepted
    assert final.final, final
    # Found and held: the jaws closed on it (the twin's truth). Whether it then stands upright
    # at the place point is issue 15's "SUCCEEDED means placed", not this test's.
    truth = noisy.sim_truth()
    assert "grasped" in [e.kind for e in truth.events], [e.kind for e in truth.events]

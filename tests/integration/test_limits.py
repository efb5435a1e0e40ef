"""Resource limits set by flag, each refused with a status that names the limit and the value."""
import math
import subprocess

import pytest

from conftest import CONFIG, SERVER_BIN, Server


@pytest.fixture(scope="module")
def small():
    s = Server("--max-request-bytes", "4096", "--max-scene-objects", "2", "--max-scan-rays", "100",
               "--max-planning-time", "0.5")
    yield s
    s.stop()


def post(i):
    return {"name": f"post{i}", "x_m": 0.25, "y_m": 0.1 * i - 0.3, "z_min_m": -0.13,
            "z_max_m": 0.3, "radius_m": 0.02}


def test_request_larger_than_the_limit(small):
    from armplan import ArmPlannerClient, ArmplanError
    with ArmPlannerClient(small.address, timeout_s=5.0) as c:
        assert len(c.ik_packed([(0.25, 0.0, 0.05)] * 10)) == 10  # ~250 bytes: served
        with pytest.raises(ArmplanError) as e:
            c.ik_packed([(0.25, 0.0, 0.05)] * 1000)  # ~24 kB
    assert e.value.code == "RESOURCE_EXHAUSTED"
    assert "4096" in e.value.details


def test_scene_with_more_objects_than_the_limit(small):
    from armplan import ArmPlannerClient, ArmplanError
    with ArmPlannerClient(small.address, timeout_s=5.0) as c:
        two = c.scene([post(0), post(1)])
        c.check_state([0.0, 0.5, 0.5, 0.0], scene=two)
        with pytest.raises(ArmplanError) as e:
            c.check_state([0.0, 0.5, 0.5, 0.0], scene=c.scene([post(0), post(1), post(2)]))
    assert e.value.code == "INVALID_ARGUMENT"
    assert "expected at most 2 cylinders and boxes each, got 3 and 0" in e.value.details


def test_scan_longer_than_the_limit(small):
    from armplan import ArmPlannerClient, ArmplanError
    from armplan._generated import pb

    def scan(n):
        return pb.LaserScan(angle_min_rad=-1.0, angle_increment_rad=2.0 / n, range_min_m=0.02,
                            range_max_m=30.0, ranges_m=[2.0] * n)
    with ArmPlannerClient(small.address, timeout_s=5.0) as c:
        c.detect(scan(100))
        with pytest.raises(ArmplanError) as e:
            c.detect(scan(101))
    assert e.value.code == "INVALID_ARGUMENT"
    assert "expected at most 100 rays, got 101" in e.value.details


def test_planning_time_above_the_limit(small):
    from armplan import ArmPlannerClient, ArmplanError
    with ArmPlannerClient(small.address, timeout_s=5.0) as c:
        r = c.plan([0, 0, math.pi / 2, 0], joints_rad=[-1.0, 0.5, 0.8, 0.0], time_budget_s=0.5)
        assert r.code == 1, r.message
        # Without a budget the default (1 s) is cut to the limit rather than refused.
        assert c.plan([0, 0, math.pi / 2, 0], joints_rad=[-1.0, 0.5, 0.8, 0.0]).code == 1
        with pytest.raises(ArmplanError) as e:
            c.plan([0, 0, math.pi / 2, 0], joints_rad=[-1.0, 0.5, 0.8, 0.0], time_budget_s=0.6)
    assert e.value.code == "INVALID_ARGUMENT"
    assert "time_budget_s: expected a value in (0, 0.5] s, got 0.6" in e.value.details


@pytest.mark.parametrize("flag,value,message", [
    ("--max-planning-time", "0", "max_planning_time_s: expected (0, 3600] s, got 0"),
    ("--max-streams", "0", "--max-streams: expected a positive count, got '0'"),
    ("--max-scan-rays", "12x", "--max-scan-rays: expected a positive count, got '12x'"),
])
def test_bad_limit_flags_are_refused(flag, value, message):
    r = subprocess.run([SERVER_BIN, "--config", CONFIG, "--listen", "127.0.0.1:0", flag, value],
                       capture_output=True, text=True, timeout=20)
    assert r.returncode != 0
    assert message in r.stderr

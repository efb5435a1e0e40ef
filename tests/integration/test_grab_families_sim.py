"""Issue 15, the campaign's families one scene each: a real `armplan-server --sim --scene FILE`
and the Python client, judged by the twin's truth (GetSimTruth), at the campaign's LIDAR noise
(sigma 10 mm) and a range bias within its +-10 mm (tests/perf/grab_campaign.cc, docs/GRAB.md
"Grab campaign").

Only the families today's grab does are here: `thin`, `wide`, `too_wide` (refused before any
motion). `moving` is test_grab_sim.py's; `clutter` and `edge` (its outer end) are
test_grab_clutter_edge_sim.py's. The edge's inner end and `shadow` (behind the arm at neutral)
fail today (the campaign prints why); their tests come with the changes that make them pass.
"""
import math
import tempfile
import time

import pytest

from armplan import ArmplanError
from armplan._generated import pb
from test_grab_fit_sim import start_homed, stop_all
from test_grab_sim import cylinder, run_grab

# LIDAR frame: the LIDAR is 0.10 m behind the arm's yaw axis (config/crustcrawler_ax18a.yaml).
SCENE = """frame: lidar
noise: {{sigma_m: 0.01, bias_m: {bias}, seed: {seed}, max_range_m: 30.0}}
cylinders:
  - {{x_m: {x}, y_m: {y}, radius_m: {r}}}
boxes: []
walls:
  - {{x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}}
"""


@pytest.fixture
def sim_scene():
    """sim_scene(x, y, r, bias, seed) (arm base frame) -> a homed client on a --sim server."""
    started = []

    def start(x, y, r, bias, seed):
        f = tempfile.NamedTemporaryFile("w", prefix="armplan_family_", suffix=".yaml",
                                        delete=False)
        f.write(SCENE.format(x=round(x + 0.10, 4), y=round(y, 4), r=r, bias=bias, seed=seed))
        f.close()
        return start_homed(f.name, started)

    yield start
    stop_all(started)


def polar(reach_m, bearing_deg):
    a = math.radians(bearing_deg)
    return reach_m * math.cos(a), reach_m * math.sin(a)


def assert_grabbed_and_placed(c, place):
    """The campaign's success: SUCCEEDED, and by the truth upright within 25 mm of the place,
    free, never pushed before the grip, no arm contact with anything but the target."""
    events = run_grab(c, nearest=True, place_m=(place[0], place[1], 0.0))
    final = events[-1]
    assert final.outcome == pb.GRAB_OUTCOME_SUCCEEDED, final.message
    truth = c.sim_truth()
    cyl = cylinder(truth)
    assert math.hypot(cyl.position.x_m - place[0], cyl.position.y_m - place[1]) < 0.025, cyl
    assert cyl.tilt_rad < 0.1 and not cyl.tipped and not cyl.grasped, cyl
    kinds = [(e.kind, e.object, e.detail) for e in truth.events]
    grasped_at = min((e.time_s for e in truth.events if e.kind == "grasped"), default=None)
    assert grasped_at is not None, kinds
    assert not any(e.kind in ("pushed", "tipped") and e.object == "cylinder0"
                   and e.time_s < grasped_at for e in truth.events), kinds
    assert not any(e.kind == "tipped" for e in truth.events), kinds
    assert not any(e.kind == "collision" for e in truth.events), kinds


def test_thin_a_12_mm_cylinder_is_grabbed_and_placed(sim_scene):
    x, y = polar(0.22, 35)
    c = sim_scene(x, y, 0.012, bias=0.006, seed=1501)
    assert_grabbed_and_placed(c, polar(0.21, -35))


def test_wide_a_26_mm_cylinder_is_grabbed_and_placed(sim_scene):
    x, y = polar(0.22, 35)
    c = sim_scene(x, y, 0.026, bias=-0.005, seed=1502)
    assert_grabbed_and_placed(c, polar(0.21, -35))


def test_too_wide_a_45_mm_cylinder_is_refused_before_any_motion(sim_scene):
    x, y = polar(0.23, 35)
    c = sim_scene(x, y, 0.045, bias=0.004, seed=1506)
    time.sleep(0.5)  # one simulated second: Home settles within 0.06 rad
    before = list(c.sim_truth(events_after=2**63).joints_rad)
    with pytest.raises(ArmplanError) as e:
        run_grab(c, nearest=True, place_m=(*polar(0.21, -35), 0.0))
    assert e.value.code == "OUT_OF_RANGE", e.value
    assert "too wide" in e.value.details, e.value.details
    after = list(c.sim_truth(events_after=2**63).joints_rad)
    assert max(abs(a - b) for a, b in zip(before, after)) < 0.01, (before, after)
    assert not any(ev.kind in ("pushed", "tipped", "grasped", "collision")
                   for ev in c.sim_truth().events), list(c.sim_truth().events)

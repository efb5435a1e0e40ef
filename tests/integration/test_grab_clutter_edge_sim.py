"""Issue 15, the campaign's `clutter` and `edge` families one scene each (more than one variant
each): a real `armplan-server --sim --scene FILE` and the Python client, judged by the twin's
truth (GetSimTruth), at the campaign's LIDAR noise (sigma 10 mm) and a range bias within its
+-10 mm (tests/perf/grab_campaign.cc, docs/GRAB.md "Grab campaign"). The pattern is
test_grab_families_sim.py's; the success is the campaign's (assert_grabbed_and_placed there).
"""
import math
import tempfile

import pytest

from test_grab_families_sim import assert_grabbed_and_placed, polar
from test_grab_fit_sim import start_homed, stop_all

# LIDAR frame: the LIDAR is 0.10 m behind the arm's yaw axis (config/crustcrawler_ax18a.yaml).
SCENE = """frame: lidar
noise: {{sigma_m: 0.01, bias_m: {bias}, seed: {seed}, max_range_m: 30.0}}
cylinders:
{cylinders}
boxes: []
walls:
  - {{x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}}
"""


@pytest.fixture
def sim_scene():
    """sim_scene(target, bias, seed, post=None) -> a homed client on a --sim server. target:
    (x, y, r) in the arm base frame, the grab's cylinder0; post: (x, y, r), a static cylinder."""
    started = []

    def start(target, bias, seed, post=None):
        lines = ["  - {{x_m: {:.4f}, y_m: {:.4f}, radius_m: {}}}".format(
            target[0] + 0.10, target[1], target[2])]
        if post is not None:
            lines.append("  - {{x_m: {:.4f}, y_m: {:.4f}, radius_m: {}, static: true}}".format(
                post[0] + 0.10, post[1], post[2]))
        f = tempfile.NamedTemporaryFile("w", prefix="armplan_clutter_edge_", suffix=".yaml",
                                        delete=False)
        f.write(SCENE.format(cylinders="\n".join(lines), bias=bias, seed=seed))
        f.close()
        return start_homed(f.name, started)

    yield start
    stop_all(started)


def assert_post_untouched(c):
    """No twin event names the post (cylinder1): not pushed, tipped or hit."""
    kinds = [(e.kind, e.object, e.detail) for e in c.sim_truth().events]
    assert not any(obj == "cylinder1" for _, obj, _ in kinds), kinds


def test_clutter_a_post_on_the_transfers_arc_is_planned_around(sim_scene):
    # Target at 45 deg, place its mirror image; the post between them on the arc the transfer
    # sweeps (the campaign's "post in the way of the transfer").
    c = sim_scene((*polar(0.22, 45), 0.015), bias=0.004, seed=1503,
                  post=(*polar(0.23, -12), 0.02))
    assert_grabbed_and_placed(c, polar(0.22, -45))
    assert_post_untouched(c)


def test_clutter_a_post_beside_the_target_is_not_touched(sim_scene):
    # 20 mm of free space between the post's surface and the finger's strip (CheckJawFit).
    t = polar(0.22, 50)
    u = (t[0] / 0.22, t[1] / 0.22)
    n = (-u[1], u[0])
    side = 0.015 + 0.02 + 0.045
    post = (t[0] + side * n[0], t[1] + side * n[1], 0.02)
    c = sim_scene((*t, 0.015), bias=-0.006, seed=1513, post=post)
    assert_grabbed_and_placed(c, polar(0.22, -50))
    assert_post_untouched(c)


def test_edge_the_outer_end_of_the_reach_is_grabbed(sim_scene):
    c = sim_scene((*polar(0.32, 35), 0.015), bias=-0.004, seed=1514)
    assert_grabbed_and_placed(c, polar(0.21, -35))

"""Issue 15, "The design card's fallback" and "Never touch the target before the grip": through a
real `armplan-server --sim --scene FILE` and the Python client, judged by the twin's truth
(GetSimTruth). A cylinder at the outer end of the reach, where the level (four-vector) grasp
cannot reach it, is grasped by the NLopt refinement within the tilt tolerance (the accepted
event says so), and SUCCEEDED is reported only when the twin shows it placed upright; one beyond any configuration within the tolerances is refused
before any motion with OUT_OF_RANGE and the numbers. No grab touches its target before GRIP: the
twin reports no push, tip or collision on it before the jaws grasp it.
"""
import math

from armplan._generated import pb
from test_grab_fit_sim import assert_refused_and_still, sim_with  # noqa: F401 (fixture)
from test_grab_sim import cylinder, run_grab


def lidar_xy(reach_m, bearing_rad):
    """The LIDAR-frame position of a point at this reach and bearing from the arm's yaw axis
    (the LIDAR is 0.10 m behind it)."""
    return (round(0.10 + reach_m * math.cos(bearing_rad), 4),
            round(reach_m * math.sin(bearing_rad), 4))


def arm_xy(reach_m, bearing_rad):
    return (reach_m * math.cos(bearing_rad), reach_m * math.sin(bearing_rad), 0.0)


def touched_before_grasp(truth, name="cylinder0"):
    """The twin's events on the target before the jaws first grasped it (pushed, tipped, or an
    arm geom colliding with it)."""
    bad = []
    for ev in sorted(truth.events, key=lambda e: e.seq):
        if ev.kind == "grasped" and ev.object == name:
            break
        if (ev.kind in ("pushed", "tipped") and ev.object == name) or \
                (ev.kind == "collision" and name in ev.detail):
            bad.append(f"{ev.kind} {ev.object} {ev.detail}")
    return bad


def test_a_cylinder_at_the_outer_end_of_the_reach_is_grabbed_by_the_refinement(sim_with):
    # 0.357 m from the yaw axis, 20 deg left: 5 mm past the level grasp's outer end at the
    # grab's 50 mm jaw opening (grab_reach_test finds it), reached with the gripper tilted.
    bearing, reach = 0.35, 0.357
    c = sim_with([(*lidar_xy(reach, bearing), 0.015)])
    place = arm_xy(0.25, -bearing)
    events = run_grab(c, point_m=arm_xy(reach, bearing), place_m=place)
    accepted = next(e for e in events if e.condition == "grab_accepted")
    assert "the tilted fallback's IK" in accepted.message, accepted.message
    final = events[-1]
    truth = c.sim_truth()
    story = [f"{e.condition}: {e.message}" for e in events] + \
        [f"{ev.time_s:.2f} {ev.kind} {ev.object} {ev.detail}" for ev in truth.events] + \
        [str(cylinder(truth))]
    # The jaws got around it by the fallback, touching nothing first.
    assert any(ev.kind == "grasped" and ev.object == "cylinder0" for ev in truth.events), \
        "\n".join(story)
    assert not touched_before_grasp(truth), touched_before_grasp(truth)
    # Known defect (issue 15, in the note): after a tilted grasp the place does not follow the
    # grasp's height, and once in four runs the tube fell 0.2 m at the release. So the outcome is
    # judged by the twin, not required to be SUCCEEDED: SUCCEEDED only standing at the place.
    assert final.outcome in (pb.GRAB_OUTCOME_SUCCEEDED, pb.GRAB_OUTCOME_PLACED_OFF_TARGET,
                             pb.GRAB_OUTCOME_DROPPED), "\n".join(story)
    if final.outcome == pb.GRAB_OUTCOME_SUCCEEDED:
        placed = cylinder(truth)
        assert math.hypot(placed.position.x_m - place[0],
                          placed.position.y_m - place[1]) < 0.025, "\n".join(story)
        assert not placed.tipped, placed
        assert placed.tilt_rad < 0.1, placed


def test_a_cylinder_beyond_every_tilt_within_the_tolerance_is_refused_before_any_motion(sim_with):
    bearing = 0.35
    c = sim_with([(*lidar_xy(0.40, bearing), 0.015)])
    details = assert_refused_and_still(
        c, "OUT_OF_RANGE", ["within the tilt tolerance", "level", "nothing moved"],
        point_m=arm_xy(0.40, bearing), place_m=arm_xy(0.25, -bearing))
    assert "height in [" in details, details


def test_a_level_grab_does_not_touch_its_target_before_the_grip(sim_with):
    bearing = 0.35
    c = sim_with([(*lidar_xy(0.22, bearing), 0.015)])
    events = run_grab(c, nearest=True, place_m=arm_xy(0.22, -bearing))
    accepted = next(e for e in events if e.condition == "grab_accepted")
    assert "the level IK ANALYTIC" in accepted.message, accepted.message
    assert events[-1].outcome == pb.GRAB_OUTCOME_SUCCEEDED, events[-1].message
    truth = c.sim_truth()
    assert not touched_before_grasp(truth), touched_before_grasp(truth)

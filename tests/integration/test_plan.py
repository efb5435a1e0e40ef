"""PlanMotion and CheckState through a real server and armctl."""
import json
import math
import threading
import time

import pytest

from armplan import ArmPlannerClient, ArmplanError
from armplan._generated import pb
from conftest import Server

SCENE = {"cylinders": [
    {"name": "target", "x_m": 0.25, "y_m": 0.05, "z_min_m": -0.13, "z_max_m": 0.3,
     "radius_m": 0.015},
    {"name": "post", "x_m": 0.15, "y_m": -0.15, "z_min_m": -0.13, "z_max_m": 0.4,
     "radius_m": 0.03}]}


@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "scene.json"
    p.write_text(json.dumps(SCENE))
    return str(p)


def test_grasp_plan_is_timed_within_limits_and_reproducible(armctl, scene_file, tmp_path):
    model = json.loads(armctl("--json", "model").stdout)
    limits = [(j["min_rad"], j["max_rad"], j["max_velocity_rad_per_s"]) for j in model["joints"]]
    args = ("--json", "plan", "--grasp", "0.25", "0.05", "--scene", scene_file, "--approach",
            "--grasp-cylinder", "0", "--seed", "11")
    png = tmp_path / "traj.png"
    r = armctl(*args, "--plot", str(png))
    assert r.returncode == 0, r.stderr
    plan = json.loads(r.stdout)
    assert plan["code"] == "PLAN_CODE_SUCCESS"
    assert plan["stats"]["seed"] == 11
    for seg in ("trajectory", "approach"):
        pts = plan[seg]["points"]
        assert len(pts) >= 2
        times = [p["time_from_start_s"] for p in pts]
        assert times == sorted(times) and times[0] == 0
        assert abs(times[-1] - plan[seg]["duration_s"]) < 1e-9
        for p in pts:
            for q, v, (lo, hi, vmax) in zip(p["positions_rad"], p["velocities_rad_per_s"], limits):
                assert lo - 1e-9 <= q <= hi + 1e-9
                assert abs(v) <= vmax + 1e-9
        assert all(abs(v) < 1e-9 for v in pts[-1]["velocities_rad_per_s"])  # ends at rest
    # The approach ends with the gripper level at the target, checked by FK.
    end = plan["approach"]["points"][-1]["positions_rad"]
    fk = json.loads(armctl("--json", "fk", *map(str, end)).stdout)
    g = fk["gripper_center"]
    assert math.dist((g["x_m"], g["y_m"]), (0.25, 0.05)) < 0.005
    assert abs(fk["tilt_rad"]) < 1e-6
    assert png.stat().st_size > 10000
    # Same seed, same path.
    again = json.loads(armctl(*args).stdout)
    assert again["path"] == plan["path"]


def test_impossible_plans_say_why(armctl, scene_file, client):
    # Goal inside the post.
    r = armctl("plan", "--position", "0.15", "-0.15", "0.1", "--scene", scene_file)
    assert r.returncode == 1, r.stdout
    assert r.stdout.startswith(("GOAL_IN_COLLISION", "NO_IK_SOLUTION")), r.stdout
    # Start inside the post: find a configuration there by IK.
    ik = client.ik(0.15, -0.15, 0.1, model="three", front_only=True)
    start = list(ik.solutions[0].joints_rad)
    r = armctl("plan", "--joints", "0", "0", "1.5707963", "0", "--start", *map(str, start),
               "--scene", scene_file)
    assert r.returncode == 1 and r.stdout.startswith("START_STATE_IN_COLLISION"), r.stdout
    r = armctl("plan", "--grasp", "0.9", "0", "--scene", scene_file)
    assert r.returncode == 1 and r.stdout.startswith("NO_IK_SOLUTION"), r.stdout


@pytest.mark.parametrize("args,words", [
    (("plan", "--joints", "0", "0", "0", "0", "--planner", "PRM"), "planner_id"),
    (("plan", "--joints", "0", "nan", "0", "0"), "goal.joints.joints_rad[1] (shoulder): expected a finite"),
    (("plan", "--joints", "0", "0", "0", "0", "--budget", "0"), "time_budget_s: expected"),
])
def test_malformed_plan_requests_are_invalid_argument(armctl, args, words):
    r = armctl(*args)
    assert r.returncode == 1 and "INVALID_ARGUMENT" in r.stderr and words in r.stderr, r.stderr


def test_check_state_reports_collisions_and_clearance(armctl, scene_file, client):
    r = armctl("check", "0", "0", "1.5707963", "0", "--scene", scene_file)
    assert r.returncode == 0 and r.stdout.startswith("valid: free"), r.stdout
    ik = client.ik(0.15, -0.15, 0.1, model="three", front_only=True)
    r = armctl("--json", "check", *map(str, ik.solutions[0].joints_rad), "--scene", scene_file)
    assert r.returncode == 1
    assert json.loads(r.stdout)["valid"] is False
    assert "post" in json.loads(r.stdout)["message"]


def test_plans_beyond_the_concurrency_cap_are_refused():
    # A post blocks the straight swing, so the planner runs; RRT* keeps improving until its
    # budget ends, so the first call holds its slot for 3 s.
    s = Server("--max-concurrent-plans", "1")
    try:
        first = {}
        post = ArmPlannerClient.scene([{"name": "post", "x_m": 0.25, "y_m": 0.0, "z_min_m": -0.13,
                                        "z_max_m": 0.5, "radius_m": 0.03}])

        def long_plan():
            with ArmPlannerClient(s.address, timeout_s=20) as c:
                while True:
                    try:
                        first["r"] = c.plan([-1.0, 0.5, 0.8, 0.0], joints_rad=[1.0, 0.5, 0.8, 0.0],
                                            scene=post, planner_id="RRTstar", time_budget_s=3.0,
                                            seed=3)
                        return
                    except ArmplanError as e:  # a probe below held the slot for its moment
                        if e.code != "RESOURCE_EXHAUSTED":
                            raise
                        time.sleep(0.05)

        t = threading.Thread(target=long_plan)
        t.start()
        # Probes until one is refused, not once after a fixed sleep: on a loaded machine (an
        # ASan server) the long plan's call may not have arrived 0.5 s after its thread started,
        # and a probe then takes the free slot and succeeds (a direct connection, ~1 ms). The
        # long plan is the only other caller, so a refusal is its slot; it must still be running.
        refused = None
        with ArmPlannerClient(s.address, timeout_s=20) as c:
            while refused is None and t.is_alive():
                try:
                    c.plan([0, 0, 1.5707963, 0], joints_rad=[-1.0, 0.5, 0.8, 0.0])
                    time.sleep(0.05)
                except ArmplanError as e:
                    refused = e
        assert refused is not None, "no probe was refused while the 3 s plan ran"
        assert refused.code == "RESOURCE_EXHAUSTED", refused
        assert "at most 1 PlanMotion calls at once" in refused.details
        t.join(timeout=30)
        assert first["r"].code == 1, first["r"].message  # PLAN_CODE_SUCCESS
        assert not first["r"].stats.direct_connection
        with ArmPlannerClient(s.address, timeout_s=20) as c:  # the slot is free again
            assert c.plan([0, 0, 1.5707963, 0], joints_rad=[-1.0, 0.5, 0.8, 0.0]).code == 1
    finally:
        s.stop()


def test_plan_reports_what_the_optimiser_did(client):
    # A post blocks the straight swing: the sampler runs, then the optimiser.
    post = ArmPlannerClient.scene([{"name": "post", "x_m": 0.25, "y_m": 0.0, "z_min_m": -0.13,
                                    "z_max_m": 0.5, "radius_m": 0.03}])
    start, goal = [-1.0, 0.5, 0.8, 0.0], [1.0, 0.5, 0.8, 0.0]
    r = client.plan(start, joints_rad=goal, scene=post, seed=5, min_clearance_m=0.01,
                    optimize_time_budget_s=1.0)
    st = r.stats
    assert r.code == pb.PLAN_CODE_SUCCESS and not st.direct_connection
    assert st.optimizer_outcome, st
    assert st.sampled_duration_s > 0
    if st.optimized:
        assert st.optimizer_outcome == "IMPROVED"
        assert abs(r.trajectory.duration_s - st.optimized_duration_s) < 1e-12
        assert st.optimized_duration_s < st.sampled_duration_s
        assert st.min_clearance_m >= 0.01
    else:
        assert abs(r.trajectory.duration_s - st.sampled_duration_s) < 1e-12
    plain = client.plan(start, joints_rad=goal, scene=post, seed=5, optimize=False)
    assert not plain.stats.optimized and plain.stats.optimizer_outcome == ""
    assert abs(plain.trajectory.duration_s - st.sampled_duration_s) < 1e-12
    with pytest.raises(ArmplanError) as e:
        client.plan(start, joints_rad=goal, scene=post, min_clearance_m=0.5)
    assert e.value.code == "INVALID_ARGUMENT"
    assert "min clearance: expected a value in [0, 0.1] m, got 0.5" in str(e.value)


def test_plot_shows_the_sampled_and_the_optimised_path(armctl, tmp_path):
    # A post between the start and the goal: the straight line collides, the sampler finds a
    # path and the optimiser (on by default) may replace it; then the response carries both.
    scene = tmp_path / "post.json"
    scene.write_text(json.dumps({"cylinders": [
        {"name": "post", "x_m": 0.22, "y_m": 0.0, "z_min_m": -0.13, "z_max_m": 0.35,
         "radius_m": 0.03}]}))
    # The budgets only bound a hang: SLSQP stops when it converges (30-150 ms in Release here).
    # The plan's own budget (1 s by default) caps the optimiser's (the 2 s this asked for were
    # never given), and under ASan on a loaded machine 1 s can run out before it converges
    # (kTimedOut keeps the sampled path, and no seed shows an optimised one).
    optimised = None
    for seed in range(1, 9):
        png = tmp_path / f"plan{seed}.png"
        r = armctl("--json", "plan", "--joints", "-0.8", "0.6", "0.9", "1.5707963", "--start",
                   "0.8", "0.6", "0.9", "1.5707963", "--scene", str(scene), "--seed", str(seed),
                   "--budget", "10", "--optimize-budget", "10", "--plot", str(png))
        assert r.returncode == 0, r.stderr
        plan = json.loads(r.stdout)
        assert plan["code"] == "PLAN_CODE_SUCCESS"
        assert not plan["stats"].get("direct_connection", False)
        assert png.stat().st_size > 10000
        if plan.get("sampled_path"):
            optimised = plan
            break
    assert optimised is not None, "the optimiser replaced no sampled path in 8 seeds"
    sampled = [w["joints_rad"] for w in optimised["sampled_path"]]
    final = [w["joints_rad"] for w in optimised["path"]]
    for a, b in ((sampled[0], final[0]), (sampled[-1], final[-1])):
        assert max(abs(x - y) for x, y in zip(a, b)) < 1e-9  # same start and goal
    assert sampled != final

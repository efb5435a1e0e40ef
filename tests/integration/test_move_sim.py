"""MoveToJoints, MoveToPoint, ExecuteTrajectory and `armctl move / execute / jog` in the MuJoCo
twin: a real `armplan-server --sim` and the real Python client, judged by the twin's ground truth
(GetSimTruth's joints, and the gripper centre by forward kinematics of them) and by WatchState.
Every refusal must leave the joints where they were, with no event streamed and no unsafe
command sent.
"""
import json
import math
import os
import shutil
import subprocess
import tempfile
import threading
import time

import pytest

from conftest import ARMCTL, wait_sim_s
from test_grab_sim import SimServer
from armplan import ArmPlannerClient, ArmplanError
from armplan._generated import pb

# Where the arm settles against its goal: the executor's settle tolerance (0.06 rad) bounds it;
# unloaded, the twin's servos end within a few ticks (0.3 deg each).
GOAL_TOLERANCE_RAD = 0.03
# The gripper centre from the truth's joints against the target: the IK's 0.1 mm, the servos'
# ticks (~1 mm at reach) and their compliance: the twin's AX-18As rest a few ticks from their
# goals under the arm's own weight (measured: the shoulder 0.019 rad, base and elbow 0.008 rad
# with the arm reaching 0.2 m at 0.2 m height, 5.8 mm in all).
POINT_TOLERANCE_M = 0.008
# A jog's steps against each other: nearby poses sag alike, so the difference is finer.
STEP_TOLERANCE_M = 0.004
UNCHANGED_RAD = 0.005  # a refused move: the arm does not move at all


@pytest.fixture
def server():
    s = SimServer()
    yield s
    code, log = s.stop()
    assert code == 0, log[-2000:]


@pytest.fixture
def sim(server):
    with ArmPlannerClient(server.address, timeout_s=10.0) as c:
        c.home()
        yield c


def truth_joints(c):
    return list(c.sim_truth(events_after=2**63).joints_rad)


def truth_gripper(c, jaw_m):
    fk = c.fk(truth_joints(c)[:4], jaw_opening_m=jaw_m)
    return (fk.gripper_center.x_m, fk.gripper_center.y_m, fk.gripper_center.z_m), fk.tilt_rad


def watched(c):
    stream = c.watch(20.0)
    state = next(iter(stream))
    stream.cancel()
    return state


def neutral(c):
    return [j.neutral_rad for j in c.model().joints]


def run(stream):
    events = list(stream)
    assert events and events[-1].final, "the stream must end with a final event"
    return events


def assert_refused(c, make_stream, code, words):
    """The call fails with `code` before any event and the arm does not move."""
    before = truth_joints(c)
    events = []
    with pytest.raises(ArmplanError) as e:
        for ev in make_stream():
            events.append(ev)
    assert e.value.code == code, e.value
    assert words in e.value.details, e.value.details
    assert not events, events
    wait_sim_s(c, 0.6)
    after = truth_joints(c)
    assert max(abs(a - b) for a, b in zip(before, after)) < UNCHANGED_RAD, (before, after)
    assert c.sim_truth().unsafe_commands == 0


def test_move_to_joints_reaches_the_goal_by_the_twin_and_streams_progress(sim):
    n = neutral(sim)
    goal = [0.7, n[1] + 0.2, n[2] - 0.3, 0.4]
    events = run(sim.move_to_joints(goal, jaw_opening_m=0.05))
    final = events[-1]
    assert final.outcome == pb.MOVE_OUTCOME_SUCCEEDED, final.message
    assert events[0].state == pb.MOVE_STATE_ACCEPTED and events[0].trajectory.points
    assert list(events[0].trajectory.points[-1].positions_rad) == pytest.approx(goal, abs=1e-9)
    moving = [e for e in events if e.state == pb.MOVE_STATE_MOVING]
    assert len(moving) > 5
    fractions = [e.fraction_done for e in moving]
    assert fractions == sorted(fractions) and fractions[-1] == pytest.approx(1.0)
    assert all(0 <= e.tracking_error_rad < 0.25 for e in moving)
    wait_sim_s(sim, 0.6)
    truth = truth_joints(sim)
    for q, g in zip(truth[:4], goal):
        assert abs(q - g) < GOAL_TOLERANCE_RAD, (truth, goal)
    assert final.jaw_opening_m == pytest.approx(0.05, abs=0.004)
    # WatchState agrees with the twin, and the arm stays homed after a finished move.
    state = watched(sim)
    assert state.homed and not state.busy
    for q, t in zip(state.joints_rad[:4], truth[:4]):
        assert abs(q - t) < 0.01, (list(state.joints_rad), truth)
    assert sim.sim_truth().unsafe_commands == 0


def level_height(c, x, y, jaw_m):
    ik = c.ik(x, y, jaw_opening_m=jaw_m, front_only=True)
    return ik.solutions[0].gripper_center.z_m


def test_move_to_point_puts_the_gripper_centre_there(sim):
    # 3 cm above where a level gripper would be at this reach: it has to tilt.
    target = (0.20, -0.08, level_height(sim, 0.20, -0.08, 0.072) + 0.03)
    final = run(sim.move_to_point(target, max_tilt_rad=0.35))[-1]
    assert final.outcome == pb.MOVE_OUTCOME_SUCCEEDED, final.message
    wait_sim_s(sim, 0.6)
    p, tilt = truth_gripper(sim, final.jaw_opening_m)
    assert math.dist(p, target) < POINT_TOLERANCE_M, (p, target)
    assert abs(tilt) < 0.35 + 0.02
    # Level: the four-vector model sets the height for a reach; a target there is reached with
    # the gripper level.
    level = (0.24, 0.05, level_height(sim, 0.24, 0.05, final.jaw_opening_m))
    final = run(sim.move_to_point(level))[-1]
    assert final.outcome == pb.MOVE_OUTCOME_SUCCEEDED, final.message
    wait_sim_s(sim, 0.6)
    p, tilt = truth_gripper(sim, final.jaw_opening_m)
    assert math.dist(p, level) < POINT_TOLERANCE_M, (p, level)
    assert abs(tilt) < 0.02 + 0.01, tilt


def planned(c, start, goal, **options):
    r = c.plan(start, joints_rad=goal, **options)
    assert r.code == pb.PLAN_CODE_SUCCESS, r.message
    return r.trajectory


def test_every_refusal_leaves_the_joints_unchanged(sim):
    n = neutral(sim)
    here = truth_joints(sim)[:4]
    far = [0.9, n[1] + 0.1, n[2] - 0.2, 0.0]
    # The first point 0.2 rad from the measured base yaw.
    off = list(here)
    off[0] += 0.2
    assert_refused(sim, lambda: sim.execute_trajectory(planned(sim, off, far)),
                   "FAILED_PRECONDITION", "START_MISMATCH")
    # A joint goal beyond the elbow's limit.
    elbow = sim.model().joints[2]
    beyond = list(here)
    beyond[2] = elbow.max_rad + 0.1
    assert_refused(sim, lambda: sim.move_to_joints(beyond), "OUT_OF_RANGE", "elbow")
    # Twice as fast as planned: the speeds break the velocity limits.
    fast = planned(sim, here, far)
    for p in fast.points:
        p.time_from_start_s /= 3
        p.velocities_rad_per_s[:] = [3 * v for v in p.velocities_rad_per_s]
    fast.duration_s /= 3
    assert_refused(sim, lambda: sim.execute_trajectory(fast), "OUT_OF_RANGE", "_LIMIT")
    # From rest to 1 rad/s in 10 ms: the acceleration limit.
    jerk = pb.JointTrajectory(duration_s=0.01)
    jerk.points.add(time_from_start_s=0.0, positions_rad=here, velocities_rad_per_s=[0] * 4)
    jerk.points.add(time_from_start_s=0.01, positions_rad=[here[0] + 0.005] + here[1:],
                    velocities_rad_per_s=[1.0, 0, 0, 0])
    assert_refused(sim, lambda: sim.execute_trajectory(jerk), "OUT_OF_RANGE",
                   "ACCELERATION_LIMIT")
    # Planned without the post, executed with it in the scene: re-checked, it collides.
    swing_to = list(here)
    swing_to[0] = -0.9
    swing = planned(sim, here, swing_to)
    fk = sim.fk(here[:1] + here[1:])
    r = math.hypot(fk.gripper_center.x_m, fk.gripper_center.y_m)
    post = sim.scene(cylinders=[{"name": "post", "x_m": r * math.cos(-0.45),
                                 "y_m": r * math.sin(-0.45), "z_min_m": -0.1, "z_max_m": 0.5,
                                 "radius_m": 0.02}])
    assert_refused(sim, lambda: sim.execute_trajectory(swing, scene=post),
                   "FAILED_PRECONDITION", "post")
    # Malformed: NaN and a wrong joint count.
    assert_refused(sim, lambda: sim.move_to_joints([0, math.nan, 0, 0]), "INVALID_ARGUMENT",
                   "joints_rad")
    assert_refused(sim, lambda: sim.move_to_point((math.inf, 0, 0)), "INVALID_ARGUMENT",
                   "target")
    # Out of reach.
    assert_refused(sim, lambda: sim.move_to_point((0.9, 0, 0.1), max_tilt_rad=1.0),
                   "OUT_OF_RANGE", "target")
    # And then the same arm still moves.
    assert run(sim.move_to_joints(far))[-1].outcome == pb.MOVE_OUTCOME_SUCCEEDED


def test_refused_while_a_grab_runs_and_before_home(server):
    with ArmPlannerClient(server.address, timeout_s=10.0) as c:
        n = neutral(c)
        goal = [0.5] + n[1:4]
        assert_refused(c, lambda: c.move_to_joints(goal), "FAILED_PRECONDITION", "not homed")
        c.home()
        grab = c.grab(nearest=True, place_m=(0.22, -0.12, 0.0))
        it = iter(grab)
        first = next(it)
        assert first.state == pb.GRAB_STATE_APPROACH, first
        with pytest.raises(ArmplanError) as e:
            list(c.move_to_joints(goal))
        assert e.value.code == "FAILED_PRECONDITION" and "already running" in e.value.details
        c.stop()
        list(it)
        assert c.sim_truth().unsafe_commands == 0


def test_stop_preempts_a_long_execute_trajectory(sim):
    here = truth_joints(sim)[:4]
    goal = list(here)
    goal[0] = 1.4
    slow = planned(sim, here, goal, velocity_scaling=0.1, acceleration_scaling=0.3)
    assert slow.duration_s > 3
    events = []
    done = threading.Event()

    def follow():
        for e in sim.execute_trajectory(slow):
            events.append(e)
        done.set()

    threading.Thread(target=follow, daemon=True).start()
    deadline = time.monotonic() + 60  # bounds a hang
    while not any(e.fraction_done > 0.25 for e in events) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert sim.stop().motion_was_running
    assert done.wait(30.0), "the stream did not end after Stop"
    final = events[-1]
    assert final.final and final.outcome == pb.MOVE_OUTCOME_STOPPED, final
    assert 0.25 < final.fraction_done < 0.9, final.fraction_done
    wait_sim_s(sim, 1.0)
    a = truth_joints(sim)
    wait_sim_s(sim, 1.0)
    b = truth_joints(sim)
    assert max(abs(x - y) for x, y in zip(a, b)) < 0.01, (a, b)  # at rest, holding
    assert abs(b[0] - goal[0]) > 0.3, (b, goal)  # it did not go on to the goal
    assert abs(b[0] - final.joints_rad[0]) < 0.08, (b, list(final.joints_rad))
    assert not watched(sim).homed  # a stopped arm needs Home before the next move
    with pytest.raises(ArmplanError) as e:
        list(sim.move_to_joints(here))
    assert e.value.code == "FAILED_PRECONDITION"


def armctl(server, *args, timeout_s=60):
    return subprocess.run([*ARMCTL, "--server", server.address, *args], capture_output=True,
                          text=True, timeout=timeout_s)


def test_armctl_execute_runs_what_armctl_plan_json_wrote(server, sim):
    here = truth_joints(sim)[:4]
    goal = [-0.6, here[1] + 0.15, here[2] - 0.25, 0.3]
    # Fixed-point text: argparse takes "-1e-23" for an option.
    plan = armctl(server, "--json", "plan", "--joints", *(f"{q:.6f}" for q in goal),
                  "--start", *(f"{q:.6f}" for q in here))
    assert plan.returncode == 0, plan.stderr
    with tempfile.NamedTemporaryFile("w", suffix=".json") as f:
        f.write(plan.stdout)
        f.flush()
        r = armctl(server, "execute", f.name)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ACCEPTED" in r.stdout and "SUCCEEDED" in r.stdout, r.stdout
    wait_sim_s(sim, 0.6)
    truth = truth_joints(sim)
    for q, g in zip(truth[:4], goal):
        assert abs(q - g) < GOAL_TOLERANCE_RAD, (truth, goal)
    # A file that is no plan: a usage error, nothing sent.
    with tempfile.NamedTemporaryFile("w", suffix=".json") as f:
        json.dump({"code": "PLAN_CODE_NO_IK_SOLUTION", "trajectory": {}}, f)
        f.flush()
        bad = armctl(server, "execute", f.name)
    assert bad.returncode == 2 and "successful plan" in bad.stderr, bad.stderr


def test_armctl_move_joints_and_to(server, sim):
    r = armctl(server, "move", "joints", "0.3", "0.1", "1.3", "0", "--jaw", "0.06")
    assert r.returncode == 0, r.stdout + r.stderr
    truth = truth_joints(sim)
    for q, g in zip(truth[:4], [0.3, 0.1, 1.3, 0]):
        assert abs(q - g) < GOAL_TOLERANCE_RAD, truth
    target = (0.2, 0.05, level_height(sim, 0.2, 0.05, 0.06) - 0.02)
    r = armctl(server, "move", "to", *map(str, target), "--tilt-max", "0.4")
    assert r.returncode == 0, r.stdout + r.stderr
    wait_sim_s(sim, 0.6)
    p, _ = truth_gripper(sim, 0.06)
    assert math.dist(p, target) < POINT_TOLERANCE_M, p
    r = armctl(server, "move", "to", "0.9", "0", "0.1")
    assert r.returncode == 1 and "OUT_OF_RANGE" in r.stderr, r.stderr


def tmux(*args):
    return subprocess.run(["tmux", *args], capture_output=True, text=True, timeout=10)


@pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux")
def test_armctl_jog_in_a_real_terminal(server, sim):
    """armctl jog in a tmux pane: three key presses move the gripper by three steps, one turns
    the wrist, one opens the jaws (judged by the twin), q (and, again, Ctrl-C) stops the arm and
    exits, and the shell's terminal is cooked again."""
    before, _ = truth_gripper(sim, None)
    q0 = truth_joints(sim)
    session = f"armplan_jog_{os.getpid()}"
    sock = f"armplan_jog_{os.getpid()}"
    env = " ".join(f"{k}={v}" for k, v in (("PYTHONPATH", os.environ["PYTHONPATH"]),))
    stty = tempfile.NamedTemporaryFile("r", suffix=".stty")
    stty2 = tempfile.NamedTemporaryFile("r", suffix=".stty")
    tmux("-L", sock, "new-session", "-d", "-s", session, "-x", "160", "-y", "40",
         "bash --norc --noprofile")
    try:
        cmd = f"{env} {' '.join(ARMCTL)} --server {server.address} jog --step 0.01"
        tmux("-L", sock, "send-keys", "-t", session, cmd, "Enter")

        def screen():
            return tmux("-L", sock, "capture-pane", "-p", "-t", session).stdout

        def wait_for(text, timeout_s=30):
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                s = screen()
                if text in s:
                    return s
                time.sleep(0.1)
            raise AssertionError(f"{text!r} never appeared:\n{screen()}")

        wait_for("q quits")
        for n, key in enumerate(("w", "w", "a", "]", "o"), start=1):
            tmux("-L", sock, "send-keys", "-t", session, key)
            wait_for(f"[#{n} {key}: SUCCEEDED]")  # the status line counts the steps
        tmux("-L", sock, "send-keys", "-t", session, "q")
        wait_for("stopped; gripper at")
        modes = []
        for n, (quit_key, stty_file) in enumerate((("q", stty), ("C-c", stty2))):
            if n == 1:  # again, left with Ctrl-C (raw mode hands it over as a byte)
                tmux("-L", sock, "send-keys", "-t", session, "clear", "Enter")
                # The first run's "q quits" must be gone before the second's is waited for.
                deadline = time.monotonic() + 30
                while "q quits" in screen() and time.monotonic() < deadline:
                    time.sleep(0.1)
                tmux("-L", sock, "send-keys", "-t", session, cmd, "Enter")
                wait_for("q quits")
                tmux("-L", sock, "send-keys", "-t", session, quit_key)
                wait_for("stopped; gripper at")
            tmux("-L", sock, "send-keys", "-t", session, f"stty -a > {stty_file.name}", "Enter")
            deadline = time.monotonic() + 10
            while not open(stty_file.name).read() and time.monotonic() < deadline:
                time.sleep(0.1)
            modes.append(open(stty_file.name).read().split())
    finally:
        tmux("-L", sock, "kill-server")
    for m in modes:  # cooked again, not raw
        assert "icanon" in m and "echo" in m and "isig" in m, m
    wait_sim_s(sim, 0.6)
    after, _ = truth_gripper(sim, None)
    moved = [a - b for a, b in zip(after, before)]
    assert moved == pytest.approx([0.02, 0.01, 0.0], abs=STEP_TOLERANCE_M), (before, after)
    # `]` turned the wrist by its 0.1 rad step; `o` opened the jaws by 5 mm (seed Fig. 6:
    # opening = 2 (e + L sin(gripper angle))).
    q1 = truth_joints(sim)
    assert q1[3] - q0[3] == pytest.approx(0.1, abs=0.02), (q0, q1)
    m = sim.model()

    def jaw(q):
        return 2 * (m.pivot_offset_m + m.finger_length_m * math.sin(q[4]))
    assert jaw(q1) - jaw(q0) == pytest.approx(0.005, abs=0.002), (q0, q1)
    assert sim.sim_truth().unsafe_commands == 0


def test_moves_are_token_gated(tmp_path):
    token = tmp_path / "token"
    token.write_text("move-secret-0123456789\n")
    s = SimServer("--auth-token-file", str(token))
    try:
        with ArmPlannerClient(s.address, timeout_s=10.0) as anonymous, \
                ArmPlannerClient(s.address, timeout_s=10.0,
                                 token="move-secret-0123456789") as c:
            c.home()
            here = truth_joints(c)[:4]
            goal = [0.4] + here[1:]
            for call in (lambda: anonymous.move_to_joints(goal),
                         lambda: anonymous.move_to_point((0.2, 0.0, 0.15), max_tilt_rad=0.5),
                         lambda: anonymous.execute_trajectory(planned(c, here, goal))):
                assert_refused(c, call, "UNAUTHENTICATED", "")
            assert run(c.move_to_joints(goal))[-1].outcome == pb.MOVE_OUTCOME_SUCCEEDED
    finally:
        code, log = s.stop()
    assert code == 0, log[-2000:]
    assert "move-secret" not in log

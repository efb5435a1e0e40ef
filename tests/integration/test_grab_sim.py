"""The grab in the MuJoCo twin: a real `armplan-server --sim` process and the real Python client,
judged by the twin's ground truth (GetSimTruth), not by what the server says about itself.

Each test starts its own server (its own twin) so one test's arm pose or fault cannot leak into
the next. --sim-speed 2: the twin steps at twice real time, which the server's control loop (50 Hz
of wall time) still tracks; every condition below is judged on simulated physics.
"""
import math
import tempfile
import time

import pytest

from conftest import ARMCTL, Server, wait_sim_s
from armplan import ArmPlannerClient, ArmplanError
from armplan._generated import pb

SPEED = "2"
PLACE = (0.22, -0.12, 0.0)  # arm base frame; the default scene's cylinder stands at (0.22, 0.12)


class SimServer(Server):
    """Server with --sim; its log goes to a file (a grab logs every transition, and a full pipe
    would block the server)."""

    def __init__(self, *extra_args, client_options=None):
        """client_options: ArmPlannerClient keywords the readiness check needs (TLS)."""
        self.client_options = client_options or {}
        self.log = tempfile.NamedTemporaryFile("w+", prefix="armplan_sim_", suffix=".log")
        import subprocess
        from conftest import CONFIG, SERVER_BIN
        self.proc = subprocess.Popen(
            [SERVER_BIN, "--config", CONFIG, "--listen", "127.0.0.1:0", "--sim",
             "--sim-speed", SPEED, *extra_args],
            stdout=subprocess.PIPE, stderr=self.log, text=True)
        self.address = self._wait_listening(timeout_s=30.0)
        self._wait_serving(timeout_s=20.0)

    def _stderr_text(self):
        self.log.seek(0)
        return self.log.read()

    def stop(self, sig=None):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=15)
            except Exception:  # noqa: BLE001 - a hung server is killed, the test then fails
                self.proc.kill()
                self.proc.wait()
        self.log.seek(0)
        text = self.log.read()
        self.log.close()
        return self.proc.returncode, text


@pytest.fixture
def sim():
    s = SimServer()
    with ArmPlannerClient(s.address, timeout_s=10.0) as c:
        c.home()
        yield c
    code, log = s.stop()
    assert code == 0, log[-2000:]


def neutral(c):
    return [j.neutral_rad for j in c.model().joints]


def cylinder(truth, name="cylinder0"):
    return next(o for o in truth.objects if o.name == name)


def run_grab(c, **kwargs):
    events = list(c.grab(**kwargs))
    assert events and events[-1].final, "the stream must end with a final event"
    return events


def wait_for_state(stream_iter, state):
    for e in stream_iter:
        if e.state == state:
            return e
    raise AssertionError(f"the grab never entered {pb.GrabState.Name(state)}")


def joints(c):
    return list(c.sim_truth(events_after=2**63).joints_rad)


def assert_holds(c, at_stop):
    """The arm comes to rest near where it was stopped (it does not go on toward a goal, and it
    does not slump) and then stays there."""
    wait_sim_s(c, 1.0)  # the hold absorbs the arm's momentum
    b = joints(c)
    wait_sim_s(c, 1.0)
    d = joints(c)
    assert max(abs(x - y) for x, y in zip(at_stop, d)) < 0.08, (at_stop, d)
    assert max(abs(x - y) for x, y in zip(b, d)) < 0.01, (b, d)


def wait_moving(c, timeout_s=60.0):
    """Waits until the arm moves (its joints change by over 5 mrad in 0.2 simulated seconds) and
    returns the joints then. A grab plans before it moves (longer on a loaded machine, and under
    ASan), so a fixed sleep after APPROACH may end before the arm sets off."""
    deadline = time.monotonic() + timeout_s
    a = joints(c)
    while True:
        wait_sim_s(c, 0.2)
        b = joints(c)
        if max(abs(x - y) for x, y in zip(a, b)) > 0.005:
            return b
        assert time.monotonic() < deadline, f"expected the arm moving: {a} then {b}"
        a = b


def test_a_live_scan_names_the_arm_itself_and_chooses_the_cylinder(sim):
    # At neutral the upper arm crosses the scan plane next to the yaw axis: a ~22 mm "cylinder".
    res = sim.detect()
    arm = [t for t in res.targets if t.verdict == "arm"]
    assert arm, [(t.verdict, t.reach_m) for t in res.targets]
    assert all(not t.graspable and t.reach_m < 0.08 for t in arm), arm
    assert "the arm itself" in arm[0].reason, arm[0].reason
    chosen = res.targets[res.chosen_index]
    assert chosen.graspable
    assert math.hypot(chosen.center_arm.x_m - 0.22, chosen.center_arm.y_m - 0.12) < 0.01, chosen


def test_full_grab_places_the_cylinder_upright_and_the_arm_ends_at_neutral(sim):
    start = cylinder(sim.sim_truth())
    assert math.hypot(start.position.x_m - 0.22, start.position.y_m - 0.12) < 0.005
    events = run_grab(sim, nearest=True, place_m=PLACE)
    final = events[-1]
    assert final.outcome == pb.GRAB_OUTCOME_SUCCEEDED, final.message
    states = [e.state for e in events]
    for s in (pb.GRAB_STATE_APPROACH, pb.GRAB_STATE_GRIP, pb.GRAB_STATE_LIFT, pb.GRAB_STATE_PLACE, pb.GRAB_STATE_RELEASE, pb.GRAB_STATE_NEUTRAL):
        assert s in states, f"{pb.GrabState.Name(s)} missing from {states}"
    wait_sim_s(sim, 2.0)  # let it come to rest
    truth = sim.sim_truth()
    cyl = cylinder(truth)
    # At the place position (the gripper centre's error plus the jaws' play), upright, free.
    assert math.hypot(cyl.position.x_m - PLACE[0], cyl.position.y_m - PLACE[1]) < 0.025, cyl
    assert cyl.tilt_rad < 0.1 and not cyl.tipped and not cyl.grasped, cyl
    assert cyl.speed_m_per_s < 0.01, cyl
    kinds = [e.kind for e in truth.events]
    assert "grasped" in kinds and "tipped" not in kinds, kinds
    # Never pushed: not before the grip (the target is an obstacle until the jaws are around
    # it), not by the retreat after the release (the placed cylinder is one on the way back).
    assert not any(e.kind == "pushed" and e.object == "cylinder0" for e in truth.events), \
        [(e.time_s, e.kind, e.object, e.detail) for e in truth.events]
    # The grab's own look after the release saw it there.
    assert any(e.condition == "placed_upright" for e in events), [e.condition for e in events]
    assert "from the place point" in final.message, final.message
    assert not any(e.kind == "collision" and "ground" in e.detail for e in truth.events), kinds
    assert truth.unsafe_commands == 0, [e.detail for e in truth.events if e.kind == "unsafe_command"]
    # The arm is back at neutral (the gripper at its neutral opening too).
    for q, q0 in zip(truth.joints_rad, neutral(sim)):
        assert abs(q - q0) < 0.06, (list(truth.joints_rad), neutral(sim))


def test_armctl_grab_nearest_prints_each_state_and_where_the_cylinder_ended(sim):
    import subprocess
    r = subprocess.run([*ARMCTL, "--server", sim.address, "grab", "--nearest",
                        "--place", *map(str, PLACE)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    order = [s for s in ("APPROACH", "GRIP", "LIFT", "PLACE", "RELEASE", "NEUTRAL")
             if any(f" {s} " in f" {line} " for line in lines)]
    assert order == ["APPROACH", "GRIP", "LIFT", "PLACE", "RELEASE", "NEUTRAL"], r.stdout
    assert any(line.startswith("outcome: SUCCEEDED") for line in lines), r.stdout
    where = [line for line in lines if line.startswith("sim: cylinder0 at (")]
    assert len(where) == 1 and "(upright)" in where[0], r.stdout
    x, y = (float(v) for v in where[0].split("(")[1].split(")")[0].split(",")[:2])
    assert math.hypot(x - PLACE[0], y - PLACE[1]) < 0.025, where[0]


def test_armctl_fault_injects_and_refuses_a_bad_one(sim):
    import subprocess

    def armctl(*args):
        return subprocess.run([*ARMCTL, "--server", sim.address, *args],
                              capture_output=True, text=True, timeout=30)
    r = armctl("fault", "lidar-garble", "--count", "1")
    assert r.returncode == 0 and "injected lidar-garble" in r.stdout, r.stdout + r.stderr
    assert sim.detect().targets  # the driver asked again behind the garbled reply
    r = armctl("fault", "alarm", "--servo", "1", "--alarm-bits", "0x08")
    assert r.returncode == 1 and "INVALID_ARGUMENT" in r.stderr and "alarm_bits" in r.stderr, r.stderr
    r = armctl("fault", "unplug")
    assert r.returncode == 2, r.stderr
    r = armctl("truth")
    assert r.returncode == 0 and "unsafe commands 0" in r.stdout, r.stdout + r.stderr


def test_a_target_out_of_reach_is_refused_with_a_reason_and_nothing_moves(sim):
    before = list(sim.sim_truth().joints_rad)
    with pytest.raises(ArmplanError) as e:
        run_grab(sim, point_m=(0.60, 0.0, 0.0))
    assert e.value.code == "OUT_OF_RANGE", e.value
    assert "0.600" in e.value.details, e.value.details  # names the target
    with pytest.raises(ArmplanError) as e:
        run_grab(sim, nearest=True, place_m=(0.0, 0.7, 0.0))
    assert e.value.code == "OUT_OF_RANGE" and "place" in e.value.details, e.value
    after = list(sim.sim_truth().joints_rad)
    assert max(abs(a - b) for a, b in zip(before, after)) < 0.01, (before, after)
    assert not any(e.kind in ("pushed", "tipped", "grasped") for e in sim.sim_truth().events)


def test_a_miss_is_retried_then_reported_and_the_arm_returns_to_neutral(sim):
    # A point with nothing there: modelled as a default cylinder, the jaws close on air.
    events = run_grab(sim, point_m=(0.20, -0.14, 0.0), place_m=PLACE, max_grip_attempts=2)
    final = events[-1]
    assert final.outcome == pb.GRAB_OUTCOME_MISSED, final.message
    assert final.grip_attempts == 2, final
    grips = [e for e in events if e.state == pb.GRAB_STATE_GRIP]
    assert len(grips) == 2, [pb.GrabState.Name(e.state) for e in events]
    assert any(e.state == pb.GRAB_STATE_APPROACH and e.previous_state == pb.GRAB_STATE_GRIP for e in events), \
        "a miss backs off to APPROACH before the second attempt"
    truth = sim.sim_truth()
    cyl = cylinder(truth)
    assert math.hypot(cyl.position.x_m - 0.22, cyl.position.y_m - 0.12) < 0.005, cyl
    for q, q0 in zip(truth.joints_rad, neutral(sim)):
        assert abs(q - q0) < 0.06, list(truth.joints_rad)


def test_stop_mid_motion_halts_the_arm_where_it_is(sim):
    stream = iter(sim.grab(nearest=True, place_m=PLACE))
    wait_for_state(stream, pb.GRAB_STATE_APPROACH)
    wait_moving(sim)  # under way toward the target
    r = sim.stop(mode="hold")
    at_stop = joints(sim)
    assert r.motion_was_running
    rest = list(stream)
    assert rest and rest[-1].final and rest[-1].outcome == pb.GRAB_OUTCOME_STOPPED, rest[-1:]
    assert_holds(sim, at_stop)
    # It stopped short of the grasp: nothing was grasped, and Home is needed again.
    assert not cylinder(sim.sim_truth()).grasped
    with pytest.raises(ArmplanError) as e:
        run_grab(sim, nearest=True, place_m=PLACE)
    assert e.value.code == "FAILED_PRECONDITION", e.value
    sim.home()


def test_a_servo_that_stops_answering_mid_grab_faults_into_a_safe_pose(sim):
    stream = iter(sim.grab(nearest=True, place_m=PLACE))
    wait_for_state(stream, pb.GRAB_STATE_APPROACH)
    wait_moving(sim)
    sim.inject_sim_fault("disconnect", servo_id=6)  # the wrist roll servo falls silent
    at_fault = joints(sim)
    rest = list(stream)
    final = rest[-1]
    assert final.final and final.outcome == pb.GRAB_OUTCOME_FAULTED, final
    assert any(e.state == pb.GRAB_STATE_FAULT for e in rest), rest
    assert "servo" in final.message, final.message
    # Safe pose: the arm holds where it was when the fault was declared (no slump onto the
    # ground), nothing tipped. Until then the other joints go on as commanded: on a loaded
    # machine the gripper, opening for the approach, went on by 0.1 rad past the injection's
    # joints before the silence was detected.
    fault = next(e for e in rest if e.state == pb.GRAB_STATE_FAULT)
    assert len(fault.joints_rad) == len(at_fault), fault
    assert_holds(sim, list(fault.joints_rad))
    truth = sim.sim_truth()
    assert not cylinder(truth).tipped
    assert not any(e.kind == "collision" and "ground" in e.detail for e in truth.events)
    # Still serving RPCs that need no servo; health says a device is down.
    assert sim.fk(neutral(sim)[:4]).gripper_center.x_m > 0
    deadline = time.monotonic() + 60  # bounds a hang; the health poll is 1 s of wall time
    while sim.health() != "NOT_SERVING" and time.monotonic() < deadline:
        time.sleep(0.1)
    assert sim.health() == "NOT_SERVING"
    # The servo back: health recovers and Home brings the arm out of FAULT.
    sim.inject_sim_fault("reconnect", servo_id=6)
    sim.home()
    assert sim.sim_truth().unsafe_commands == 0
    deadline = time.monotonic() + 60
    while sim.health() != "SERVING" and time.monotonic() < deadline:
        time.sleep(0.1)
    assert sim.health() == "SERVING"


def test_a_concurrent_grab_is_refused_while_one_runs(sim):
    stream = iter(sim.grab(nearest=True, place_m=PLACE))
    wait_for_state(stream, pb.GRAB_STATE_APPROACH)
    with pytest.raises(ArmplanError) as e:
        run_grab(sim, nearest=True, place_m=PLACE)
    assert e.value.code == "FAILED_PRECONDITION", e.value
    rest = list(stream)  # the first grab is unaffected
    assert rest[-1].outcome == pb.GRAB_OUTCOME_SUCCEEDED, rest[-1].message


def test_sim_rpcs_are_refused_outside_sim_mode():
    s = Server()
    try:
        with ArmPlannerClient(s.address) as c:
            with pytest.raises(ArmplanError) as e:
                c.sim_truth()
            assert e.value.code == "FAILED_PRECONDITION" and "--sim" in e.value.details
            with pytest.raises(ArmplanError) as e:
                c.inject_sim_fault("disconnect", servo_id=1)
            assert e.value.code == "FAILED_PRECONDITION"
    finally:
        s.stop()


def test_bad_sim_faults_are_invalid(sim):
    with pytest.raises(ArmplanError) as e:
        sim.inject_sim_fault("disconnect", servo_id=42)
    assert e.value.code == "NOT_FOUND", e.value
    with pytest.raises(ArmplanError) as e:
        sim.inject_sim_fault("drop-replies", servo_id=1, count=-1)
    assert e.value.code == "INVALID_ARGUMENT", e.value
    with pytest.raises(ArmplanError) as e:
        sim.inject_sim_fault("alarm", servo_id=1, alarm_bits=0x08)  # range: not a condition
    assert e.value.code == "INVALID_ARGUMENT", e.value
    assert "alarm_bits" in e.value.details


def test_a_target_pushed_slowly_across_the_reach_is_followed_and_grabbed():
    # config/scenes/sim_moving.yaml: carried at 5 mm/s toward the arm's right until touched.
    # Judged up to the lift: after placing, the retreat sometimes knocks this one over (the grasp
    # on a moving target sits off-centre in the jaws; docs/GRAB.md), which this does not cover.
    from conftest import ROOT
    s = SimServer("--scene", str(ROOT / "config" / "scenes" / "sim_moving.yaml"))
    try:
        with ArmPlannerClient(s.address, timeout_s=10.0) as c:
            c.home()
            before = cylinder(c.sim_truth())
            wait_sim_s(c, 1.0)  # 5 mm at 5 mm/s
            assert cylinder(c.sim_truth()).position.y_m < before.position.y_m - 0.002
            at_start = cylinder(c.sim_truth()).position
            at_grip = lifted = None
            events = []
            for e in c.grab(nearest=True, place_m=PLACE):
                events.append(e)
                if e.state == pb.GRAB_STATE_GRIP and at_grip is None:
                    at_grip = cylinder(c.sim_truth()).position
                if e.state == pb.GRAB_STATE_PLACE and lifted is None:
                    lifted = cylinder(c.sim_truth())
            final = events[-1]
            trace = [(pb.GrabState.Name(e.state), e.condition, e.message) for e in events]
            # The outcome must be what the twin shows after the release: SUCCEEDED only standing
            # at the place point; DROPPED (the retreat knocked it over, see above) only when it
            # is down. Either way the grab followed and caught it (below).
            placed = cylinder(c.sim_truth())
            assert final.final and final.outcome in (pb.GRAB_OUTCOME_SUCCEEDED,
                                                     pb.GRAB_OUTCOME_DROPPED), trace
            if final.outcome == pb.GRAB_OUTCOME_SUCCEEDED:
                assert not placed.tipped and placed.tilt_rad < 0.1, (placed, trace)
            else:
                assert placed.tipped or placed.tilt_rad > 0.3, (placed, trace)
            # Followed: it had moved on by the time the jaws closed, and they caught it: it is
            # held off the ground when the arm sets off to the place.
            assert at_grip is not None and at_grip.y_m < at_start.y_m - 0.005, (at_start, at_grip)
            assert lifted is not None and lifted.grasped, lifted
            assert lifted.position.z_m > at_start.z_m + 0.015, (at_start, lifted)
            assert lifted.tilt_rad < 0.15, lifted
    finally:
        code, log = s.stop()
        assert code == 0, log[-2000:]


def test_a_place_point_half_on_a_step_is_not_reported_succeeded(tmp_path):
    # A 6 mm static step below the scan plane (the LIDAR cannot see it, the planner is not told)
    # whose edge runs under the placed cylinder, 5 mm past the place point (a third of the
    # footprint on the step, its centre of mass over the ground): it cannot stand there and leans
    # or falls (a 20 mm step held the carried tube up and the arm faulted before RELEASE). With
    # the edge exactly under the place point the centre of mass stands over the edge itself and
    # the outcome is a coin toss: at the full-speed scalings the tube came to rest upright on the
    # step, 14 mm off, which the twin's truth counts as placed. The grab's look after the
    # release must say so: PLACED_OFF_TARGET or DROPPED with the numbers, never SUCCEEDED; the
    # twin's truth agrees that it is not standing at the place point.
    scene = tmp_path / "step.yaml"
    lx, ly = PLACE[0] + 0.10, PLACE[1]  # LIDAR frame: 0.10 m behind the yaw axis
    scene.write_text(
        "frame: lidar\n"
        "noise: {sigma_m: 0.005, bias_m: 0.0, seed: 42, max_range_m: 30.0}\n"
        "cylinders:\n  - {x_m: 0.32, y_m: 0.12, radius_m: 0.015}\n"
        f"boxes:\n  - {{x_m: {lx + 0.055:.3f}, y_m: {ly:.3f}, size_x_m: 0.10, size_y_m: 0.10, "
        "yaw_rad: 0.0, height_m: 0.006, static: true}\n"
        "walls:\n  - {x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}\n")
    s = SimServer("--scene", str(scene))
    try:
        with ArmPlannerClient(s.address, timeout_s=10.0) as c:
            c.home()
            events = run_grab(c, nearest=True, place_m=PLACE)
            final = events[-1]
            trail = [(pb.GrabState.Name(e.state), e.condition, e.message) for e in events]
            assert final.outcome != pb.GRAB_OUTCOME_SUCCEEDED, trail
            assert pb.GRAB_STATE_RELEASE in [e.state for e in events], trail
            wait_sim_s(c, 2.0)  # it comes to rest
            cyl = cylinder(c.sim_truth())
            off_m = math.hypot(cyl.position.x_m - PLACE[0], cyl.position.y_m - PLACE[1])
            if final.outcome == pb.GRAB_OUTCOME_DROPPED:
                assert "nothing upright" in final.message, final.message
            else:
                assert final.outcome == pb.GRAB_OUTCOME_PLACED_OFF_TARGET, trail
                assert "from the place point" in final.message, final.message
            # The truth: not standing upright at the place point.
            assert cyl.tipped or cyl.tilt_rad > 0.1 or off_m > 0.02, (cyl, final.message)
            # armctl names the outcome the same way the enum does.
            name = pb.GrabOutcome.Name(final.outcome).removeprefix("GRAB_OUTCOME_")
            assert name in ("PLACED_OFF_TARGET", "DROPPED"), name
    finally:
        code, log = s.stop()
        assert code == 0, log[-2000:]

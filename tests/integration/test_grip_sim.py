"""The gripper alone (Grip) and its tuning (`armctl grip tune`) in the MuJoCo twin: a real
`armplan-server --sim` and the real Python client, judged by the twin's truth (GetSimTruth: is
the cylinder held?), not by what the server says about itself.

On air: at the neutral pose nothing is between the jaws. On the object: a grab with a place
position is stopped as it reaches the place (PLACE -> RELEASE), which leaves the jaws around the
scene's cylinder standing on the ground, wherever the release's opening had got to.
"""
import json
import math
import shutil
import subprocess

import pytest

from conftest import ARMCTL, ROOT, wait_sim_s
from test_grab_sim import PLACE, SimServer, cylinder
from armplan import ArmPlannerClient, ArmplanError
from armplan._generated import pb

SIM_BUS = ROOT / "config" / "dynamixel_bus_sim.yaml"


@pytest.fixture
def sim():
    s = SimServer()
    with ArmPlannerClient(s.address, timeout_s=10.0) as c:
        c.home()
        c.address = s.address
        yield c
    code, log = s.stop()
    assert code == 0, log[-2000:]


def armctl(sim, *args, timeout_s=300):
    return subprocess.run([*ARMCTL, "--server", sim.address, *args], capture_output=True,
                          text=True, timeout=timeout_s)


def gripper_limits(c):
    g = c.model().joints[4]
    return g.min_rad, g.max_rad, g.neutral_rad


def stop_at_the_place(c):
    """Grab the scene's cylinder and Stop as the arm reaches the place: the jaws stay around it."""
    events = []
    stream = c.grab(nearest=True, place_m=PLACE)
    for e in stream:
        events.append(e)
        if e.condition == "at_place_position":
            c.stop(mode="hold")
    final = events[-1]
    assert final.final and final.outcome == pb.GRAB_OUTCOME_STOPPED, \
        [(pb.GrabState.Name(e.state), e.condition) for e in events]
    wait_sim_s(c, 1.0)
    truth = c.sim_truth()
    cyl = cylinder(truth)
    # Standing at the place, the gripper centre at its axis (the jaws around it).
    assert math.hypot(cyl.position.x_m - PLACE[0], cyl.position.y_m - PLACE[1]) < 0.025, cyl
    assert not cyl.tipped, cyl
    centre = c.fk(list(truth.joints_rad)[:4]).gripper_center
    assert math.hypot(centre.x_m - cyl.position.x_m, centre.y_m - cyl.position.y_m) < 0.012, \
        (centre, cyl.position)
    return cyl


def test_close_on_air_closes_fully_streams_samples_and_holds_nothing(sim):
    lo, _, neutral = gripper_limits(sim)
    samples, r = sim.grip_run("close")
    assert r.outcome == pb.GRIP_OUTCOME_CLOSED_ON_AIR, r.message
    assert r.load_threshold == 300  # the sim bus config's
    assert r.peak_load < 300, r
    assert abs(r.gripper_rad - lo) < 0.04, r
    # A sample a cycle, closing all the way from the neutral opening.
    assert len(samples) > 10, len(samples)  # 0.7 rad at 1.16 rad/s simulated, --sim-speed 2
    assert samples[0].gripper_rad > neutral - 0.1 and samples[-1].gripper_rad < lo + 0.04
    assert all(b.time_s > a.time_s for a, b in zip(samples, samples[1:]))
    assert max(s.load_toward_goal for s in samples) == r.peak_load
    truth = sim.sim_truth()
    assert abs(truth.joints_rad[4] - lo) < 0.04, list(truth.joints_rad)
    assert not cylinder(truth).grasped
    # Interactive: the tune asks before the air runs and waits for Enter.
    r = subprocess.run([*ARMCTL, "--server", sim.address, "grip", "tune", "--air-only", "--runs",
                        "1"], input="\n", capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "take everything out of the jaws. Press Enter when ready." in r.stdout, r.stdout
    assert "air run 1/1: CLOSED_ON_AIR" in r.stdout, r.stdout
    samples, r = sim.grip_run("open", jaw_opening_m=0.05)
    assert r.outcome == pb.GRIP_OUTCOME_OPENED, r.message
    assert abs(r.jaw_opening_m - 0.05) < 0.005, r  # within gripper_closed_tolerance_rad
    assert abs(sim.sim_truth().joints_rad[4] - r.gripper_rad) < 0.04


def test_grip_close_on_the_cylinder_holds_it_and_open_lets_go(sim):
    stop_at_the_place(sim)
    samples, r = sim.grip_run("open")
    assert r.outcome == pb.GRIP_OUTCOME_OPENED, r.message
    wait_sim_s(sim, 0.6)
    assert not cylinder(sim.sim_truth()).grasped
    samples, r = sim.grip_run("close")
    assert r.outcome == pb.GRIP_OUTCOME_HOLDING, r.message
    assert r.load_toward_goal >= 300 and r.load_threshold == 300, r
    lo, _, _ = gripper_limits(sim)
    assert r.gripper_rad > lo + 0.1, r  # stopped on the 30 mm cylinder, not at the closed limit
    assert 0.02 < r.jaw_opening_m < 0.04, r
    wait_sim_s(sim, 0.6)
    truth = sim.sim_truth()
    assert cylinder(truth).grasped, cylinder(truth)  # both paddles on it, by the twin
    assert not cylinder(truth).tipped
    # The request's threshold instead of the configured one.
    _, r = sim.grip_run("open")
    _, r = sim.grip_run("close", load_threshold=150)
    assert r.outcome == pb.GRIP_OUTCOME_HOLDING and r.load_threshold == 150, r.message
    _, r = sim.grip_run("open")
    wait_sim_s(sim, 0.6)
    assert not cylinder(sim.sim_truth()).grasped


def test_grip_tune_writes_a_threshold_that_separates_and_loads(sim, tmp_path):
    # On air at neutral (the object phase comes after the arm is at the cylinder).
    air_runs = tmp_path / "air.json"
    r = armctl(sim, "grip", "tune", "--air-only", "--yes", "--runs", "3",
               "--save-runs", str(air_runs))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no threshold: no counted object runs" in r.stdout, r.stdout
    stop_at_the_place(sim)
    bus = tmp_path / "bus.yaml"
    shutil.copy(SIM_BUS, bus)
    plot = tmp_path / "grip.png"
    object_runs = tmp_path / "object.json"
    r = armctl(sim, "grip", "tune", "--object-only", "--yes", "--runs", "3",
               "--load-runs", str(air_runs), "--save-runs", str(object_runs),
               "--write", str(bus), "--plot", str(plot))
    assert r.returncode == 0, r.stdout + r.stderr
    out = r.stdout
    assert "air (peak load over the closing range): 3 run(s)" in out, out
    assert "object (load at contact): 3 run(s)" in out, out
    assert "suggested threshold" in out and f"wrote {bus}" in out, out
    # The threshold separates the runs it measured.
    runs = json.loads(air_runs.read_text())["runs"] + json.loads(object_runs.read_text())["runs"]
    air = [x["value"] for x in runs if x["kind"] == "air"]
    obj = [x["value"] for x in runs if x["kind"] == "object"]
    assert len(air) == 3 and len(obj) == 3 and not any("excluded" in x for x in runs), runs
    threshold = int(out.split("suggested threshold ")[1].split(":")[0])
    assert max(air) < threshold <= min(obj), (air, obj, threshold)
    # The contacts were on the cylinder: short of the closed limit.
    lo, _, _ = gripper_limits(sim)
    assert all(x["gripper_rad"] > lo + 0.1 for x in runs if x["kind"] == "object"), runs
    assert plot.stat().st_size > 10000
    # Only the threshold's line changed; the comments stay.
    before, after = SIM_BUS.read_text().splitlines(), bus.read_text().splitlines()
    changed = [(a, b) for a, b in zip(before, after) if a != b]
    assert len(before) == len(after) and len(changed) == 1, changed
    assert f"gripper_load_threshold: {threshold}" in changed[0][1], changed
    assert "# present load" in changed[0][1], changed
    # Released at the end, still standing.
    wait_sim_s(sim, 0.6)
    cyl = cylinder(sim.sim_truth())
    assert not cyl.grasped and not cyl.tipped, cyl
    # The strict loader (grab_config.cc) takes the written file, and the grip then uses it.
    s = SimServer("--bus-config", str(bus))
    try:
        with ArmPlannerClient(s.address, timeout_s=10.0) as c:
            _, res = c.grip_run("close")
            assert res.outcome == pb.GRIP_OUTCOME_CLOSED_ON_AIR, res.message
            assert res.load_threshold == threshold, res
    finally:
        code, log = s.stop()
        assert code == 0, log[-2000:]


def test_grip_is_refused_while_a_grab_runs_and_stop_preempts_it(sim):
    stream = iter(sim.grab(nearest=True, place_m=PLACE))
    for e in stream:
        if e.state == pb.GRAB_STATE_APPROACH:
            break
    with pytest.raises(ArmplanError) as e:
        sim.grip_run("close")
    assert e.value.code == "FAILED_PRECONDITION", e.value
    assert "already running" in e.value.details and "a grab or home" in e.value.details, e.value
    r = armctl(sim, "grip", "open", timeout_s=30)
    assert r.returncode == 1 and "FAILED_PRECONDITION" in r.stderr, r.stdout + r.stderr
    # The refusals moved nothing: the grab opens the jaws from neutral (0.5 rad) to the
    # target's width + 20 mm (~0.26 rad) and holds them there; a close would have gone on to the
    # closed limit (-0.2 rad), an open back to neutral.
    lo, _, neutral = gripper_limits(sim)
    wait_sim_s(sim, 0.6)
    g = sim.sim_truth().joints_rad[4]
    assert lo + 0.3 < g < neutral - 0.15, g
    rest = list(stream)
    assert rest[-1].outcome == pb.GRAB_OUTCOME_SUCCEEDED, rest[-1].message
    # Stop preempts a grip: the jaws stop short of the closed limit and stay there.
    grip = iter(sim.grip("measure"))
    seen = 0
    for e in grip:
        seen += 1
        if seen == 5:
            sim.stop(mode="hold")
    assert e.HasField("result") and e.result.outcome == pb.GRIP_OUTCOME_STOPPED, e
    at_stop = sim.sim_truth().joints_rad[4]
    assert at_stop > lo + 0.2, at_stop
    wait_sim_s(sim, 1.0)
    assert abs(sim.sim_truth().joints_rad[4] - at_stop) < 0.02
    # Torque off: refused (Home first). The limp twin arm slumps onto the deck, so this test
    # ends here.
    sim.stop(mode="disable-torque")
    with pytest.raises(ArmplanError) as e:
        sim.grip_run("open")
    assert e.value.code == "FAILED_PRECONDITION" and "torque" in e.value.details, e.value


def test_bad_grip_requests_are_invalid_and_overlapping_runs_give_no_threshold(sim, tmp_path):
    for kwargs, field in (({"load_threshold": 0}, "load_threshold"),
                          ({"load_threshold": 2000}, "load_threshold"),
                          ({"jaw_opening_m": 0.5, "action": "open"}, "jaw_opening_m"),
                          ({"jaw_opening_m": 0.05}, "jaw_opening_m")):
        action = kwargs.pop("action", "close")
        with pytest.raises(ArmplanError) as e:
            sim.grip_run(action, **kwargs)
        assert e.value.code == "INVALID_ARGUMENT" and field in e.value.details, e.value
    # Through armctl: object runs (loaded) below the air's peaks: no threshold, nothing written.
    runs = tmp_path / "soft.json"
    runs.write_text(json.dumps({"runs": [{"kind": "object", "value": v, "samples": []}
                                         for v in (5, 9)]}))
    bus = tmp_path / "bus.yaml"
    shutil.copy(SIM_BUS, bus)
    r = armctl(sim, "grip", "tune", "--air-only", "--yes", "--runs", "2", "--load-runs",
               str(runs), "--write", str(bus))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "no threshold: the distributions overlap by" in r.stderr, r.stderr
    assert "object (load at contact): 2 run(s), min 5, median 7, max 9" in r.stdout, r.stdout
    assert bus.read_text() == SIM_BUS.read_text()
    r = sim.suggest_grip_threshold([100, 320], [300, 400])
    assert not r.separated and "overlap by 20" in r.message, r
    with pytest.raises(ArmplanError) as e:
        sim.suggest_grip_threshold([], [400])
    assert e.value.code == "INVALID_ARGUMENT"


@pytest.mark.parametrize("name", ["dynamixel_bus.yaml", "dynamixel_bus_sim.yaml"])
def test_write_threshold_changes_one_line_of_each_shipped_bus_config(tmp_path, name):
    import yaml
    from armplan.grip_cli import write_threshold
    path = tmp_path / name
    shutil.copy(ROOT / "config" / name, path)
    old, new = write_threshold(str(path), 412)
    before, after = (ROOT / "config" / name).read_text(), path.read_text()
    diff = [(a, b) for a, b in zip(before.splitlines(), after.splitlines()) if a != b]
    assert diff == [(old, new)], diff
    assert new.index("#") == old.index("#"), (old, new)  # the comment stays in its column
    assert yaml.safe_load(after)["grab"]["executor"]["gripper_load_threshold"] == 412
    assert yaml.safe_load(before) | {"grab": None} == yaml.safe_load(after) | {"grab": None}

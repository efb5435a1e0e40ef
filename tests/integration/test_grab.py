"""A grab in hardware mode: armplan-dxl-emulator and armplan-lidar-emulator on ptys, the server
started with --servo-port and --lidar-port, and the real armctl / Python client driving it."""
import os
import subprocess
import threading
import time

import pytest

from conftest import ARMCTL, ROOT, Server

LIDAR_EMULATOR = os.environ.get(
    "ARMPLAN_LIDAR_EMULATOR_BIN", str(ROOT / "build" / "drivers" / "hokuyo" / "armplan-lidar-emulator"))
DXL_EMULATOR = os.environ.get(
    "ARMPLAN_DXL_EMULATOR_BIN", str(ROOT / "build" / "drivers" / "dynamixel" / "armplan-dxl-emulator"))
SCENE = str(ROOT / "config" / "scenes" / "grab.yaml")
# The target of grab.yaml is 30 mm wide: the gripper servo meets it at 524 ticks.
OBJECT_TICKS = "524"


def _start_device(cmd, link):
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 10
    while not os.path.exists(link):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError(f"{cmd[0]} did not create {link}: {proc.stderr.read()}")
        time.sleep(0.05)
    return proc


def _bus_config(directory):
    """The reference bus settings with a reply allowance for a shared test machine (an emulator
    thread can be descheduled for tens of ms; a real USB2Dynamixel answers within the 4 ms)."""
    bus = (ROOT / "config" / "dynamixel_bus.yaml").read_text().replace(
        "latency_allowance_s: 0.004", "latency_allowance_s: 0.2")
    assert "0.2" in bus
    path = directory / "bus.yaml"
    path.write_text(bus)
    return str(path)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """The two emulated devices and a server on them; yields the server."""
    d = tmp_path_factory.mktemp("rig")
    dxl = _start_device([DXL_EMULATOR, "--link", str(d / "dxl"), "--gripper-object-ticks",
                         OBJECT_TICKS], str(d / "dxl"))
    lidar = _start_device([LIDAR_EMULATOR, "--link", str(d / "lidar"), "--scene", SCENE],
                          str(d / "lidar"))
    server = Server("--servo-port", str(d / "dxl"), "--lidar-port", str(d / "lidar"),
                    "--bus-config", _bus_config(d),
                    # the emulator's servos lag when its thread is descheduled on a loaded machine
                    "--max-tracking-error-rad", "0.8")
    yield server
    server.stop()
    for p in (dxl, lidar):
        p.terminate()
        p.wait(timeout=10)


def armctl(server, *args, timeout_s=120):
    return subprocess.run([*ARMCTL, "--server", server.address, *args],
                          capture_output=True, text=True, timeout=timeout_s)


@pytest.fixture
def client(rig):
    from armplan import ArmPlannerClient
    with ArmPlannerClient(rig.address, timeout_s=10.0) as c:
        yield c


def test_grab_nearest_runs_to_completion_with_armctl(rig):
    r = armctl(rig, "home")
    assert r.returncode == 0, r.stderr
    r = armctl(rig, "grab", "--nearest", "--place", "0.2", "0.12", "0", "--watch", "--rate", "2")
    # The emulated LIDAR's scene is static (no physics): the cylinder never arrives at the place
    # point, and the looks after the release say so. The grab runs to its end all the same: every
    # state, back to neutral, the outcome DROPPED with the numbers, armctl's exit status 1.
    assert r.returncode == 1, r.stdout + r.stderr
    lines = [l for l in r.stdout.splitlines() if not l.lstrip().startswith("watch")]
    # Each state printed as it happened, in the order of the state machine.
    order = ["APPROACH grab_accepted", "GRIP     at_grasp_pose", "LIFT     load_threshold_reached",
             "PLACE    lifted", "RELEASE  at_place_position", "NEUTRAL  released",
             "NEUTRAL  placed_object_missing", "NEUTRAL  at_neutral"]
    found = [next((i for i, l in enumerate(lines) if o in l), None) for o in order]
    assert None not in found, r.stdout
    assert found == sorted(found), r.stdout
    assert "outcome: DROPPED" in r.stdout and "nothing upright" in r.stdout, r.stdout
    # The target of the scene: 0.25 m in front of the arm.
    assert "target (0.25" in lines[found[0]] or "target (0.24" in lines[found[0]], lines[found[0]]
    assert any("watch" in l and "busy" in l for l in r.stdout.splitlines()), r.stdout


def test_unreachable_target_is_refused_with_a_reason(rig, client):
    from armplan import ArmplanError
    client.home()
    with pytest.raises(ArmplanError) as e:
        list(client.grab(point_m=(0.9, 0.0, 0.0)))
    assert e.value.code == "OUT_OF_RANGE"
    assert "too far" in e.value.details
    r = armctl(rig, "grab", "--point", "nan", "0", "0")
    assert r.returncode == 2  # armctl refuses NaN itself


def test_concurrent_grab_is_refused_and_stop_halts(rig, client):
    from armplan import ArmplanError, ArmPlannerClient
    client.home()
    events = []
    done = threading.Event()

    def first():
        with ArmPlannerClient(rig.address, timeout_s=10.0) as c:
            for e in c.grab(nearest=True):
                events.append(e)
        done.set()
    t = threading.Thread(target=first)
    t.start()
    deadline = time.monotonic() + 30
    while not events and time.monotonic() < deadline:
        time.sleep(0.02)
    assert events, "the first grab sent no event"
    with pytest.raises(ArmplanError) as e:
        list(client.grab(nearest=True))
    assert e.value.code == "FAILED_PRECONDITION"
    assert "already running" in e.value.details
    r = armctl(rig, "stop")
    assert r.returncode == 0, r.stderr
    assert "stopped the running motion" in r.stdout
    assert done.wait(10), "the grab did not end after Stop"
    t.join()
    last = events[-1]
    from armplan._generated import pb
    assert last.final and last.outcome == pb.GRAB_OUTCOME_STOPPED, last
    assert last.condition == "stop_requested"
    # Stopped means holding still, and not homed until Home.
    states = [s for _, s in zip(range(3), client.watch(rate_hz=10))]
    assert not states[-1].busy and not states[-1].homed
    assert max(abs(a - b) for a, b in zip(states[0].joints_rad, states[-1].joints_rad)) < 0.02
    with pytest.raises(ArmplanError) as e:
        list(client.grab(nearest=True))
    assert e.value.code == "FAILED_PRECONDITION" and "not homed" in e.value.details
    assert armctl(rig, "home").returncode == 0


def test_place_without_a_waiting_grab_is_a_precondition_failure(rig):
    r = armctl(rig, "place", "0.2", "0.1", "0")
    assert r.returncode == 1
    assert "FAILED_PRECONDITION" in r.stderr


def test_motion_rpcs_without_servos_are_unavailable(tmp_path):
    s = Server()
    try:
        r = subprocess.run([*ARMCTL, "--server", s.address, "home"],
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 1
        assert "UNAVAILABLE" in r.stderr and "--servo-port" in r.stderr
    finally:
        s.stop()


def test_motion_rpcs_without_the_token_move_nothing(tmp_path):
    """With a token set, Home, Grab and Place without it are UNAUTHENTICATED and the servos never
    leave where they are; Stop is still served; with the token Home moves the arm."""
    from armplan import ArmPlannerClient, ArmplanError
    token = "motion-token-0123456789abcdef"
    (tmp_path / "token").write_text(token + "\n")
    dxl = _start_device([DXL_EMULATOR, "--link", str(tmp_path / "dxl")], str(tmp_path / "dxl"))
    server = Server("--servo-port", str(tmp_path / "dxl"), "--bus-config", _bus_config(tmp_path),
                    "--auth-token-file",
                    str(tmp_path / "token"), "--max-tracking-error-rad", "0.8")
    try:
        with ArmPlannerClient(server.address, timeout_s=10.0, token=token) as owner, \
                ArmPlannerClient(server.address, timeout_s=10.0) as stranger:
            before = next(iter(owner.watch(rate_hz=10)))
            for call in (lambda: stranger.home(timeout_s=10),
                         lambda: list(stranger.grab(nearest=True, timeout_s=10)),
                         lambda: stranger.place((0.2, 0.1, 0.0))):
                with pytest.raises(ArmplanError) as e:
                    call()
                assert e.value.code == "UNAUTHENTICATED", e.value
            time.sleep(0.5)
            after = next(iter(owner.watch(rate_hz=10)))
            assert not after.busy and not after.homed
            assert [s.position_ticks for s in after.servos] == \
                [s.position_ticks for s in before.servos]
            stranger.stop()  # always allowed
            owner.home()
            homed = next(iter(owner.watch(rate_hz=10)))
            assert homed.homed
    finally:
        server.stop()
        dxl.terminate()
        dxl.wait(timeout=10)


def test_a_cancelled_slow_watch_gives_its_stream_slot_back_at_once(tmp_path):
    """--max-streams 1 and a WatchState at one state a minute: once the client cancels it, the
    next stream is admitted at once, not when the first one's minute is over."""
    from armplan import ArmPlannerClient, ArmplanError
    dxl = _start_device([DXL_EMULATOR, "--link", str(tmp_path / "dxl")], str(tmp_path / "dxl"))
    server = Server("--servo-port", str(tmp_path / "dxl"), "--bus-config", _bus_config(tmp_path),
                    "--max-streams", "1")
    try:
        with ArmPlannerClient(server.address, timeout_s=10.0) as c:
            slow = c.watch(rate_hz=1 / 60)
            next(iter(slow))
            slow.cancel()
            deadline = time.monotonic() + 10  # well inside the first stream's minute
            while True:
                again = c.watch(rate_hz=10)
                try:
                    state = next(iter(again))
                    break
                except ArmplanError as e:
                    assert e.code == "RESOURCE_EXHAUSTED", e
                    assert time.monotonic() < deadline, "the cancelled stream still holds its slot"
                    time.sleep(0.05)
                finally:
                    again.cancel()
            assert len(state.servos) > 0
    finally:
        server.stop()
        dxl.terminate()
        dxl.wait(timeout=10)


def test_a_servo_adapter_that_vanishes_and_comes_back_needs_no_restart(tmp_path):
    """The USB2Dynamixel unplugged and plugged back in: the emulator behind the servo port stops
    (its pty hangs up, its link goes), Home fails with UNAVAILABLE saying the port will be
    reopened, and once an emulator is back on the same link Home works with the same server."""
    from armplan import ArmPlannerClient, ArmplanError
    link = str(tmp_path / "dxl")
    dxl = _start_device([DXL_EMULATOR, "--link", link], link)
    server = Server("--servo-port", link, "--bus-config", _bus_config(tmp_path),
                    "--max-tracking-error-rad", "0.8")
    try:
        with ArmPlannerClient(server.address, timeout_s=10.0) as c:
            c.home()
            dxl.terminate()
            dxl.wait(timeout=10)
            with pytest.raises(ArmplanError) as e:
                c.home(timeout_s=10)
            assert e.value.code == "UNAVAILABLE", e.value
            assert "reopen" in e.value.details and link in e.value.details, e.value.details
            dxl = _start_device([DXL_EMULATOR, "--link", link], link)
            time.sleep(0.6)  # the bus reopens at most every 0.5 s
            c.home()
            assert next(iter(c.watch(rate_hz=10))).homed
    finally:
        server.stop()
        dxl.terminate()
        dxl.wait(timeout=10)

"""The flight recorder against a real server: `armplan-server --sim --record FILE` runs a grab
through the Python client, gets SIGTERM, and the file is read by the outside reader (the npm
package @mcap/core, in tests/integration/mcap_check.js), by our Python reader and by
`armctl replay`; the Record RPC starts and stops a recording and refuses what it must."""
import json
import math
import os
import pathlib
import shutil
import subprocess
import time

import pytest

from conftest import ARMCTL, ROOT, Server
from armplan import ArmPlannerClient, ArmplanError, mcap
from armplan._generated import pb
from test_grab_sim import PLACE, SimServer
from test_security import TOKEN, write_token

NODE_MODULES = os.environ.get("ARMPLAN_NODE_MODULES", str(ROOT / "scripts" / "node" / "node_modules"))
CHECK_JS = str(pathlib.Path(__file__).with_name("mcap_check.js"))
# The hub's standard channels in sim mode (server/view/channels.h; /robot_description joins them
# with the URDF) and the recorder's own two. Each carries messages during a grab.
CHANNELS = {"/tf", "/joint_states", "/scan", "/targets", "/plan", "/grab", "/truth", "/rpc",
            "/rpc/stream"}


def outside_reader(path, crash_path=None):
    """What @mcap/core reads in the file (mcap_check.js's JSON)."""
    node = shutil.which("node")
    assert node, "node is needed (scripts/bootstrap installs it)"
    assert os.path.isdir(os.path.join(NODE_MODULES, "@mcap", "core")), \
        f"@mcap/core missing under {NODE_MODULES} (scripts/bootstrap installs it)"
    r = subprocess.run([node, CHECK_JS, str(path), *([str(crash_path)] if crash_path else [])],
                       capture_output=True, text=True, timeout=60,
                       env={**os.environ, "NODE_PATH": NODE_MODULES})
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A --sim server recording from its start: Home, a refused IK, a grab; then SIGTERM."""
    path = tmp_path_factory.mktemp("record") / "grab.mcap"
    before_ns = time.time_ns()
    s = SimServer("--record", str(path))
    with ArmPlannerClient(s.address, timeout_s=30.0) as c:
        c.home()
        with pytest.raises(ArmplanError) as refused:
            c.ik(float("nan"), 0.0, 0.0)
        status = c.record("status")
        events = list(c.grab(nearest=True, place_m=PLACE))
    code, log = s.stop()  # SIGTERM
    after_ns = time.time_ns()
    assert code == 0, log[-2000:]
    return {"path": path, "events": events, "refused": refused.value, "status": status,
            "log": log, "span_ns": (before_ns, after_ns)}


def outcome(recorded):
    """The grab's outcome as the client saw it (on a loaded machine it may miss: the recording
    must say whatever happened)."""
    return pb.GrabOutcome.Name(recorded["events"][-1].outcome)


def test_the_grab_ran_to_its_end_while_recording(recorded):
    assert recorded["events"][-1].final, recorded["events"][-1]
    st = recorded["status"]
    assert st.recording and st.path == str(recorded["path"]), st
    assert "recorded " in recorded["log"] and str(recorded["path"]) in recorded["log"]


def test_the_outside_reader_finds_every_channel_and_consistent_counts(recorded, tmp_path):
    out = outside_reader(recorded["path"], tmp_path / "crash.mcap")
    topics = {c["topic"] for c in out["channels"]}
    assert CHANNELS <= topics, CHANNELS - topics
    assert all(c["message_encoding"] == "json" and c["schema_encoding"] == "jsonschema"
               for c in out["channels"]), out["channels"]
    assert out["undecodable"] == 0
    with_messages = {m["topic"] for m in out["messages"]}
    assert CHANNELS <= with_messages, CHANNELS - with_messages
    # The summary's Statistics against the messages the indexed reader found, and the stream
    # reader's walk from start to end.
    stats = out["statistics"]
    msgs = out["messages"]
    assert int(stats["message_count"]) == len(msgs) > 0
    assert stats["channel_count"] == len(out["channels"])
    assert stats["chunk_count"] == out["chunk_count"] > 0
    by_id = {}
    for m in msgs:
        by_id.setdefault(m["channel_id"], []).append(m)
    assert {int(k): int(v) for k, v in stats["channel_message_counts"].items()} == \
        {k: len(v) for k, v in by_id.items()}
    assert out["stream"]["error"] is None and out["stream"]["footer"] and out["stream"]["done"]
    assert out["stream"]["counts"] == {m["topic"]: len(v) for v in by_id.values() for m in v[:1]}
    assert out["data_section_crc"] == out["data_section_crc_computed"] != 0
    # Times: per channel non-decreasing and with consecutive sequence numbers, inside the
    # Statistics span, which lies inside the time the server ran.
    start, end = int(stats["message_start_time_ns"]), int(stats["message_end_time_ns"])
    lo, hi = recorded["span_ns"]
    assert lo <= start <= end <= hi
    for channel, ms in by_id.items():
        times = [int(m["log_time_ns"]) for m in ms]
        assert times == sorted(times), channel
        assert all(start <= t <= end for t in times), channel
        assert [m["sequence"] for m in ms] == list(range(len(ms))), channel
        assert all(lo <= int(m["publish_time_ns"]) <= hi for m in ms), channel
    # A recorder killed after its last chunk: every message of the chunks is still readable.
    crash = out["crash_stream"]
    assert crash["error"] is None and not crash["footer"], crash
    assert crash["counts"] == out["stream"]["counts"]
    ours = mcap.read(str(tmp_path / "crash.mcap"))
    assert not ours.complete and len(ours.messages) == len(msgs)


def test_rpc_channels_hold_each_call_and_every_grab_event(recorded):
    f = mcap.read(str(recorded["path"]))
    assert f.complete and f.statistics.message_count == len(f.messages)
    calls = [json.loads(m.data) for m in f.messages if m.channel.topic == "/rpc"]
    by_method = {}
    for c in calls:
        by_method.setdefault(c["method"], []).append(c)
    assert by_method["Home"][0]["status"] == "OK"
    ik = by_method["ComputeIk"][0]
    assert ik["status"] == "INVALID_ARGUMENT" and ik["status_code"] == 3
    assert ik["status_message"] == recorded["refused"].details
    assert ik["request"]["target"]["x_m"] == "NaN", ik["request"]
    grab = by_method["Grab"][0]
    assert grab["status"] == "OK" and grab["request"]["nearest"] is True
    assert math.isclose(grab["request"]["place"]["y_m"], PLACE[1])
    assert grab["responses"] == len(recorded["events"])
    assert grab["response"]["outcome"] == outcome(recorded)
    assert grab["duration_s"] > 0
    streamed = [json.loads(m.data) for m in f.messages if m.channel.topic == "/rpc/stream"]
    assert [s["index"] for s in streamed] == list(range(len(recorded["events"])))
    assert [s["message"]["state"] for s in streamed] == \
        [pb.GrabState.Name(e.state) for e in recorded["events"]]
    assert all(s["call_id"] == grab["call_id"] for s in streamed)


def test_armctl_replay_prints_the_grab_states_in_order_ending_in_the_outcome(recorded):
    env = {**os.environ}
    r = subprocess.run([*ARMCTL, "replay", str(recorded["path"])], capture_output=True,
                       text=True, timeout=30, env=env)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert "(complete)" in lines[0], lines[0]
    states = [line.split()[3] for line in lines if line.split()[2:3] == ["state"]]
    assert states == [pb.GrabState.Name(e.state).removeprefix("GRAB_STATE_")
                      for e in recorded["events"]], r.stdout
    grab_lines = [line for line in lines if line.split()[2:3] in (["state"], ["outcome"])]
    assert grab_lines[-1].split()[2:4] == \
        ["outcome", outcome(recorded).removeprefix("GRAB_OUTCOME_")], r.stdout
    assert any("rpc" in line and "ComputeIk -> INVALID_ARGUMENT" in line for line in lines)
    j = subprocess.run([*ARMCTL, "--json", "replay", str(recorded["path"])],
                       capture_output=True, text=True, timeout=30, env=env)
    t = json.loads(j.stdout)
    assert [e["state"] for e in t["timeline"] if e["kind"] == "state"] == states
    assert [e["time_s"] for e in t["timeline"]] == sorted(e["time_s"] for e in t["timeline"])
    assert t["timeline"][-1]["kind"] == "rpc" or t["timeline"][-1]["kind"] == "outcome"


def test_armctl_replay_refuses_a_file_that_is_not_mcap(tmp_path):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap file")
    r = subprocess.run([*ARMCTL, "replay", str(bad)], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "expected the MCAP magic" in r.stderr, r.stderr


def test_the_record_rpc_starts_stops_and_refuses(tmp_path):
    s = Server()
    try:
        with ArmPlannerClient(s.address, timeout_s=10.0) as c:
            assert not c.record("status").recording
            for bad, code in (("x.txt", "INVALID_ARGUMENT"),
                              (str(tmp_path / "no" / "dir.mcap"), "NOT_FOUND")):
                with pytest.raises(ArmplanError) as e:
                    c.record("start", bad)
                assert e.value.code == code, e.value
            with pytest.raises(ArmplanError) as e:
                c.record("stop")
            assert e.value.code == "FAILED_PRECONDITION"
            path = tmp_path / "rpc.mcap"
            started = c.record("start", str(path))
            assert started.recording and started.path == str(path)
            with pytest.raises(ArmplanError) as e:
                c.record("start", str(tmp_path / "other.mcap"))
            assert e.value.code == "FAILED_PRECONDITION" and str(path) in e.value.details
            c.fk([0.1, 0.2, 0.3, 0.0])
            stopped = c.record("stop")
            assert not stopped.recording and stopped.path == str(path)
            assert stopped.bytes == path.stat().st_size
            counts = {ch.topic: ch.messages for ch in stopped.channels}
            assert counts["/rpc"] >= 2, counts  # the FK and the second start, at least
            assert stopped.messages == sum(counts.values())
            with pytest.raises(ArmplanError) as e:
                c.record("start", str(path))  # never overwritten
            assert e.value.code == "ALREADY_EXISTS"
            armctl = subprocess.run([*ARMCTL, "--server", s.address, "record", "status"],
                                    capture_output=True, text=True, timeout=30)
            assert armctl.returncode == 0 and "not recording" in armctl.stdout, armctl
            armctl = subprocess.run([*ARMCTL, "--server", s.address, "record", "start"],
                                    capture_output=True, text=True, timeout=30)
            assert armctl.returncode == 2 and "expected a PATH.mcap" in armctl.stderr, armctl
        f = mcap.read(str(path))
        assert f.complete
        calls = [json.loads(m.data) for m in f.messages if m.channel.topic == "/rpc"]
        fk = next(c for c in calls if c["method"] == "ComputeFk")
        assert fk["request"]["joints_rad"] == [0.1, 0.2, 0.3, 0.0] and fk["status"] == "OK"
        assert fk["response"]["gripper_center"]["x_m"] is not None
    finally:
        s.stop()


def test_the_record_rpc_needs_the_token(tmp_path):
    s = Server("--auth-token-file", write_token(tmp_path / "token", TOKEN))
    try:
        with ArmPlannerClient(s.address, timeout_s=10.0) as c:
            with pytest.raises(ArmplanError) as e:
                c.record("start", str(tmp_path / "x.mcap"))
            assert e.value.code == "UNAUTHENTICATED"
        assert not (tmp_path / "x.mcap").exists()
        with ArmPlannerClient(s.address, timeout_s=10.0, token=TOKEN) as c:
            assert c.record("start", str(tmp_path / "x.mcap")).recording
            assert c.record("stop").messages >= 0
        assert mcap.read(str(tmp_path / "x.mcap")).complete
    finally:
        s.stop()

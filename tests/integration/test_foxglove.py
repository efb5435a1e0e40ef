"""The Foxglove WebSocket stream of `armplan-server --sim --foxglove`, read by an outside client:
the npm package @foxglove/ws-protocol (FoxgloveClient over `ws`) in tests/integration/
foxglove_client.mjs subscribes to every channel and checks each message against its advertised
JSON Schema; this test judges what it received against WatchState, ComputeFk, the Grab stream
and GetSimTruth while the arm grabs the default scene's cylinder.
"""
import base64
import json
import math
import os
import pathlib
import re
import socket
import struct
import subprocess
import threading
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from conftest import ROOT, wait_sim_s
from test_grab_sim import PLACE, SimServer, run_grab
from test_security import make_ca, make_cert
from armplan import ArmPlannerClient
from armplan._generated import pb

NODE_MODULES = ROOT / "scripts" / "node" / "node_modules"
CLIENT_JS = pathlib.Path(__file__).with_name("foxglove_client.mjs")
TOPICS = {"/tf", "/joint_states", "/scan", "/targets", "/plan", "/grab", "/truth"}


def rotation(x, y, z, w):
    """The rotation matrix of a unit quaternion."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def transform_of(frame):
    """A foxglove.FrameTransform as a 4x4 matrix."""
    t, r = frame["translation"], frame["rotation"]
    out = np.eye(4)
    out[:3, :3] = rotation(r["x"], r["y"], r["z"], r["w"])
    out[:3, 3] = [t["x"], t["y"], t["z"]]
    return out


def axis_angle(axis, angle):
    x, y, z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    s, c = math.sin(angle / 2), math.cos(angle / 2)
    return rotation(x * s, y * s, z * s, c)


class UrdfTree:
    """The URDF's joints read with ElementTree: each link's parent and its joint's transform at
    given joint angles (URDF 1.0: origin xyz, then rpy as fixed-axis roll, pitch, yaw, then the
    joint's turn about its axis; a mimic joint follows multiplier * q + offset)."""

    def __init__(self, text, joint_names):
        self.parent, self.joints = {}, {}
        self.index = {name: i for i, name in enumerate(joint_names)}
        for j in ET.fromstring(text).findall("joint"):
            child = j.find("child").get("link")
            self.parent[child] = j.find("parent").get("link")
            origin = j.find("origin")
            axis = j.find("axis")
            mimic = j.find("mimic")
            self.joints[child] = dict(
                name=j.get("name"), type=j.get("type"),
                xyz=[float(v) for v in origin.get("xyz", "0 0 0").split()],
                rpy=[float(v) for v in origin.get("rpy", "0 0 0").split()],
                axis=[float(v) for v in (axis.get("xyz") if axis is not None else "1 0 0").split()],
                mimic=None if mimic is None else (mimic.get("joint"),
                                                  float(mimic.get("multiplier", "1")),
                                                  float(mimic.get("offset", "0"))))

    def angle(self, joint, q):
        if joint["mimic"]:
            name, multiplier, offset = joint["mimic"]
            return multiplier * q[self.index[name]] + offset
        return q[self.index[joint["name"]]]

    def joint_transform(self, child, q):
        j = self.joints[child]
        roll, pitch, yaw = j["rpy"]
        out = np.eye(4)
        out[:3, :3] = axis_angle([0, 0, 1], yaw) @ axis_angle([0, 1, 0], pitch) @ axis_angle([1, 0, 0], roll)
        out[:3, 3] = j["xyz"]
        if j["type"] in ("revolute", "continuous"):
            turn = np.eye(4)
            turn[:3, :3] = axis_angle(j["axis"], self.angle(j, q))
            out = out @ turn
        else:
            assert j["type"] == "fixed", j
        return out


class FoxgloveReader:
    """The node client as a subprocess; its JSON lines collected on a thread."""

    def __init__(self, url, token=None, ca=None):
        env = dict(os.environ, NODE_PATH=str(NODE_MODULES), **({"FOXGLOVE_CA": ca} if ca else {}))
        self.proc = subprocess.Popen(["node", str(CLIENT_JS), url, *([token] if token else [])],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=env)
        self.events = []
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in self.proc.stdout:
            with self.lock:
                self.events.append(json.loads(line))

    def snapshot(self):
        with self.lock:
            return list(self.events)

    def messages(self, topic):
        return [e for e in self.snapshot() if e["event"] == "message" and e["topic"] == topic]

    def wait_for(self, predicate, timeout_s, what):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return
            if self.proc.poll() is not None:
                raise AssertionError(f"node client exited: {self.proc.stderr.read()}")
            time.sleep(0.05)
        raise AssertionError(f"timed out waiting for {what}; events: {self.snapshot()[-5:]}")

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=10)
        self.thread.join(timeout=10)
        return self.proc.returncode, self.proc.stderr.read()


def foxglove_port(server):
    """The port from the server's 'foxglove on ws://HOST:PORT' (or wss://) log line."""
    m = re.search(r"foxglove on wss?://127\.0\.0\.1:(\d+)", server._stderr_text())
    assert m, server._stderr_text()[-2000:]
    return int(m.group(1))


def watch_into(client, samples, stop):
    """WatchState at 20 Hz into samples as (wall ns at receipt, the read's server time_s,
    joints) until stop is set."""
    stream = client.watch(rate_hz=20.0)
    for state in stream:
        samples.append((time.time_ns(), state.time_s, list(state.joints_rad)))
        if stop.is_set():
            stream.cancel()
            break


@pytest.fixture
def foxglove_sim():
    s = SimServer("--foxglove", "127.0.0.1:0")
    reader = FoxgloveReader(f"ws://127.0.0.1:{foxglove_port(s)}")
    with ArmPlannerClient(s.address, timeout_s=10.0) as c:
        yield c, reader, s
    code, err = reader.close()
    assert code == 0, err
    code, log = s.stop()
    assert code == 0, log[-2000:]


def test_foxglove_client_sees_every_channel_and_it_agrees_with_the_rpcs(foxglove_sim):
    c, reader, server = foxglove_sim
    reader.wait_for(lambda: any(e["event"] == "advertise" for e in reader.snapshot()), 20,
                    "advertise")
    advertised = [ch for e in reader.snapshot() if e["event"] == "advertise" for ch in e["channels"]]
    assert TOPICS <= {ch["topic"] for ch in advertised}, advertised
    assert all(ch["encoding"] == "json" and ch["schemaEncoding"] == "jsonschema" for ch in advertised)
    reader.wait_for(lambda: reader.messages("/joint_states") and reader.messages("/scan")
                    and reader.messages("/truth"), 20, "idle /joint_states, /scan and /truth")

    c.home()
    samples, stop = [], threading.Event()
    watcher = threading.Thread(target=watch_into, args=(c, samples, stop), daemon=True)
    watcher.start()
    events = run_grab(c, nearest=True, place_m=PLACE)
    assert events[-1].outcome == pb.GRAB_OUTCOME_SUCCEEDED, events[-1].message
    wait_sim_s(c, 2.0)  # the cylinder comes to rest
    stop.set()
    watcher.join(timeout=10)
    truth_asked_ns = time.time_ns()
    truth = c.sim_truth()
    reader.wait_for(lambda: any(int(m["receive_ns"]) > truth_asked_ns + 200_000_000
                                for m in reader.messages("/truth")), 10, "/truth after GetSimTruth")
    snapshot = reader.snapshot()

    # Every message matched its advertised schema (the client checks; it reports mismatches).
    invalid = [e for e in snapshot if e["event"] == "invalid"]
    assert not invalid, invalid[:5]
    by_topic = {t: [e for e in snapshot if e["event"] == "message" and e["topic"] == t] for t in TOPICS}
    for topic, msgs in by_topic.items():
        assert msgs, f"no message on {topic}"
        stamps = [int(m["timestamp_ns"]) for m in msgs]
        assert stamps == sorted(stamps), f"{topic}: timestamps go back"

    # /joint_states: every WatchState sample is one of the servo reads the stream carried (the
    # same feedback, to the bit), stamped within 0.25 s of the moment the server read it. That
    # moment is the sample's time_s (the controller's steady clock at the read; the hub stamps
    # the same read on the wall clock) put on the wall clock by the smallest delivery delay
    # seen: not the moment this process received it, which on a loaded machine (an ASan server,
    # this process's grab stream holding the GIL) can be any later. The delivery delays are
    # printed, not asserted.
    joint_msgs = by_topic["/joint_states"]
    stream = [(int(m["timestamp_ns"]), m["message"]["position"]) for m in joint_msgs]
    first, last = stream[0][0], stream[-1][0]
    read = [(arrival, round(t_s * 1e9), q) for arrival, t_s, q in samples if t_s > 0]
    offset_ns = min(arrival - t_ns for arrival, t_ns, _ in read)
    delays_ms = sorted((arrival - t_ns - offset_ns) / 1e6 for arrival, t_ns, _ in read)
    print(f"WatchState delivery delays beyond the smallest: median "
          f"{delays_ms[len(delays_ms) // 2]:.1f} ms, max {delays_ms[-1]:.1f} ms of {len(read)}")
    read_at = [(t_ns + offset_ns, q) for _, t_ns, q in read]
    window = [(t, q) for t, q in read_at if first + 500_000_000 < t < last - 500_000_000]
    assert len(window) > 20, (len(samples), len(window))
    unmatched = []
    for t, q in window:
        near = [p for ts, p in stream if abs(ts - t) < 250_000_000]
        if not any(all(abs(a - b) < 1e-9 for a, b in zip(q, p)) for p in near):
            unmatched.append((t, q))
    assert not unmatched, (len(unmatched), len(window), unmatched[:3])
    moved = max(max(q[i] for _, q in window) - min(q[i] for _, q in window) for i in range(4))
    assert moved > 0.1, "the arm should have moved during the grab"
    assert joint_msgs[0]["message"]["name"] == ["base_yaw", "shoulder", "elbow", "wrist_roll", "gripper"]

    # /tf: the URDF's tree at the servos' angles. Every link of the URDF (GetRobotDescription,
    # the same text as /robot_description) but its root has a transform from its URDF parent
    # equal to the URDF's joint at the read's angles (the mimic finger included); composed to
    # base, every link frame is where ComputeFk puts it for the same read (same stamp), and the
    # finger centres are the read's jaw opening apart, the gripper centre between them.
    model = c.model()
    description = c.robot_description()
    published = reader.messages("/robot_description")
    assert published and published[-1]["message"]["data"] == description.urdf
    urdf = UrdfTree(description.urdf, list(description.joint_names))

    def jaw_opening(gripper_rad):  # seed Fig. 6: w = 2 (e + L sin phi)
        return 2 * (model.pivot_offset_m + model.finger_length_m * math.sin(gripper_rad))
    tf_by_stamp = {int(m["timestamp_ns"]): m["message"] for m in by_topic["/tf"]}
    checked = 0
    gripper_angles = set()
    for m in joint_msgs[:: max(1, len(joint_msgs) // 40)]:
        tf = tf_by_stamp.get(int(m["timestamp_ns"]))
        if tf is None:
            continue
        q = m["message"]["position"]
        frames = {f["child_frame_id"]: f for f in tf["transforms"]}
        assert len(frames) == len(tf["transforms"]), "a frame published twice"
        assert set(urdf.parent) | {"tool"} == set(frames), (set(urdf.parent), set(frames))
        poses = {}
        for child, f in frames.items():
            assert f["parent_frame_id"] == urdf.parent.get(child, "gripper"), (child, f)
            poses[child] = (f["parent_frame_id"], transform_of(f))
            if child in urdf.parent:
                diff = np.abs(poses[child][1] - urdf.joint_transform(child, q)).max()
                assert diff < 1e-9, (child, q, diff)

        def in_base(frame):
            pose = np.eye(4)
            while frame != "base":
                parent, t = poses[frame]
                pose, frame = t @ pose, parent
            return pose
        w = jaw_opening(q[4])
        jaw_ok = model.min_jaw_opening_m <= w <= model.max_jaw_opening_m
        fk = c.fk(q[:4], jaw_opening_m=min(max(w, model.min_jaw_opening_m), model.max_jaw_opening_m))
        for link in fk.frames:
            if link.name == "tool" and not jaw_ok:
                continue  # the read is outside the jaw range FK accepts
            got = in_base(link.name)
            p, o = link.pose.position, link.pose.orientation
            assert np.linalg.norm(got[:3, 3] - [p.x_m, p.y_m, p.z_m]) < 1e-9, (link.name, q)
            assert np.abs(got[:3, :3] - rotation(o.x, o.y, o.z, o.w)).max() < 1e-9, (link.name, q)
        left, right = in_base("left_finger_center")[:3, 3], in_base("right_finger_center")[:3, 3]
        assert abs(np.linalg.norm(left - right) - abs(w)) < 1e-9, (q, np.linalg.norm(left - right), w)
        if jaw_ok:
            g = fk.gripper_center
            assert np.linalg.norm((left + right) / 2 - [g.x_m, g.y_m, g.z_m]) < 1e-9, q
        gripper_angles.add(round(q[4], 3))
        checked += 1
    assert checked >= 10, checked
    assert len(gripper_angles) >= 2, "the jaw should have moved during the grab"

    # /scan: the LIDAR's 1081 rays over 270 degrees in its own frame.
    scan = by_topic["/scan"][-1]["message"]
    assert scan["frame_id"] == "lidar" and len(scan["ranges"]) == 1081, scan["frame_id"]
    assert abs(scan["end_angle"] - scan["start_angle"] - math.radians(270)) < 0.01

    # /targets: the grab's detections, the default scene's cylinder chosen with its uncertainty.
    def meta(entity):
        return {kv["key"]: kv["value"] for kv in entity["metadata"]}
    chosen = [e for m in by_topic["/targets"] for e in m["message"]["entities"]
              if meta(e).get("chosen") == "true"]
    assert chosen, "no target was ever chosen"
    first_chosen = chosen[0]
    pos = first_chosen["cylinders"][0]["pose"]["position"]
    assert math.hypot(pos["x"] - 0.22, pos["y"] - 0.12) < 0.01, pos
    assert meta(first_chosen)["verdict"] == "graspable"
    assert float(meta(first_chosen)["center_sigma_m"]) > 0
    assert len(first_chosen["cylinders"]) == 2  # the body and the 3-sigma ellipse

    # /plan: line strips of the gripper centre; one per executed trajectory.
    lines = [m["message"]["entities"][0]["lines"][0] for m in by_topic["/plan"] if m["message"]["entities"]]
    assert lines and all(len(line["points"]) >= 2 for line in lines)

    # /grab: the Grab stream's transitions, in order, as log lines.
    logged = [m["message"]["message"] for m in by_topic["/grab"]]
    expected = [f"{pb.GrabState.Name(e.previous_state)[len('GRAB_STATE_'):]} -> "
                f"{pb.GrabState.Name(e.state)[len('GRAB_STATE_'):]} [{e.condition}]" for e in events]
    grab_lines = [line for line in logged if any(line.startswith(x) for x in expected)]
    tail = grab_lines[-len(expected):]
    assert [line.split(" [")[0] + " [" + line.split(" [")[1].split("]")[0] + "]" for line in tail] == expected, (tail, expected)
    assert logged[-1].endswith("(SUCCEEDED)"), logged[-1]

    # /truth: the twin's objects where GetSimTruth puts them (at rest now).
    latest = [m for m in by_topic["/truth"] if int(m["receive_ns"]) > truth_asked_ns + 200_000_000][-1]
    entities = {e["id"]: e for e in latest["message"]["entities"]}
    assert {f"truth_{o.name}" for o in truth.objects} == set(entities), entities.keys()
    for o in truth.objects:
        e = entities[f"truth_{o.name}"]
        shape = (e["cylinders"] or e["cubes"] or e["spheres"])[0]
        p = shape["pose"]["position"]
        assert math.dist((p["x"], p["y"], p["z"]), (o.position.x_m, o.position.y_m, o.position.z_m)) < 0.002, (o, p)


def test_foxglove_needs_the_token_when_one_is_set(tmp_path):
    token = "foxglove-test-token-0123456789"
    token_file = tmp_path / "token"
    token_file.write_text(token + "\n")
    token_file.chmod(0o600)
    s = SimServer("--foxglove", "127.0.0.1:0", "--auth-token-file", str(token_file))
    try:
        url = f"ws://127.0.0.1:{foxglove_port(s)}"
        refused = FoxgloveReader(url)  # no token
        refused.wait_for(lambda: any(e["event"] in ("error", "close") for e in refused.snapshot()),
                         20, "the refusal")
        assert not any(e["event"] == "serverInfo" for e in refused.snapshot())
        assert any("401" in e.get("error", "") for e in refused.snapshot()), refused.snapshot()
        refused.close()
        accepted = FoxgloveReader(url, token)  # Authorization: Bearer
        accepted.wait_for(lambda: accepted.messages("/joint_states"), 20, "/joint_states")
        accepted.close()
        by_query = FoxgloveReader(f"{url}/?token={token}")
        by_query.wait_for(lambda: any(e["event"] == "serverInfo" for e in by_query.snapshot()), 20,
                          "serverInfo")
        by_query.close()
    finally:
        code, log = s.stop()
    assert code == 0, log[-2000:]
    assert token not in log  # never logged


def test_foxglove_over_tls_needs_the_certificate_and_the_token(tmp_path):
    """wss:// with the gRPC server's certificate and token: a client that trusts the CA and
    sends the token gets the stream; without the token the upgrade gets 401 inside TLS; a
    plaintext client and one that does not trust the CA get nothing."""
    ca = str(make_ca(tmp_path, "ca"))
    cert, key = make_cert(tmp_path, "server", "ca", san="DNS:localhost,IP:127.0.0.1")
    token = "foxglove-tls-token-0123456789"
    token_file = tmp_path / "token"
    token_file.write_text(token + "\n")
    token_file.chmod(0o600)
    s = SimServer("--foxglove", "127.0.0.1:0", "--tls-cert", cert, "--tls-key", key,
                  "--auth-token-file", str(token_file), client_options=dict(tls_ca=ca))
    try:
        assert re.search(r"foxglove on wss://127\.0\.0\.1:\d+ \(token required\)",
                         s._stderr_text()), s._stderr_text()[-2000:]
        wss = f"wss://127.0.0.1:{foxglove_port(s)}"
        accepted = FoxgloveReader(wss, token, ca=ca)  # Authorization: Bearer, over TLS
        accepted.wait_for(lambda: accepted.messages("/joint_states")
                          and accepted.messages("/robot_description"), 30,
                          "/joint_states and /robot_description over wss")
        with ArmPlannerClient(s.address, timeout_s=10.0, token=token, tls_ca=ca) as c:
            urdf = c.robot_description().urdf
        assert accepted.messages("/robot_description")[-1]["message"]["data"] == urdf
        assert not [e for e in accepted.snapshot() if e["event"] == "invalid"]
        code, err = accepted.close()
        assert code == 0, err

        by_query = FoxgloveReader(f"{wss}/?token={token}", ca=ca)
        by_query.wait_for(lambda: any(e["event"] == "serverInfo" for e in by_query.snapshot()),
                          20, "serverInfo with the token as a query parameter")
        by_query.close()

        def refused(reader, what):
            reader.wait_for(lambda: any(e["event"] in ("error", "close")
                                        for e in reader.snapshot()), 20, what)
            events = reader.snapshot()
            reader.close()
            assert not any(e["event"] in ("serverInfo", "message") for e in events), events
            return " ".join(e.get("error", "") for e in events if e["event"] == "error")

        no_token = refused(FoxgloveReader(wss, ca=ca), "the refusal without a token")
        assert "401" in no_token, no_token
        refused(FoxgloveReader(wss.replace("wss://", "ws://"), token), "plaintext refused")
        untrusted = refused(FoxgloveReader(wss, token), "an untrusted certificate refused")
        assert "certificate" in untrusted, untrusted
    finally:
        code, log = s.stop()
    assert code == 0, log[-2000:]
    assert token not in log  # never logged


class SilentClient:
    """A Foxglove client that subscribes to every channel and then never reads: a raw
    WebSocket (RFC 6455) on a socket with a small receive buffer."""

    def __init__(self, port):
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.settimeout(20)
        self.sock.connect(("127.0.0.1", port))
        self.local = "%s:%d" % self.sock.getsockname()
        self.buf = b""
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                           "Sec-WebSocket-Version: 13\r\n"
                           "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n").encode())
        while b"\r\n\r\n" not in self.buf:
            self._recv()
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        assert b" 101 " in head.split(b"\r\n")[0], head
        while True:
            op = json.loads(self._text_frame())
            if op["op"] == "advertise":
                break
        subs = [{"id": i, "channelId": ch["id"]} for i, ch in enumerate(op["channels"])]
        self._send(json.dumps({"op": "subscribe", "subscriptions": subs}).encode())
        self.channels = len(subs)

    def _recv(self):
        chunk = self.sock.recv(65536)
        assert chunk, "the server closed the connection"
        self.buf += chunk

    def _take(self, n):
        while len(self.buf) < n:
            self._recv()
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def _text_frame(self):
        while True:
            b0, b1 = self._take(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._take(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._take(8))[0]
            payload = self._take(n)
            if b0 & 0x0F == 1:
                return payload.decode()

    def _send(self, payload):
        n = len(payload)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else
                                bytes([0x80 | 126]) + struct.pack(">H", n))
        mask = os.urandom(4)
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def close(self):
        self.sock.close()


def test_a_client_that_never_reads_loses_messages_and_grpc_reports_them():
    """A Foxglove client that stops reading: its queue overflows and drops (counted per client
    in GetViewStats, in the server's log), while the control loop runs a whole grab."""
    s = SimServer("--foxglove", "127.0.0.1:0")
    try:
        with ArmPlannerClient(s.address, timeout_s=20.0) as c:
            before = c.view_stats()
            assert before.enabled and before.channels >= 8, before
            assert before.dropped_total == 0, before
            silent = SilentClient(foxglove_port(s))
            name = f"foxglove {silent.local}"

            def mine():
                stats = c.view_stats()
                return stats, next((x for x in stats.subscribers if x.name == name), None)
            deadline = time.monotonic() + 20
            while mine()[1] is None:
                assert time.monotonic() < deadline, (name, c.view_stats())
                time.sleep(0.05)
            # Live scans (each a /scan and a /targets message) on top of the idle stream, until
            # the socket, the send buffer and the queue behind them are full.
            deadline = time.monotonic() + 300
            while mine()[1].dropped == 0:
                assert time.monotonic() < deadline, f"no drop yet: {mine()}"
                c.detect()
            full = mine()[1]
            assert full.queued <= 1024, full

            # The control loop does not wait for the client: a grab runs to SUCCEEDED, every
            # cycle's read published into the full queue, and the drops go on.
            c.home()
            events = run_grab(c, nearest=True, place_m=PLACE)
            assert events[-1].outcome == pb.GRAB_OUTCOME_SUCCEEDED, events[-1].message
            stats, after = mine()
            assert after.dropped > full.dropped, (full, after)
            assert after.queued <= 1024, after
            assert stats.dropped_total >= after.dropped, stats

            silent.close()
            deadline = time.monotonic() + 20
            while mine()[1] is not None:
                assert time.monotonic() < deadline, "the closed client is still listed"
                time.sleep(0.05)
            assert c.view_stats().dropped_total >= after.dropped  # a gone client's drops count
    finally:
        code, log = s.stop()
    assert code == 0, log[-2000:]
    assert re.search(rf"foxglove: client {re.escape(silent.local)}: \d+ messages dropped for "
                     r"this client so far", log), log[-3000:]
    m = re.search(rf"foxglove: client {re.escape(silent.local)} disconnected: \d+ messages sent, "
                  r"(\d+) dropped", log)
    assert m and int(m.group(1)) >= after.dropped, log[-3000:]

"""The page armplan-server --http serves, in a real browser: headless Chromium driven by
puppeteer-core (tests/integration/view_page.cjs) against a `--sim` server. The page loads with
no console error, its rendered joint angles are the reads WatchState showed at the moments the
hub stamped them (the page's lag behind them is printed), and a grab started with its button runs
to SUCCEEDED as the twin's ground truth (GetSimTruth) judges it. The screenshot is kept under the build tree
(view/view_page.png). Without a browser the routes and the token rules are checked over plain
HTTP.
"""
import bisect
import json
import math
import os
import pathlib
import select
import shutil
import subprocess
import tempfile
import threading
import time
import urllib.error
import urllib.request

import pytest

from conftest import CONFIG, ROOT, SERVER_BIN, Server, wait_sim_s
from armplan import ArmPlannerClient

NODE_MODULES = ROOT / "scripts" / "node" / "node_modules"
ARTIFACTS = pathlib.Path(SERVER_BIN).resolve().parents[1] / "tests" / "artifacts" / "view"
PLACE = (0.22, -0.12, 0.0)  # arm base frame; the default scene's cylinder stands at (0.22, 0.12)
LATE_S = 0.100              # page samples lagging their read more than this are counted (not asserted)
WATCH_STAMP_S = 0.040       # WatchState may stamp a read up to two control cycles late
WATCH_GAP_S = 0.020         # two WatchState periods at 100 Hz: more is a stall of its own


class PageServer(Server):
    """armplan-server --sim --http 127.0.0.1:0; the page's URL is read from its 'page on' line.
    The log goes to a file (a grab logs every transition; a full pipe would block the server)."""

    def __init__(self, *extra_args, env=None):
        self.client_options = {}
        self.page_url = None
        self.log = tempfile.NamedTemporaryFile("w+", prefix="armplan_page_", suffix=".log")
        self.proc = subprocess.Popen(
            [SERVER_BIN, "--config", CONFIG, "--listen", "127.0.0.1:0", "--sim", "--sim-speed",
             "2", "--http", "127.0.0.1:0", *extra_args],
            stdout=subprocess.PIPE, stderr=self.log, text=True, env=env)
        self.address = self._wait_listening(timeout_s=30.0)
        self._wait_serving(timeout_s=20.0)  # health needs no token

    def _wait_listening(self, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.proc.stdout], [], [], 0.2)
            # The server prints the two lines together: once one is there, read on (the next
            # may sit in the file object's buffer, where select cannot see it).
            while ready:
                line = self.proc.stdout.readline()
                if not line:
                    break
                if "page on " in line:
                    self.page_url = line.strip().rsplit(" ", 1)[-1]
                if "listening on" in line:
                    return line.strip().rsplit(" ", 1)[-1]
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited {self.proc.returncode}: {self._stderr_text()}")
        self.stop()
        raise TimeoutError("server did not print 'listening on' in time")

    def _stderr_text(self):
        self.log.seek(0)
        return self.log.read()

    def stop(self, sig=None):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        text = self._stderr_text()
        self.log.close()
        return self.proc.returncode, text


def http(url, method="GET", body=None, token=None, timeout_s=30):
    """(status, parsed JSON or text) of one request."""
    req = urllib.request.Request(url, method=method,
                                 data=None if body is None else json.dumps(body).encode())
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=timeout_s) as res:
            status, raw, kind = res.status, res.read(), res.headers.get("Content-Type", "")
    except urllib.error.HTTPError as e:
        status, raw, kind = e.code, e.read(), e.headers.get("Content-Type", "")
    return status, json.loads(raw) if "json" in kind else raw.decode()


class WatchRecorder:
    """WatchState at 100 Hz on a thread: (wall time of arrival, server time_s, joints_rad) per
    message."""

    def __init__(self, address):
        self.samples = []
        self._client = ArmPlannerClient(address, timeout_s=10.0)
        self._stream = self._client.watch(100.0)
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        try:
            for s in self._stream:
                self.samples.append((time.time(), s.time_s, list(s.joints_rad)))
        except Exception:  # noqa: BLE001 - the stream ends when cancelled
            pass

    def stop(self):
        self._stream.cancel()
        self._thread.join(timeout=5)
        self._client.close()


def test_the_page_follows_watchstate_and_its_grab_button_succeeds():
    if not shutil.which("node") or not os.path.exists("/usr/bin/chromium"):
        pytest.fail("node and /usr/bin/chromium are needed (scripts/bootstrap installs them)")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    screenshot = ARTIFACTS / "view_page.png"
    server = PageServer()
    try:
        watch = WatchRecorder(server.address)
        options = {"url": server.page_url, "screenshot": str(screenshot), "place": PLACE,
                   "timeout_s": 240, "trace": os.environ.get("ARMPLAN_VIEW_TRACE")}
        r = subprocess.run(["node", str(ROOT / "tests" / "integration" / "view_page.cjs"),
                            json.dumps(options)], capture_output=True, text=True, timeout=400,
                           env={**os.environ, "NODE_PATH": str(NODE_MODULES)})
        watch.stop()
        assert r.stdout.strip(), r.stderr
        report = json.loads(r.stdout.strip().splitlines()[-1])
        assert r.returncode == 0 and "error" not in report, (report.get("error"), r.stderr)
        if os.environ.get("ARMPLAN_VIEW_DUMP"):
            pathlib.Path(os.environ["ARMPLAN_VIEW_DUMP"]).write_text(
                json.dumps({"page": report["samples"], "watch": watch.samples,
                            "timing": report.get("timing"), "long_tasks": report.get("long_tasks"),
                            "software_webgl": report.get("software_webgl")}))

        assert report["console_errors"] == [] and report["page_errors"] == [], report
        # Chromium now and then reports a fetch stream it delivered to the end as ERR_ABORTED;
        # the grab's stream counts as failed only when the page did not read it to its end.
        failed = [f for f in report["failed_requests"]
                  if not (f.split(": ")[0].endswith("/api/grab") and report["grab_stream_ended"])]
        assert failed == [], report["failed_requests"]
        assert screenshot.stat().st_size > 10_000  # a rendered page, not an empty canvas

        # The grab from the page's button ran through every state to SUCCEEDED ...
        events = report["grab_events"]
        assert report["outcome"] == "SUCCEEDED", report["timeline"]
        states = [e["state"] for e in events]
        for s in ("APPROACH", "GRIP", "LIFT", "PLACE", "RELEASE", "NEUTRAL"):
            assert f"GRAB_STATE_{s}" in states, states
        assert any("SUCCEEDED" in line for line in report["timeline"]), report["timeline"]

        # ... and the twin agrees: the cylinder stands at the place position, upright, free.
        with ArmPlannerClient(server.address, timeout_s=10.0) as c:
            wait_sim_s(c, 2.0)  # the cylinder comes to rest
            truth = c.sim_truth()
            model = c.model()
        cyl = next(o for o in truth.objects if o.name == "cylinder0")
        assert math.hypot(cyl.position.x_m - PLACE[0], cyl.position.y_m - PLACE[1]) < 0.025, cyl
        assert cyl.tilt_rad < 0.1 and not cyl.tipped and not cyl.grasped, cyl
        kinds = [e.kind for e in truth.events]
        assert "grasped" in kinds and "tipped" not in kinds, kinds
        assert truth.unsafe_commands == 0

        tick_rad = model.servo_range_rad / (model.servo_max_ticks - model.servo_min_ticks)
        assert_page_follows_watchstate(report["samples"], watch.samples, tick_rad,
                                       report["timing"], report["long_tasks"])
    finally:
        code, log = server.stop()
    assert code == 0, log[-2000:]


def where_the_time_went(timing, long_tasks, i, t_ms, previous_ms):
    """For a late page sample: how old its read was at each step, from the page's jointTiming
    (read and sent by the server, received by the page, set on the arm), how long the page's
    10 ms sampler had not run, and the page's long tasks (main thread busy or waiting > 50 ms)
    in that time."""
    read, sent, received, shown, render_at, render_ms = timing[i]
    busy = [f"{d:.0f} ms" for start, d in long_tasks if previous_ms - 50 <= start <= t_ms]
    return (f"sampler gap {t_ms - previous_ms:.0f} ms (long tasks: {', '.join(busy) or 'none'}); "
            f"read {t_ms - read:.0f} ms before the sample: server queue {sent - read:.0f} ms, "
            f"network {received - sent:.0f} ms, page {shown - received:.0f} ms, shown for "
            f"{t_ms - shown:.0f} ms; last frame drawn {t_ms - render_at:.0f} ms before "
            f"in {render_ms:.0f} ms")


def assert_page_follows_watchstate(page_samples, watch_samples, tick_rad, timing, long_tasks):
    """Every page sample shows the read behind it: the joints WatchState reported for the moment
    the hub stamped that read (timestamp_ns), give or take 40 ms (WatchState may stamp a read up
    to two 50 Hz cycles late) and one servo tick (the two may show different reads of a joint that
    the quantisation flips between). A page that skipped joints, mixed their order or showed an
    old angle under a new read leaves that range while the arm moves; the samples taken while it
    moves, and the distinct reads they show, are counted, so the check cannot pass vacuously.

    How old the read a sample shows was while the arm moved (the page's lag, with any gap in the
    servo reads) is printed, not asserted: it is the browser's and the machine's timing, and a
    loaded 2-core CI machine once drew one frame for 87 ms (docs/VIEW.md). A WatchState sample's moment is its
    server time_s put on the wall clock by the smallest arrival delay seen (the test's own
    delivery delays are not the page's)."""
    assert len(page_samples) > 50 and len(watch_samples) > 100
    assert len(timing) == len(page_samples)
    offset = min(arrival - t_s for arrival, t_s, _ in watch_samples)
    watch = sorted((t_s + offset, q) for _, t_s, q in watch_samples)
    times = [tw for tw, _ in watch]
    moving = 0
    reads_while_moving = set()
    wrong = []
    lags_ms = []
    for n, (t_ms, *q_page) in enumerate(page_samples):
        read_ms = timing[n][0]
        if read_ms == 0:  # before the page's first /joint_states event
            continue
        r = read_ms / 1000.0
        lo_t, hi_t = r - WATCH_STAMP_S, r + WATCH_STAMP_S
        i, k = bisect.bisect_left(times, lo_t), bisect.bisect_right(times, hi_t)
        # Where WatchState itself stalled (no sample within two of its 10 ms periods of an
        # edge), the nearest sample beyond that edge bounds the state there.
        if i > 0 and (i == len(times) or times[i] - lo_t > WATCH_GAP_S):
            i -= 1
        if k < len(times) and (k == 0 or hi_t - times[k - 1] > WATCH_GAP_S):
            k += 1
        window = [q for _, q in watch[i:k]]
        assert window, f"no WatchState sample within {WATCH_STAMP_S} s of the read at {r}"
        assert len(q_page) == len(window[0]) == 5, q_page
        spread = 0.0
        for j, v in enumerate(q_page):
            lo = min(q[j] for q in window)
            hi = max(q[j] for q in window)
            spread = max(spread, hi - lo)
            if not lo - tick_rad - 1e-9 <= v <= hi + tick_rad + 1e-9:
                wrong.append(
                    f"joint {j} at {t_ms / 1000.0:.3f}: the page shows {v:.5f} rad for the read "
                    f"stamped {r:.3f}, WatchState showed [{lo:.5f}, {hi:.5f}] rad within "
                    f"{WATCH_STAMP_S * 1000:.0f} ms of it")
        if spread > 0.01:
            moving += 1
            reads_while_moving.add(read_ms)
            lags_ms.append((t_ms - read_ms, n))
    assert moving >= 20, f"only {moving} page samples while the arm moved"
    assert len(reads_while_moving) >= 20, \
        f"the page showed only {len(reads_while_moving)} reads while the arm moved"
    lags_ms.sort()
    lag_median = lags_ms[len(lags_ms) // 2][0]
    lag_p99 = lags_ms[min(len(lags_ms) - 1, int(0.99 * len(lags_ms)))][0]
    worst_lag, worst = lags_ms[-1]
    over = sum(1 for lag, _ in lags_ms if lag > LATE_S * 1000)
    # The slowest sample says where its read spent the time (server queue, network, page, the
    # page's main thread); in headless Chromium the stalls were the software GL (docs/VIEW.md).
    print(f"age of the read the page showed, over the {len(lags_ms)} samples while the arm "
          f"moved: median {lag_median:.0f} ms, "
          f"p99 {lag_p99:.0f} ms, max {worst_lag:.0f} ms; {over} over "
          f"{LATE_S * 1000:.0f} ms; the slowest: "
          + (where_the_time_went(timing, long_tasks, worst, page_samples[worst][0],
                                 page_samples[worst - 1][0]) if worst else "the first sample"))
    print(f"page samples not showing their read: {len(wrong)}", *wrong, sep="\n")
    assert not wrong, wrong


def test_routes_and_the_token_rules_over_plain_http(tmp_path):
    token_file = tmp_path / "token"
    token_file.write_text("page-test-token-0123456789\n")
    token_file.chmod(0o600)
    server = PageServer("--auth-token-file", str(token_file))
    try:
        url = server.page_url.rstrip("/")
        status, page = http(url + "/")
        assert status == 200 and '<script type="module" src="/app.js">' in page
        status, info = http(url + "/api/info")
        assert status == 200 and info["token_required"] is True and info["sim"] is True, info
        assert http(url + "/vendor/three/build/three.module.js")[0] == 200
        assert http(url + "/vendor/urdf-loader/src/URDFLoader.js")[0] == 200
        assert http(url + "/vendor/../../CMakeLists.txt")[0] in (400, 404)

        # Without the token: the API's own answer, UNAUTHENTICATED, and nothing moves.
        status, body = http(url + "/api/robot_description")
        assert status == 401 and body["error"] == "UNAUTHENTICATED", body
        status, body = http(url + "/api/home", "POST")
        assert status == 401 and body["error"] == "UNAUTHENTICATED", body
        status, body = http(url + "/api/events")
        assert status == 401, body
        # Stop needs no token, as in the API.
        status, body = http(url + "/api/stop", "POST")
        assert status == 200 and body["motion_was_running"] is False, body

        token = "page-test-token-0123456789"
        status, body = http(url + "/api/robot_description", token=token)
        assert status == 200 and body["joint_names"] == [
            "base_yaw", "shoulder", "elbow", "wrist_roll", "gripper"], body
        assert '<joint name="gripper_right_finger" type="revolute">' in body["urdf"]
        # A grab before Home: the API refuses it (FAILED_PRECONDITION) before anything moves.
        status, body = http(url + "/api/grab", "POST", {"nearest": True}, token=token)
        assert status == 409 and body["error"] == "FAILED_PRECONDITION", body
        status, body = http(url + "/api/grab", "POST", {"nearest": "yes please"}, token=token)
        assert status == 400 and body["error"] == "INVALID_ARGUMENT", body
    finally:
        code, log = server.stop()
    assert code == 0, log[-2000:]


def test_a_page_on_a_non_loopback_address_needs_a_token():
    r = subprocess.run([SERVER_BIN, "--config", CONFIG, "--listen", "127.0.0.1:0",
                        "--http", "0.0.0.0:0"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 1, r.stderr
    assert "--http 0.0.0.0:0: expected a loopback address without a token" in r.stderr, r.stderr


def test_an_install_holds_the_urdf_and_serves_the_page_from_its_share_dir(tmp_path):
    build = pathlib.Path(SERVER_BIN).resolve().parents[1]
    prefix = tmp_path / "prefix"
    r = subprocess.run(["cmake", "--install", str(build), "--prefix", str(prefix)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    share = prefix / "share" / "armplan"
    installed_urdf = (share / "crustcrawler_ax18a.urdf").read_text()
    proc = subprocess.Popen([str(prefix / "bin" / "armplan-server"), "--config", CONFIG,
                             "--listen", "127.0.0.1:0", "--http", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        page_url = None
        for _ in range(2):
            line = proc.stdout.readline()
            if "page on " in line:
                page_url = line.strip().rsplit(" ", 1)[-1].rstrip("/")
        assert page_url, proc.stderr.read() if proc.poll() is not None else "no page line"
        assert http(page_url + "/vendor/three/build/three.module.js")[0] == 200
        status, body = http(page_url + "/api/robot_description")
        assert status == 200 and body["urdf"] == installed_urdf
    finally:
        proc.terminate()
        proc.wait(timeout=15)
    log = proc.stderr.read()
    assert f"page files from {share}/www and {share}/vendor" in log, log

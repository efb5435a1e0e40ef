"""armctl detect against a real server on scans ray-cast here (independently of the emulator)."""
import json
import math
import os
import signal
import subprocess
import time

import pytest
import yaml

from conftest import ARMCTL, ROOT, SERVER_BIN, Server

LIDAR_EMULATOR = os.environ.get(
    "ARMPLAN_LIDAR_EMULATOR_BIN", str(ROOT / "build" / "drivers" / "hokuyo" / "armplan-lidar-emulator"))


def cast_scan(cylinders, n=1081, angle_min=-3 * math.pi / 4, increment=math.pi / 720):
    """UTM-30LX-like scan in the LIDAR frame: cylinders (x, y, r) and no return elsewhere."""
    ranges = []
    for i in range(n):
        a = angle_min + i * increment
        dx, dy = math.cos(a), math.sin(a)
        best = None
        for cx, cy, r in cylinders:
            b = dx * cx + dy * cy
            disc = b * b - (cx * cx + cy * cy - r * r)
            if disc >= 0 and b - math.sqrt(disc) > 0:
                t = b - math.sqrt(disc)
                best = t if best is None else min(best, t)
        ranges.append(best)  # None = no return (null in JSON)
    return {"angle_min": angle_min, "angle_increment": increment, "range_min": 0.023,
            "range_max": 60.0, "ranges": ranges}


def write(tmp_path, name, doc):
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return str(p)


def test_nearest_graspable_cylinder_is_chosen_in_the_arm_frame(armctl, tmp_path):
    # LIDAR mount of the reference config: 0.10 m behind the arm base. Cylinder A (r 20 mm) at
    # (0.25, 0.05) in the arm frame; B (r 30 mm) farther; C too wide for the jaws.
    scan = cast_scan([(0.35, 0.05, 0.02), (0.45, -0.25, 0.03), (0.40, 0.35, 0.09)])
    path = write(tmp_path, "scan.json", scan)
    png = tmp_path / "scan.png"
    r = armctl("--json", "detect", "--scan", path, "--plot", str(png))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["method"] == "DETECTION_METHOD_FIT"
    chosen = d["targets"][d["chosen_index"]]
    c = chosen["center_arm"]
    assert math.dist((c["x_m"], c["y_m"]), (0.25, 0.05)) < 0.003
    assert abs(chosen["radius_m"] - 0.02) < 0.003
    assert chosen["graspable"]
    verdicts = sorted(t["verdict"] for t in d["targets"])
    assert "too_wide" in verdicts
    assert png.stat().st_size > 10000  # a real figure was drawn

    human = armctl("detect", "--scan", path)
    assert human.returncode == 0 and "chosen: #" in human.stdout and "too wide" in human.stdout


def test_seed_method_answers_on_the_same_scan(armctl, tmp_path):
    path = write(tmp_path, "scan.json", cast_scan([(0.35, 0.05, 0.02)]))
    r = armctl("--json", "detect", "--scan", path, "--method", "seed")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["method"] == "DETECTION_METHOD_SEED"
    c = d["targets"][d["chosen_index"]]["center_arm"]
    # The seed's midpoint of the extremes lies on the near surface: biased toward the sensor.
    assert 0.005 < math.dist((c["x_m"], c["y_m"]), (0.25, 0.05)) < 0.03


@pytest.mark.parametrize("edit,words", [
    (lambda s: s.update(ranges=[]), "scan.ranges_m: expected at least 1 ray, got 0"),
    (lambda s: s.update(angle_increment=-0.01), "angle_increment"),
    (lambda s: s["ranges"].__setitem__(10, -1.0), "scan.ranges_m[10]: expected >= 0 m or NaN, got -1"),
    (lambda s: s.update(ranges=[None] * len(s["ranges"])), "valid"),
])
def test_malformed_scans_are_invalid_argument(armctl, tmp_path, edit, words):
    scan = cast_scan([(0.35, 0.05, 0.02)])
    edit(scan)
    r = armctl("detect", "--scan", write(tmp_path, "bad.json", scan))
    assert r.returncode == 1
    assert "INVALID_ARGUMENT" in r.stderr, r.stderr
    assert words in r.stderr, r.stderr


def test_scan_file_errors_are_usage_errors(armctl, tmp_path):
    r = armctl("detect", "--scan", write(tmp_path, "x.json", {"ranges": [1.0]}))
    assert r.returncode == 2 and "expected the key 'angle_min'" in r.stderr
    r = armctl("detect", "--scan", str(tmp_path / "missing.json"))
    assert r.returncode == 2 and "missing.json" in r.stderr


def test_live_scan_from_the_emulated_lidar_finds_the_scene(tmp_path):
    """armplan-server --lidar-port on the UTM-30LX emulator's pty: armctl scan sees the scene's
    cylinders where the scene file puts them (LIDAR frame -> arm frame by the mount)."""
    scene_path = ROOT / "config" / "scenes" / "default.yaml"
    link = tmp_path / "lidar"
    emu = subprocess.Popen([LIDAR_EMULATOR, "--link", str(link), "--scene", str(scene_path)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 10
        while not link.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert link.exists(), emu.stderr.read() if emu.poll() is not None else "no link"
        server = Server("--lidar-port", str(link))
        try:
            png = tmp_path / "live.png"
            r = subprocess.run([*ARMCTL, "--server", server.address, "--json",
                                "scan", "--plot", str(png)], capture_output=True, text=True,
                               timeout=60)
            assert r.returncode == 0, r.stderr
            d = json.loads(r.stdout)
            assert len(d["live_scan"]["ranges_m"]) == 1081
            found = [(t["center_sensor"]["x_m"], t["center_sensor"]["y_m"]) for t in d["targets"]
                     if t["shape"] == "circle"]
            for c in yaml.safe_load(scene_path.read_text())["cylinders"]:
                # sigma = 10 mm range noise: the fit is good to a few millimetres.
                assert min(math.dist(f, (c["x_m"], c["y_m"])) for f in found) < 0.01, found
            chosen = d["targets"][d["chosen_index"]]
            assert abs(chosen["center_arm"]["x_m"] - (chosen["center_sensor"]["x_m"] - 0.10)) < 1e-9
            assert png.stat().st_size > 10000
        finally:
            server.stop()
    finally:
        emu.send_signal(signal.SIGTERM)
        emu.wait(timeout=10)


def test_scan_without_a_live_lidar_is_a_failed_precondition(armctl):
    r = armctl("scan")
    assert r.returncode == 1 and "FAILED_PRECONDITION" in r.stderr and "--lidar-port" in r.stderr


def test_server_refuses_a_lidar_that_does_not_answer(tmp_path):
    r = subprocess.run([SERVER_BIN, "--config", str(ROOT / "config" / "crustcrawler_ax18a.yaml"),
                        "--listen", "127.0.0.1:0", "--lidar-port", str(tmp_path / "none")],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 1 and "LIDAR on" in r.stderr, r.stderr

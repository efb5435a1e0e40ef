"""armctl detect against a real server on scans ray-cast here (independently of the emulator)."""
import json
import math

import pytest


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

"""armctl calibrate against a real server, on samples from a deliberately perturbed arm.

The samples are made here with an independent Python forward kinematics (docs/KINEMATICS.md),
so the test also cross-checks the server's model of the arm."""
import json
import math
import random
import subprocess

from conftest import ARMCTL, Server


def gripper_center(m, q, jaw_m, upper_arm_m, offsets_rad):
    """FK of docs/KINEMATICS.md with a perturbed upper arm and joint zero offsets."""
    yaw, q1, q2 = (q[i] + offsets_rad[i] for i in range(3))
    a_r = m["shoulder_offset_m"] * math.cos(m["shoulder_elevation_rad"])
    a_z = m["shoulder_offset_m"] * math.sin(m["shoulder_elevation_rad"])
    lateral = jaw_m / 2 - m["pivot_offset_m"]
    d = m["palm_reach_m"] + math.sqrt(m["finger_length_m"] ** 2 - lateral ** 2)
    s = q1 + q2
    r = a_r + upper_arm_m * math.sin(q1) + m["forearm_m"] * math.cos(s) + d * math.sin(s)
    z = a_z + upper_arm_m * math.cos(q1) - m["forearm_m"] * math.sin(s) + d * math.cos(s)
    return r * math.cos(yaw), r * math.sin(yaw), z


def test_perturbed_arm_is_recovered_and_the_config_loads(armctl, tmp_path):
    m = json.loads(armctl("--json", "model").stdout)
    limits = {j["name"]: (j["min_rad"], j["max_rad"]) for j in m["joints"]}
    # Check the Python FK against the server's first.
    q = [0.3, 0.5, 0.9, 0.0]
    fk = json.loads(armctl("--json", "fk", *map(str, q), "--jaw", "0.05").stdout)
    got = gripper_center(m, q, 0.05, m["upper_arm_m"], (0, 0, 0))
    g = fk["gripper_center"]
    assert math.dist(got, (g["x_m"], g["y_m"], g["z_m"])) < 1e-12

    true_upper_arm_m = m["upper_arm_m"] + 0.004
    true_offsets_rad = (0.0, 0.015, -0.01)
    rng = random.Random(7)
    rows = ["frame,base_yaw_rad,shoulder_rad,elbow_rad,jaw_opening_m,x_m,y_m,z_m"]
    for _ in range(40):
        q = [rng.uniform(*limits[n]) * 0.7 for n in ("base_yaw", "shoulder", "elbow")] + [0.0]
        jaw = rng.uniform(0.02, 0.09)
        p = gripper_center(m, q, jaw, true_upper_arm_m, true_offsets_rad)
        p = [c + rng.gauss(0, 0.0005) for c in p]  # 0.5 mm measurement noise
        rows.append(f"base,{q[0]!r},{q[1]!r},{q[2]!r},{jaw!r},{p[0]!r},{p[1]!r},{p[2]!r}")
    csv = tmp_path / "samples.csv"
    csv.write_text("\n".join(rows) + "\n")
    out = tmp_path / "calibrated.yaml"

    r = armctl("--json", "calibrate", str(csv), "--out", str(out), "--hold-lidar")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    est = {p["name"]: p for p in report["parameters"]}
    assert abs(est["geometry.upper_arm_m"]["estimate"] - true_upper_arm_m) < 0.001
    assert abs(est["joints.shoulder.zero_offset_rad"]["estimate"] - 0.015) < 0.005
    assert report["rms_after_m"] < 0.001 < report["rms_before_m"]

    # The written config loads in a real server and carries the fit.
    s = Server(config=str(out))
    try:
        r = subprocess.run([*ARMCTL, "--server", s.address, "--json", "model"],
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 0, r.stderr
        assert abs(json.loads(r.stdout)["upper_arm_m"] - true_upper_arm_m) < 0.001
    finally:
        s.stop()


def test_degenerate_samples_are_refused(armctl, tmp_path):
    rows = ["frame,base_yaw_rad,shoulder_rad,elbow_rad,jaw_opening_m,x_m,y_m,z_m"]
    rows += ["base,0.1,0.5,0.9,0.05,0.25,0.02,0.15"] * 20  # one pose, twenty times
    csv = tmp_path / "one_pose.csv"
    csv.write_text("\n".join(rows) + "\n")
    r = armctl("calibrate", str(csv), "--out", str(tmp_path / "x.yaml"))
    assert r.returncode == 1
    assert "INVALID_ARGUMENT" in r.stderr or "FAILED_PRECONDITION" in r.stderr
    assert not (tmp_path / "x.yaml").exists()


def test_missing_csv_is_a_usage_error(armctl, tmp_path):
    r = armctl("calibrate", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "x.yaml"))
    assert r.returncode == 2 and "nope.csv" in r.stderr

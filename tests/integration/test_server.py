"""A real armplan-server process driven by armctl and the Python client library."""
import json
import math
import signal
import subprocess

import pytest

from armplan import ArmplanError
from conftest import ARMCTL, CONFIG, SERVER_BIN, Server


def test_health_is_serving(armctl):
    r = armctl("health")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "SERVING"


def test_reflection_lists_the_service(armctl):
    r = armctl("services")
    assert r.returncode == 0, r.stderr
    names = r.stdout.split()
    assert "armplan.v1.ArmPlanner" in names
    assert "grpc.health.v1.Health" in names


def test_model_reports_geometry_and_servo_map(armctl):
    r = armctl("--json", "model")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert m["servo_model"] == "AX-18A"
    shoulder = next(j for j in m["joints"] if j["name"] == "shoulder")
    assert [s["id"] for s in shoulder["servos"]] == [2, 3]
    assert [s["direction"] for s in shoulder["servos"]] == [1, -1]
    assert 0.35 <= m["max_reach_from_shoulder_m"] <= 0.45


@pytest.mark.parametrize("model,target", [("four", (0.25, 0.05, 0.0)),
                                          ("four", (-0.05, 0.22, 0.0)),
                                          ("three", (0.2, -0.1, 0.3)),
                                          ("three", (0.15, 0.15, 0.05))])
def test_ik_then_fk_round_trip(armctl, model, target):
    r = armctl("--json", "ik", *map(str, target), "--model", model, "--jaw", "0.05")
    assert r.returncode == 0, r.stderr
    ik = json.loads(r.stdout)
    assert ik["status"] == "IK_STATUS_SOLVED"
    assert ik["solutions"]
    for s in ik["solutions"]:
        f = armctl("--json", "fk", *map(str, s["joints_rad"]), "--jaw", "0.05")
        assert f.returncode == 0, f.stderr
        fk = json.loads(f.stdout)
        g = fk["gripper_center"]
        got = (g["x_m"], g["y_m"], g["z_m"])
        want = (s["gripper_center"]["x_m"], s["gripper_center"]["y_m"],
                s["gripper_center"]["z_m"])
        # JSON carries doubles exactly (shortest round-trip repr).
        assert math.dist(got, want) <= 1e-9
        assert math.dist(got[:2], target[:2]) <= 1e-9
        if model == "three":
            assert math.dist(got, target) <= 1e-9
        else:
            assert abs(fk["tilt_rad"]) <= 1e-12
        assert fk["within_limits"]
        assert len(fk["servo_ticks"]) == 7


def test_human_output_names_branches_and_ticks(armctl):
    r = armctl("ik", "0.25", "0.05")
    assert r.returncode == 0, r.stderr
    assert "front_elbow_up" in r.stdout
    assert "ticks 1:" in r.stdout
    assert "quantisation" in r.stdout


@pytest.mark.parametrize("args,code,words", [
    (("fk", "0", "0", "0"), "INVALID_ARGUMENT", "expected 4 values"),
    (("fk", "0", "nan", "0", "0"), "INVALID_ARGUMENT", "joints_rad[1] (shoulder): expected a finite"),
    (("fk", "0", "0", "0", "0", "--jaw", "0.5"), "INVALID_ARGUMENT", "jaw_opening_m: expected"),
    (("ik", "inf", "0"), "INVALID_ARGUMENT", "target.x_m: expected a finite number"),
    (("ik", "0.2", "0", "--jaw", "0.3"), "INVALID_ARGUMENT", "jaw opening: expected an opening"),
    (("ik", "2.0", "0"), "OUT_OF_RANGE", "too far"),
    (("ik", "0.6", "0", "0.2", "--model", "three"), "OUT_OF_RANGE", "the arm reaches"),
    # A generous refinement cap: the verdict must come from the evaluation budget, not the clock.
    (("ik", "0.25", "0", "--height", "1.0", "2.0", "--time-cap", "0.5"), "OUT_OF_RANGE",
     "height window"),
    (("ik", "0.25", "0", "--height", "2.0", "1.0"), "INVALID_ARGUMENT", "min_height_m <= max_height_m"),
])
def test_bad_input_gives_status_and_message(armctl, args, code, words):
    r = armctl(*args)
    assert r.returncode == 1
    assert f"armctl: {code}:" in r.stderr, r.stderr
    assert words in r.stderr, r.stderr
    # ... and the server keeps serving.
    assert armctl("health").stdout.strip() == "SERVING"


def test_batch_answers_each_target_and_names_a_bad_one(client):
    reqs = [client.ik_request(0.25, 0.0), client.ik_request(2.0, 0.0),
            client.ik_request(0.1, 0.2, 0.2, model="three")]
    res = client.ik_batch(reqs)
    assert [r.status for r in res.responses] == [1, 3, 1]  # SOLVED, TOO_FAR, SOLVED
    assert "too far" in res.responses[1].message
    bad = reqs + [client.ik_request(float("nan"), 0.0)]
    with pytest.raises(ArmplanError) as e:
        client.ik_batch(bad)
    assert e.value.code == "INVALID_ARGUMENT"
    assert "requests[3].target.x_m" in e.value.details


def test_deadline_is_honoured():
    # Nothing listens on this port: the call must fail within its deadline, as UNAVAILABLE or
    # DEADLINE_EXCEEDED, not hang.
    r = subprocess.run([*ARMCTL, "--server", "127.0.0.1:1", "--timeout", "0.5",
                        "health"], capture_output=True, text=True, timeout=20)
    assert r.returncode == 1
    assert "UNAVAILABLE" in r.stderr or "DEADLINE_EXCEEDED" in r.stderr


def test_clean_shutdown_on_sigterm_and_sigint():
    for sig in (signal.SIGTERM, signal.SIGINT):
        s = Server()
        code, err = s.stop(sig)
        assert code == 0, err
        assert "stopped" in err
        assert "config " in err and "crustcrawler_ax18a" in err  # the start log line


def test_non_loopback_bind_is_refused():
    r = subprocess.run([SERVER_BIN, "--config", CONFIG, "--listen", "0.0.0.0:0"],
                       capture_output=True, text=True, timeout=20)
    assert r.returncode == 1
    assert "expected a loopback address" in r.stderr


def test_broken_config_is_refused_with_the_key(tmp_path):
    text = open(CONFIG).read().replace("upper_arm_m: 0.22", "upper_arm_m: -1")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    r = subprocess.run([SERVER_BIN, "--config", str(bad)], capture_output=True, text=True,
                       timeout=20)
    assert r.returncode == 2
    assert "geometry.upper_arm_m: expected a length" in r.stderr


def test_packed_form_matches_single_calls(client):
    targets = [(0.25, 0.0, 0.0), (0.1, 0.2, 0.0), (2.0, 0.0, 0.0), (-0.05, 0.22, 0.0)]
    packed = client.ik_packed(targets, jaw_opening_m=0.05)
    assert [p[0] for p in packed] == ["IK_STATUS_SOLVED", "IK_STATUS_SOLVED", "IK_STATUS_TOO_FAR",
                                      "IK_STATUS_SOLVED"]
    for (x, y, z), (status, sols) in zip(targets, packed):
        if status != "IK_STATUS_SOLVED":
            continue
        single = client.ik(x, y, z, jaw_opening_m=0.05)
        assert len(single.solutions) == len(sols)
        for s, (branch, joints, z_m) in zip(single.solutions, sols):
            assert joints == list(s.joints_rad)
            assert z_m == s.gripper_center.z_m


def test_packed_form_rejects_bad_input(client):
    with pytest.raises(ArmplanError) as e:
        client.ik_packed([(0.2, 0.0, float("inf"))])
    assert e.value.code == "INVALID_ARGUMENT"
    assert "targets_m[2] (target 0, z): expected a finite number" in e.value.details
    with pytest.raises(ArmplanError) as e:
        client.ik_packed([(0.2, 0.0, 0.0)], jaw_opening_m=1.0)
    assert e.value.code == "INVALID_ARGUMENT"
    assert e.value.details.startswith("options.jaw opening: expected")


def test_exact_height_is_refined_within_the_tilt_tolerance(armctl):
    # The level gripper reaches (0.25, 0.05) only at z = 0.156 m; 0.12 m needs a slight tilt.
    r = armctl("--json", "ik", "0.25", "0.05", "0.12", "--exact-height", "--tilt-tol", "0.2",
               "--time-cap", "0.5")
    assert r.returncode == 0, r.stderr
    ik = json.loads(r.stdout)
    # Inside 0.2 rad a three-vector branch may already do; either way the constraints hold.
    assert ik["path"] in ("IK_PATH_ANALYTIC", "IK_PATH_REFINED")
    (s,) = ik["solutions"]
    g = s["gripper_center"]
    assert math.dist((g["x_m"], g["y_m"], g["z_m"]), (0.25, 0.05, 0.12)) <= 1e-5
    assert abs(s["tilt_rad"]) <= 0.2 + 1e-9
    f = json.loads(armctl("--json", "fk", *map(str, s["joints_rad"]), "--jaw",
                          str(ik["jaw_opening_m"])).stdout)
    assert math.dist((f["gripper_center"]["x_m"], f["gripper_center"]["y_m"],
                      f["gripper_center"]["z_m"]), (0.25, 0.05, 0.12)) <= 1e-5
    # Within the default 0.02 rad the height moves by millimetres only: 2 mm below the level
    # height (0.1541 m) is refined, 34 mm below is unreachable.
    strict = json.loads(armctl("--json", "ik", "0.25", "0.05", "0.152", "--exact-height",
                               "--time-cap", "0.5").stdout)
    assert strict["path"] in ("IK_PATH_ANALYTIC", "IK_PATH_REFINED"), strict
    assert abs(strict["solutions"][0]["tilt_rad"]) <= 0.02 + 1e-9
    assert abs(strict["solutions"][0]["gripper_center"]["z_m"] - 0.152) <= 1e-5
    # A generous time cap: the verdict must not depend on how busy the machine is (ASan in CI).
    r = armctl("ik", "0.25", "0.05", "0.12", "--exact-height", "--time-cap", "0.5")
    assert r.returncode == 1 and "OUT_OF_RANGE" in r.stderr
    assert "no configuration meets the tilt/height constraints" in r.stderr
    # Without refinement the same request is out of range, and says why.
    r = armctl("ik", "0.25", "0.05", "0.12", "--exact-height", "--analytic-only")
    assert r.returncode == 1 and "OUT_OF_RANGE" in r.stderr and "height window" in r.stderr


def test_out_of_reach_is_approximated_only_when_allowed(armctl):
    r = armctl("ik", "0.45", "0", "0.1", "--model", "three")
    assert r.returncode == 1 and "OUT_OF_RANGE" in r.stderr
    assert "refinement not tried: the target is 0.4428 m from the shoulder axis" in r.stderr
    # Generous time caps: the verdicts must not depend on how busy the machine is (ASan in CI).
    r = armctl("--json", "ik", "0.45", "0", "0.1", "--model", "three", "--approximate", "0.2",
               "--time-cap", "0.5")
    assert r.returncode == 0, r.stderr
    ik = json.loads(r.stdout)
    assert ik["path"] == "IK_PATH_APPROXIMATE"
    assert 0 < ik["position_error_m"] <= 0.2
    r = armctl("ik", "0.45", "0", "0.1", "--model", "three", "--approximate", "0.01",
               "--time-cap", "0.5")
    assert r.returncode == 1 and "OUT_OF_RANGE" in r.stderr


def test_refinement_options_are_validated(armctl):
    r = armctl("ik", "0.25", "0", "--objective", "nearest-seed")
    assert r.returncode == 1 and "INVALID_ARGUMENT" in r.stderr
    assert "refinement.objective: expected seed_joints_rad (4 values) with IK_OBJECTIVE_NEAREST_SEED" in r.stderr
    r = armctl("ik", "0.25", "0", "--time-cap", "-1")
    assert r.returncode == 1 and "refinement.time_cap_s: expected a value in (0, 10]" in r.stderr

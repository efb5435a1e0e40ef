"""Perturbed "true" arms for the calibration test bed (`armplan-server --sim --sim-arm FILE`):
the twin is built from the perturbed config while the planner keeps the nominal one.

Used by test_sim_arm.py and test_calibrate_auto.py (not a test file itself)."""
import copy
import math
import random

import yaml

# The servo map of config/crustcrawler_ax18a.yaml: 300 deg over 1024 ticks.
import pathlib
ROOT = pathlib.Path(__file__).resolve().parents[2]
RAD_PER_TICK = math.radians(300.0) / 1023.0


def load(path):
    with open(path) as f:
        return yaml.safe_load(f)


def save(doc, path):
    with open(path, "w") as f:
        yaml.safe_dump(doc, f, sort_keys=False)


def set_zero_offset(doc, joint, ticks):
    """Every servo of the joint gets the same joint-angle offset (a mirrored pair does not fight:
    its second servo turns the other way, so its ticks are negated)."""
    for servo in doc["joints"][joint]["servos"]:
        servo["zero_offset_ticks"] = int(ticks * servo["direction"])


def true_angle_correction_rad(doc, joint):
    """What the calibration calls the joint's zero offset for a twin built from doc while the
    server maps ticks with zero offsets of 0: true angle = commanded angle + this."""
    servo = doc["joints"][joint]["servos"][0]
    return -servo["direction"] * servo["zero_offset_ticks"] * RAD_PER_TICK


def perturbed(nominal, seed, lengths_m=0.005, alpha_rad=math.radians(2),
              offset_ticks=10, mount_m=0.010, mount_yaw_rad=math.radians(3),
              pair_mismatch_ticks=6):
    """A copy of nominal with every perturbation drawn uniformly within +- its bound, then pushed
    to at least half the bound (so no parameter comes out nearly unperturbed). Then one mirrored
    pair (the shoulder's or the elbow's, drawn) is mismatched: its second servo's zero is off the
    first's by +-pair_mismatch_ticks (0: none), so the two fight and the joint settles between
    them (drawn last: the other draws are those of the arms without it)."""
    rng = random.Random(seed)

    def draw(bound):
        v = rng.uniform(0.5, 1.0) * bound
        return v if rng.random() < 0.5 else -v

    doc = copy.deepcopy(nominal)
    g = doc["geometry"]
    for key in ("shoulder_offset_m", "upper_arm_m", "forearm_m"):
        g[key] = round(g[key] + draw(lengths_m), 6)
    g["shoulder_elevation_rad"] = round(g["shoulder_elevation_rad"] + draw(alpha_rad), 6)
    for joint in ("base_yaw", "shoulder", "elbow"):
        set_zero_offset(doc, joint, int(round(draw(offset_ticks))))
    m = doc["lidar_mount"]
    m["x_m"] = round(m["x_m"] + draw(mount_m), 6)
    m["y_m"] = round(m["y_m"] + draw(mount_m), 6)
    m["yaw_rad"] = round(m["yaw_rad"] + draw(mount_yaw_rad), 6)
    if pair_mismatch_ticks:
        joint = rng.choice(("shoulder", "elbow"))
        second = doc["joints"][joint]["servos"][1]
        second["zero_offset_ticks"] += int(round(draw(pair_mismatch_ticks))) * second["direction"]
    return doc


def pair_mismatch_rad(doc, joint):
    """How far the second servo of a mirrored pair is off the first, as joint angle [rad]: what it
    reads minus what the first reads on the same joint (0 for a matched pair)."""
    a, b = doc["joints"][joint]["servos"][:2]
    return (-b["direction"] * b["zero_offset_ticks"] + a["direction"] * a["zero_offset_ticks"]) \
        * RAD_PER_TICK


def true_parameters(doc):
    """The true arm in the calibration's parameter names (docs/CALIBRATION.md)."""
    g, m = doc["geometry"], doc["lidar_mount"]
    return {
        "geometry.shoulder_offset_m": g["shoulder_offset_m"],
        "geometry.shoulder_elevation_rad": g["shoulder_elevation_rad"],
        "geometry.upper_arm_m": g["upper_arm_m"],
        "geometry.forearm_m": g["forearm_m"],
        "geometry.gripper.palm_reach_m": g["gripper"]["palm_reach_m"],
        "joints.base_yaw.zero_offset_rad": true_angle_correction_rad(doc, "base_yaw"),
        "joints.shoulder.zero_offset_rad": true_angle_correction_rad(doc, "shoulder"),
        "joints.elbow.zero_offset_rad": true_angle_correction_rad(doc, "elbow"),
        "lidar_mount.x_m": m["x_m"],
        "lidar_mount.y_m": m["y_m"],
        "lidar_mount.yaw_rad": m["yaw_rad"],
        "joints.shoulder.pair_mismatch_rad": pair_mismatch_rad(doc, "shoulder"),
        "joints.elbow.pair_mismatch_rad": pair_mismatch_rad(doc, "elbow"),
    }


def gripper_centre(doc, q, jaw_opening_m):
    """Forward kinematics of the config doc (planner/calibration/calibration_model.cc's model):
    the gripper centre in the arm base frame for joint angles q (true angles) [m]."""
    g = doc["geometry"]
    f = g["gripper"]
    lateral = 0.5 * jaw_opening_m - f["pivot_offset_m"]
    d = f["palm_reach_m"] + math.sqrt(max(0.0, f["finger_length_m"] ** 2 - lateral ** 2))
    a, al, b, c = g["shoulder_offset_m"], g["shoulder_elevation_rad"], g["upper_arm_m"], g["forearm_m"]
    s = q[1] + q[2]
    r = a * math.cos(al) + b * math.sin(q[1]) + c * math.cos(s) + d * math.sin(s)
    z = a * math.sin(al) + b * math.cos(q[1]) - c * math.sin(s) + d * math.cos(s)
    return (r * math.cos(q[0]), r * math.sin(q[0]), z)


def to_lidar(doc, xy):
    """A point of the arm base frame in the LIDAR frame of config doc (x, y) [m]."""
    m = doc["lidar_mount"]
    vx, vy = xy[0] - m["x_m"], xy[1] - m["y_m"]
    c, s = math.cos(m["yaw_rad"]), math.sin(m["yaw_rad"])
    return (c * vx + s * vy, -s * vx + c * vy)


def from_lidar(doc, xy):
    m = doc["lidar_mount"]
    c, s = math.cos(m["yaw_rad"]), math.sin(m["yaw_rad"])
    return (m["x_m"] + c * xy[0] - s * xy[1], m["y_m"] + s * xy[0] + c * xy[1])


# The twin's scene tube (config/scenes/sim_default.yaml, docs/TWIN.md): 0.45 m tall, its grasp
# 0.29 m up; the scan plane is the true arm's lidar_mount.z_m.
TUBE_HEIGHT_M = 0.45
# config/scenes/sim_calibration.yaml: a 0.6 m tube, grasped about 0.25 m above the ground.
CALIBRATION_SCENE = "config/scenes/sim_calibration.yaml"
CALIBRATION_TUBE_HEIGHT_M = 0.6


def tube_extent(c, doc, height_m=CALIBRATION_TUBE_HEIGHT_M):
    """How far the standing tube reaches below and above the true gripper centre, by the twin's
    truth (what a user measures on the real arm with a rule): (below, above) [m]."""
    truth = c.sim_truth(events_after=2**63)
    q = list(truth.joints_rad)
    jaw = 2 * (0.012 + 0.05 * math.sin(q[4]))
    zg = gripper_centre(doc, q, jaw)[2]
    bottom = tube(truth).position.z_m - height_m / 2
    return zg - bottom, bottom + height_m - zg


def tube(truth, name="cylinder0"):
    return next(o for o in truth.objects if o.name == name)


def axis_at_height(obj, z_m):
    """Where the tube's axis crosses the height z_m (arm base frame), from its pose in the
    twin's truth (centre of mass and quaternion; the body's z axis is the tube's)."""
    w, x, y, z = obj.qw, obj.qx, obj.qy, obj.qz
    ax = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
    t = (z_m - obj.position.z_m) / ax[2]
    return (obj.position.x_m + t * ax[0], obj.position.y_m + t * ax[1])


def hand_off(c, place_attempts=1):
    """Grab the scene's tube, take it back to where it stood and Stop there with the jaws around
    it (the hand-off `calibrate auto` starts from). Returns the grab's final event."""
    from armplan._generated import pb
    d = c.detect()
    target = d.targets[d.chosen_index]
    place = (target.center_arm.x_m, target.center_arm.y_m, 0.0)
    final = None
    for e in c.grab(nearest=True, place_m=place, max_grip_attempts=place_attempts):
        if e.condition == "at_place_position":
            c.stop(mode="hold")
        if e.final:
            final = e
    return final


def grab_success(c, place_m, true_doc=None):
    """One grab of the nearest tube to place_m, judged by the twin: succeeded, and the tube then
    stands upright near the place (within 25 mm, in the true arm's base frame)."""
    from armplan._generated import pb
    events = list(c.grab(nearest=True, place_m=place_m))
    ok = bool(events) and events[-1].outcome == pb.GRAB_OUTCOME_SUCCEEDED
    t = tube(c.sim_truth())
    return ok and not t.tipped, events[-1] if events else None


def start_joints(doc):
    """The twin's true joint angles when it starts: the config's neutral pose (armplan-twin
    resets its joints to it in its own, true, angles; the server then reads them through its
    nominal zero offsets)."""
    n = doc["neutral_rad"]
    return [n["base_yaw"], n["shoulder"], n["elbow"], n["wrist_roll"], n["gripper"]]


# Where the twin starts for the hand-off (true joint angles): the gripper level and low, reaching
# forward (its centre about 0.17 m above the ground, 0.33 m out), the jaws open (0.072 m) and
# rolled to close across a vertical tube (wrist_roll pi/2, as a grab's level grasp has it). Low,
# so that the tube is held near its bottom: carried higher it must still clear the ground, and
# the LIDAR plane (0.38 m above the ground) then crosses it at every height the gripper reaches
# below that plane.
HAND_OFF_JOINTS_RAD = {"base_yaw": 0.0, "shoulder": 1.2, "elbow": round(math.pi / 2 - 1.2, 6),
                       "wrist_roll": round(math.pi / 2, 6), "gripper": 0.5}


def hand_off_scene(doc, path, height_m=CALIBRATION_TUBE_HEIGHT_M, radius_m=0.015):
    """The twin's stand-in for a tube handed into the jaws (`armctl grip close`,
    docs/CALIBRATION.md): the true doc's neutral pose becomes HAND_OFF_JOINTS_RAD (the pose the
    twin starts in; the server's neutral is --config's), and the scene (config/scenes/
    sim_calibration.yaml's, one tall tube) has the tube standing between the open jaws there.
    Written in the true LIDAR frame; returns the tube's (x, y) in the arm base frame [m]."""
    doc["neutral_rad"] = dict(HAND_OFF_JOINTS_RAD)
    q = start_joints(doc)
    jaw = 2 * (0.012 + 0.05 * math.sin(q[4]))
    x, y, _ = gripper_centre(doc, q, jaw)
    lx, ly = to_lidar(doc, (x, y))
    scene = load(ROOT / CALIBRATION_SCENE)
    tube = dict(scene["cylinders"][0])  # its mass and the rest as the scene has them
    tube.update({"x_m": round(lx, 6), "y_m": round(ly, 6), "radius_m": radius_m,
                 "height_m": height_m})
    scene["cylinders"] = [tube]
    save(scene, path)
    return x, y


def tube_seat_m(truth, doc, name="cylinder0"):
    """Where the held tube sits in the jaws, by the twin's truth: how far its axis is from the
    true gripper centre (doc's kinematics at the truth's joints), perpendicular to the axis in
    the arm plane, i.e. along the gripper's axis for a tube across the jaws [m]."""
    q = list(truth.joints_rad)
    o = tube(truth, name)
    w, x, y, z = o.qw, o.qx, o.qy, o.qz
    ax = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
    g = gripper_centre(doc, q, 2 * (0.012 + 0.05 * math.sin(q[4])))
    er = (math.cos(q[0]), math.sin(q[0]))
    a_r, a_z = ax[0] * er[0] + ax[1] * er[1], ax[2]
    n = math.hypot(a_r, a_z)
    d_r = (o.position.x_m - g[0]) * er[0] + (o.position.y_m - g[1]) * er[1]
    d_z = o.position.z_m - g[2]
    return (-d_r * a_z + d_z * a_r) / n

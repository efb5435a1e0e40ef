"""armctl's text output: one printer per response (--json prints to_json instead)."""
from __future__ import annotations

import math
from typing import Any

from google.protobuf import json_format
from google.protobuf.message import Message

from armplan._generated import pb


def to_json(msg: Message) -> dict[str, Any]:
    """The message as armctl --json prints it: proto field names, defaults included."""
    return json_format.MessageToDict(msg, preserving_proto_field_name=True,
                                     including_default_value_fields=True)


def _deg(rad: float) -> float:
    return math.degrees(rad)


def print_model(m: pb.ArmModel) -> None:
    print(f"arm {m.name}: servo {m.servo_model}, ticks {m.servo_min_ticks}-{m.servo_max_ticks} "
          f"over {_deg(m.servo_range_rad):.0f} deg")
    print(f"  |A| {m.shoulder_offset_m:.4f} m at alpha {_deg(m.shoulder_elevation_rad):.1f} deg, "
          f"|B| {m.upper_arm_m:.4f} m, |C_new| {m.forearm_m:.4f} m")
    print(f"  gripper D0 {m.palm_reach_m:.4f} m, finger {m.finger_length_m:.4f} m, pivot offset "
          f"{m.pivot_offset_m:.4f} m, jaw {m.min_jaw_opening_m:.4f}-{m.max_jaw_opening_m:.4f} m")
    print(f"  reach from the shoulder {m.max_reach_from_shoulder_m:.4f} m")
    for j in m.joints:
        servos = ", ".join(f"id {s.id} dir {s.direction:+d} offset {s.zero_offset_ticks}"
                           for s in j.servos)
        print(f"  {j.name:<10} [{j.min_rad:+.3f}, {j.max_rad:+.3f}] rad, "
              f"{j.max_velocity_rad_per_s:.1f} rad/s, neutral {j.neutral_rad:+.3f}; {servos}")


def print_fk(r: pb.ComputeFkResponse) -> None:
    g = r.gripper_center
    print(f"gripper centre ({g.x_m:+.4f}, {g.y_m:+.4f}, {g.z_m:+.4f}) m, tilt "
          f"{_deg(r.tilt_rad):+.2f} deg, |D| {r.gripper_reach_m:.4f} m")
    for f in r.frames:
        p = f.pose.position
        print(f"  {f.name:<10} ({p.x_m:+.4f}, {p.y_m:+.4f}, {p.z_m:+.4f}) m")
    if r.within_limits:
        ticks = " ".join(f"{t.id}:{t.ticks}" for t in r.servo_ticks)
        print(f"  servo ticks {ticks}; quantisation moves the gripper "
              f"{r.quantization_error_m * 1000:.3f} mm")
    else:
        print(f"  outside limits: {r.limits_message}")


def print_ik(r: pb.ComputeIkResponse) -> None:
    path = pb.IkPath.Name(r.path).removeprefix("IK_PATH_").lower()
    print(f"{len(r.solutions)} solution(s) by the {path} path, jaw {r.jaw_opening_m:.4f} m, |D| "
          f"{r.gripper_reach_m:.4f} m")
    if r.path in (pb.IK_PATH_REFINED, pb.IK_PATH_APPROXIMATE):
        print(f"  position error {r.position_error_m:.3g} m, {r.refine_evaluations} evaluations "
              f"in {r.refine_time_s * 1e6:.0f} us")
    if r.message:
        print(f"  {r.message}")
    for s in r.solutions:
        g = s.gripper_center
        joints = " ".join(f"{v:+.4f}" for v in s.joints_rad)
        print(f"  {pb.IkBranch.Name(s.branch).removeprefix('IK_BRANCH_').lower():<17} "
              f"joints [{joints}] rad  centre ({g.x_m:+.4f}, {g.y_m:+.4f}, {g.z_m:+.4f}) m  "
              f"tilt {_deg(s.tilt_rad):+.2f} deg")
        if s.servo_ticks:
            ticks = " ".join(f"{t.id}:{t.ticks}" for t in s.servo_ticks)
            print(f"    ticks {ticks}  (quantisation {s.quantization_error_m * 1000:.3f} mm)")
    for rej in r.rejections:
        where = pb.IkBranch.Name(rej.branch).removeprefix('IK_BRANCH_').lower()
        if rej.status in (pb.IK_STATUS_TOO_FAR, pb.IK_STATUS_TOO_CLOSE):
            where = where.split("_")[0]  # reach fails for both elbow branches of a side
        print(f"  dropped {where}: "
              f"{pb.IkStatus.Name(rej.status).removeprefix('IK_STATUS_')}"
              + (f" ({rej.joint} {rej.value:+.4f}, limit {rej.limit:+.4f})" if rej.joint else ""))


def print_detection(r: pb.DetectTargetsResponse) -> None:
    print(f"{len(r.targets)} object(s); "
          + (f"chosen: #{r.chosen_index}" if r.chosen_index >= 0 else "no graspable target")
          + (f"; {r.scans_fused} scans fused" if r.scans_fused > 1 else ""))
    for k, t in enumerate(r.targets):
        c = t.center_arm
        mark = "*" if k == r.chosen_index else " "
        fused = ""
        if t.fused_scans_seen:
            f = t.fused_center_arm
            fused = (f", fused ({f.x_m:+.4f}, {f.y_m:+.4f}) m +- "
                     f"{t.fused_center_sigma_m * 1000:.1f} mm (1 sigma, {t.fused_scans_seen} scans)")
        print(f" {mark}#{k} {t.shape:<6} centre ({c.x_m:+.4f}, {c.y_m:+.4f}) m arm frame, "
              f"width {t.width_m * 1000:.1f} mm, reach {t.reach_m:.3f} m"
              + (f", sigma {t.center_sigma_m * 1000:.1f} mm" if t.center_sigma_m else "")
              + fused + f": {t.reason}")


def format_point(p: pb.Point3) -> str:
    return f"({p.x_m:.3f}, {p.y_m:.3f}, {p.z_m:.3f})"


def print_event(e: pb.GrabEvent) -> None:
    state = pb.GrabState.Name(e.state).removeprefix("GRAB_STATE_")
    target = f" target {format_point(e.target)} m" if e.HasField("target") else ""
    if e.HasField("target") and e.target_sigma_m > 0:
        target += f" +- {e.target_sigma_m * 1000:.1f} mm"
    print(f"{e.time_s:10.3f}  {state:<8} {e.condition}: {e.message}{target}", flush=True)


def print_state(s: pb.ArmState) -> None:
    joints = " ".join(f"{q:+.3f}" for q in s.joints_rad)
    alarms = [f"{v.id}:0x{v.alarm_bits:02x}" for v in s.servos if v.alarm_bits]
    line = (f"{s.time_s:10.3f}  {pb.GrabState.Name(s.state).removeprefix('GRAB_STATE_'):<8} "
            f"{'busy' if s.busy else 'idle'} {'homed' if s.homed else 'not homed'}  "
            f"joints [{joints}] rad")
    if s.HasField("target"):
        line += f"  target {format_point(s.target)}"
    if alarms:
        line += "  alarms " + ",".join(alarms)
    if s.fault_reason:
        line += f"  fault: {s.fault_reason}"
    if s.feedback_error:
        line += f"  servo read failed: {s.feedback_error}"
    print(line, flush=True)


def print_plan(r: pb.MotionPlanResponse) -> None:
    st = r.stats
    print(f"{pb.PlanCode.Name(r.code).removeprefix('PLAN_CODE_')}"
          + (f": {r.message}" if r.message else ""))
    if r.code == pb.PLAN_CODE_SUCCESS:
        print(f"  {len(r.path)} waypoints, {r.trajectory.duration_s:.2f} s of "
              f"motion, {len(r.trajectory.points)} samples; planned in "
              f"{st.total_s * 1e6:.0f} us ({st.planner_id}, seed {st.seed}"
              + (", direct" if st.direct_connection else "")
              + f", {st.collision_checks} checks)")
        if r.approach.points:
            print(f"  approach {r.approach.duration_s:.2f} s")


def print_check(r: pb.CheckStateResponse) -> None:
    print(f"{'valid' if r.valid else 'INVALID'}: {r.message}; clearance "
          f"{r.clearance_m * 1000:.1f} mm ({r.closest_pair})")


def print_sim_truth(t: pb.SimTruth) -> None:
    """Simulated time, joints, unsafe-command count and events (the objects: print_sim_objects)."""
    print(f"sim time {t.time_s:.3f} s, joints " + " ".join(f"{q:.3f}" for q in t.joints_rad)
          + f", unsafe commands {t.unsafe_commands}")
    for e in t.events:
        print(f"event {e.seq} t={e.time_s:.3f} s {e.kind} {e.object} {e.detail}".rstrip())


def print_sim_objects(t: pb.SimTruth) -> None:
    """Where the twin's movable objects are (ground truth)."""
    for o in t.objects:
        if o.is_static:
            continue
        upright = "upright" if o.tilt_rad < 0.1 else ("TIPPED" if o.tipped else "tilted")
        print(f"sim: {o.name} at ({o.position.x_m:.3f}, {o.position.y_m:.3f}, "
              f"{o.position.z_m:.3f}) m, tilt {o.tilt_rad:.3f} rad ({upright})"
              f"{', grasped' if o.grasped else ''}", flush=True)


def sim_truth_json(t: pb.SimTruth) -> dict[str, Any]:
    """armctl truth --json: the truth with short keys (not the proto's field names)."""
    return {
        "time_s": t.time_s, "joints_rad": list(t.joints_rad), "last_seq": t.last_seq,
        "objects": [{"name": o.name, "static": o.is_static, "x_m": o.position.x_m,
                     "y_m": o.position.y_m, "z_m": o.position.z_m, "tilt_rad": o.tilt_rad,
                     "grasped": o.grasped, "tipped": o.tipped} for o in t.objects],
        "events": [{"seq": e.seq, "time_s": e.time_s, "kind": e.kind, "object": e.object,
                    "detail": e.detail} for e in t.events],
        "unsafe_commands": t.unsafe_commands}


def format_move_event(e: pb.MoveEvent) -> str:
    state = pb.MoveState.Name(e.state).removeprefix("MOVE_STATE_")
    joints = " ".join(f"{q:+.3f}" for q in e.joints_rad)
    line = (f"{e.time_s:10.3f}  {state:<8} {100 * e.fraction_done:5.1f} %  joints [{joints}] rad  "
            f"gripper {format_point(e.gripper_center)} m  tracking {e.tracking_error_rad:.4f} rad")
    if e.state == pb.MOVE_STATE_ACCEPTED:
        line += f"  {len(e.trajectory.points)} points over {e.duration_s:.2f} s: {e.message}"
    if e.final:
        outcome = pb.MoveOutcome.Name(e.outcome).removeprefix("MOVE_OUTCOME_")
        line += f"  {outcome}: {e.message}"
    return line


def print_move_event(e: pb.MoveEvent) -> None:
    print(format_move_event(e), flush=True)

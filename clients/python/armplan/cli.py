"""armctl: command line for an armplan-server.

    armctl [--server HOST:PORT] [--timeout S] [--json] [--token-file PATH]
           [--tls-ca PEM [--tls-cert PEM --tls-key PEM] [--tls-server-name NAME]] COMMAND ...
      health                      serving status (exit 1 unless SERVING)
      services                    services listed by server reflection
      model                       geometry, joint limits and servo map
      fk J0 J1 J2 J3 [--jaw M]    joints [rad] -> gripper centre, frames, ticks
      ik X Y [Z] [--model four|three] [--jaw M | --width M] [--height MIN MAX] [--front-only]
         [--exact-height] [--tilt-tol RAD] [--objective ...] [--approximate M] [--analytic-only]
      calibrate SAMPLES.csv --out FILE.yaml [--hold-lengths] [--hold-offsets] [--hold-lidar]
      detect --scan FILE.json [--method fit|seed] [--plot PNG]
      scan [--method fit|seed] [--plot PNG]   the server's live LIDAR (--lidar-port)
      plan (--joints J J J J | --position X Y Z | --grasp X Y) [--start J J J J]
           [--scene FILE.json] [--planner RRTConnect|RRTstar] [--seed N] [--plot PNG]
      check J J J J [--scene FILE.json]
      home                        move to the neutral pose (needed before a grab)
      grab (--nearest | --point X Y Z) [--place X Y Z] [--attempts N] [--watch [--rate HZ]]
                                  prints each state as it happens and the outcome (exit 0 on
                                  SUCCEEDED); Ctrl-C cancels the stream, which stops the arm
      place X Y Z                 the place position for a grab waiting in PLACE
      truth [--since SEQ]         sim mode: objects, joints and twin events (ground truth)
      fault KIND [--servo ID] [--count N] [--alarm-bits B]
                                  sim mode: inject a device fault (docs/FAULTS.md), e.g.
                                  `fault disconnect --servo 6`, `fault lidar-garble --count 2`
      stop [--mode hold|disable-torque]
      watch [--rate HZ] [--count N]   joints, servo status, state and target

Errors print the gRPC status name and the server's message, and exit 1; usage errors exit 2.
"""
import argparse
import json
import math
import os
import sys

from google.protobuf import json_format

from armplan._generated import pb
from armplan.client import SIM_FAULTS, ArmPlannerClient, ArmplanError, read_token_file


def _to_json(msg):
    return json_format.MessageToDict(msg, preserving_proto_field_name=True,
                                     including_default_value_fields=True)


def _deg(rad):
    return math.degrees(rad)


def _print_model(m):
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


def _print_fk(r):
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


def _print_ik(r):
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


def _print_detection(r):
    print(f"{len(r.targets)} object(s); "
          + (f"chosen: #{r.chosen_index}" if r.chosen_index >= 0 else "no graspable target"))
    for k, t in enumerate(r.targets):
        c = t.center_arm
        mark = "*" if k == r.chosen_index else " "
        print(f" {mark}#{k} {t.shape:<6} centre ({c.x_m:+.4f}, {c.y_m:+.4f}) m arm frame, "
              f"width {t.width_m * 1000:.1f} mm, reach {t.reach_m:.3f} m"
              + (f", sigma {t.center_sigma_m * 1000:.1f} mm" if t.center_sigma_m else "")
              + f": {t.reason}")


def _finite(text):
    v = float(text)
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text}")
    return v


def _parser():
    p = argparse.ArgumentParser(prog="armctl", description="Command line for armplan-server.")
    p.add_argument("--server", default=os.environ.get("ARMPLAN_SERVER", "127.0.0.1:50051"),
                   help="HOST:PORT of armplan-server (env ARMPLAN_SERVER; default %(default)s)")
    p.add_argument("--timeout", type=float, default=5.0, metavar="S",
                   help="deadline of every call in seconds (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print responses as JSON")
    p.add_argument("--token-file", metavar="PATH",
                   default=os.environ.get("ARMPLAN_TOKEN_FILE"),
                   help="bearer token the server requires (env ARMPLAN_TOKEN_FILE)")
    p.add_argument("--tls-ca", metavar="PEM", help="CA of the server certificate: use TLS")
    p.add_argument("--tls-cert", metavar="PEM", help="client certificate (mutual TLS)")
    p.add_argument("--tls-key", metavar="PEM", help="client key (mutual TLS)")
    p.add_argument("--tls-server-name", metavar="NAME",
                   help="name in the server certificate, when not the --server host")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("health", help="serving status")
    sub.add_parser("services", help="services listed by reflection")
    sub.add_parser("model", help="geometry, limits and servo map")
    fk = sub.add_parser("fk", help="forward kinematics")
    # Joints are parsed as plain floats so that 'nan' reaches the server, which says what is wrong.
    fk.add_argument("joints", type=float, nargs="*", metavar="J",
                    help="base_yaw shoulder elbow wrist_roll [rad]")
    fk.add_argument("--jaw", type=float, metavar="M", help="jaw opening [m]")
    ik = sub.add_parser("ik", help="analytic inverse kinematics")
    ik.add_argument("x", type=float, help="target x [m], arm base frame")
    ik.add_argument("y", type=float, help="target y [m]")
    ik.add_argument("z", type=float, nargs="?", default=0.0,
                    help="target z [m] (three-vector model; the four-vector model ignores it)")
    ik.add_argument("--model", choices=["four", "three"], default="four",
                    help="four: gripper level (default); three: position only")
    grip = ik.add_mutually_exclusive_group()
    grip.add_argument("--jaw", type=float, metavar="M", help="jaw opening [m]")
    grip.add_argument("--width", type=_finite, metavar="M",
                      help="target width [m]; the jaws open to width + 0.02 m")
    ik.add_argument("--height", type=float, nargs=2, metavar=("MIN", "MAX"),
                    help="grasp height window [m] (four-vector model)")
    ik.add_argument("--roll", type=float, default=0.0, metavar="RAD", help="wrist roll [rad]")
    ik.add_argument("--front-only", action="store_true", help="skip over-the-back branches")
    ref = ik.add_argument_group("refinement (NLopt, behind the analytic path)")
    ref.add_argument("--exact-height", action="store_true",
                     help="four-vector: reach Z too, tilting the gripper within --tilt-tol")
    ref.add_argument("--tilt-tol", type=float, metavar="RAD",
                     help="largest gripper tilt [rad] (four-vector default 0.02)")
    ref.add_argument("--pos-tol", type=float, metavar="M", help="position tolerance [m] (1e-5)")
    ref.add_argument("--objective", choices=["nearest-seed", "max-margin", "least-tilt"],
                     help="refine toward this objective")
    ref.add_argument("--seed", type=float, nargs=4, metavar="J",
                     help="seed joints [rad] for nearest-seed")
    ref.add_argument("--approximate", type=float, metavar="M",
                     help="out of reach: accept the closest configuration up to M metres away")
    ref.add_argument("--time-cap", type=float, metavar="S", help="refinement cap [s] (0.001)")
    ref.add_argument("--analytic-only", action="store_true", help="no refinement")
    det = sub.add_parser("detect", help="targets in a LIDAR scan")
    det.add_argument("--scan", required=True, metavar="FILE.json",
                     help="LaserScan as JSON (docs/LIDAR.md)")
    det.add_argument("--method", choices=["fit", "seed"], default="fit",
                     help="fit: ours (default); seed: the seed paper's method")
    det.add_argument("--plot", metavar="PNG", help="draw the scan, targets and reach")
    live = sub.add_parser("scan", help="targets in a scan from the server's live LIDAR")
    live.add_argument("--method", choices=["fit", "seed"], default="fit")
    live.add_argument("--plot", metavar="PNG", help="draw the scan, targets and reach")
    plan = sub.add_parser("plan", help="plan a collision-free trajectory")
    goal = plan.add_mutually_exclusive_group(required=True)
    goal.add_argument("--joints", type=float, nargs=4, metavar="J", help="goal joints [rad]")
    goal.add_argument("--position", type=float, nargs=3, metavar=("X", "Y", "Z"),
                      help="goal gripper centre [m]")
    goal.add_argument("--grasp", type=float, nargs=2, metavar=("X", "Y"),
                      help="level grasp of a vertical object at (X, Y) [m]: ends at the pre-grasp")
    plan.add_argument("--start", type=float, nargs=4, metavar="J",
                      help="start joints [rad] (default: the neutral pose)")
    plan.add_argument("--scene", metavar="FILE.json",
                      help='{"cylinders": [{x_m, y_m, z_min_m, z_max_m, radius_m}], "boxes": [...]}')
    plan.add_argument("--planner", default="", help="RRTConnect (default) or RRTstar")
    plan.add_argument("--seed", type=int, help="fixed seed: same path every time")
    plan.add_argument("--budget", type=float, metavar="S", help="time budget [s] (default 1)")
    plan.add_argument("--approach", action="store_true", help="with --grasp: also the approach")
    plan.add_argument("--grasp-cylinder", type=int, metavar="I",
                      help="index of the scene cylinder being grasped (the fingers may touch it)")
    plan.add_argument("--plot", metavar="PNG", help="joint positions and velocities vs time")
    chk = sub.add_parser("check", help="validity and clearance of one state")
    chk.add_argument("joints", type=float, nargs=4, metavar="J")
    chk.add_argument("--scene", metavar="FILE.json")
    cal = sub.add_parser("calibrate", help="fit the arm model to measured samples")
    cal.add_argument("samples", help="CSV of samples (docs/CALIBRATION.md)")
    cal.add_argument("--out", required=True, metavar="FILE.yaml",
                     help="where to write the calibrated config")
    cal.add_argument("--hold-lengths", action="store_true", help="keep |A|, |B|, |C_new|")
    cal.add_argument("--fit-palm-reach", action="store_true", help="also fit D0")
    cal.add_argument("--hold-alpha", action="store_true", help="keep the shoulder elevation")
    cal.add_argument("--hold-offsets", action="store_true", help="keep the servo zero offsets")
    cal.add_argument("--hold-lidar", action="store_true", help="keep the LIDAR mount")
    grab = sub.add_parser("grab", help="grab a cylinder: prints each state as it happens")
    target = grab.add_mutually_exclusive_group(required=True)
    target.add_argument("--nearest", action="store_true",
                        help="the nearest graspable cylinder in a live scan")
    target.add_argument("--point", type=_finite, nargs=3, metavar=("X", "Y", "Z"),
                        help="the cylinder at this point, arm base frame [m]")
    grab.add_argument("--place", type=_finite, nargs=3, metavar=("X", "Y", "Z"),
                      help="where to put it [m]; without it the grab waits for `armctl place`")
    grab.add_argument("--attempts", type=int, metavar="N", help="grip attempts before giving up")
    grab.add_argument("--watch", action="store_true",
                      help="also print the joints as they move (WatchState)")
    grab.add_argument("--rate", type=_finite, default=2.0, metavar="HZ",
                      help="--watch rate (default %(default)s)")
    pl = sub.add_parser("place", help="the place position for a grab waiting in PLACE")
    pl.add_argument("xyz", type=_finite, nargs=3, metavar="X")
    st = sub.add_parser("stop", help="stop the arm now")
    st.add_argument("--mode", choices=("default", "hold", "disable-torque"), default="default")
    sub.add_parser("home", help="move to the neutral pose")
    tr = sub.add_parser("truth", help="the twin's ground truth and events (--sim servers)")
    tr.add_argument("--since", type=int, default=0, metavar="SEQ",
                    help="only events after this sequence number")
    fa = sub.add_parser("fault", help="inject a device fault into the twin (--sim servers)")
    fa.add_argument("kind", choices=sorted(SIM_FAULTS))
    fa.add_argument("--servo", type=int, default=0, metavar="ID", help="servo ID (servo kinds)")
    fa.add_argument("--count", type=int, default=1, metavar="N",
                    help="replies affected (drop-replies, corrupt-checksums, lidar-garble; 0 "
                         "clears what is left)")
    fa.add_argument("--alarm-bits", type=lambda s: int(s, 0), default=0, metavar="B",
                    help="alarm: 0x04 overheating, 0x20 overload, 0x01 input voltage, 0 clears")
    w = sub.add_parser("watch", help="joints, servo status and state as they change")
    w.add_argument("--rate", type=_finite, default=5.0, metavar="HZ")
    w.add_argument("--count", type=int, default=0, metavar="N", help="stop after N (0: never)")
    return p


def _fmt_point(p):
    return f"({p.x_m:.3f}, {p.y_m:.3f}, {p.z_m:.3f})"


def _print_event(e):
    state = pb.GrabState.Name(e.state)
    target = f" target {_fmt_point(e.target)} m" if e.HasField("target") else ""
    print(f"{e.time_s:10.3f}  {state:<8} {e.condition}: {e.message}{target}", flush=True)


def _print_state(s):
    joints = " ".join(f"{q:+.3f}" for q in s.joints_rad)
    alarms = [f"{v.id}:0x{v.alarm_bits:02x}" for v in s.servos if v.alarm_bits]
    line = (f"{s.time_s:10.3f}  {pb.GrabState.Name(s.state):<8} "
            f"{'busy' if s.busy else 'idle'} {'homed' if s.homed else 'not homed'}  "
            f"joints [{joints}] rad")
    if s.HasField("target"):
        line += f"  target {_fmt_point(s.target)}"
    if alarms:
        line += "  alarms " + ",".join(alarms)
    if s.fault_reason:
        line += f"  fault: {s.fault_reason}"
    if s.feedback_error:
        line += f"  servo read failed: {s.feedback_error}"
    print(line, flush=True)


def _run_grab(arm, args):
    watcher = None
    stream = None
    if args.watch:
        import threading
        stream = arm.watch(args.rate)

        def watch():
            try:
                for s in stream:
                    print("   watch  ", end="")
                    _print_state(s)
            except ArmplanError:
                pass  # cancelled at the end of the grab
        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
    final = None
    events = []
    try:
        for e in arm.grab(nearest=args.nearest, point_m=args.point, place_m=args.place,
                          max_grip_attempts=args.attempts):
            events.append(e)
            if args.json:
                print(json.dumps(_to_json(e)), flush=True)
            else:
                _print_event(e)
            if e.final:
                final = e
    finally:
        if stream is not None:
            stream.cancel()
    if final is None:
        print("armctl: the grab stream ended without a final event", file=sys.stderr)
        return 1
    outcome = pb.GrabOutcome.Name(final.outcome)
    if not args.json:
        print(f"outcome: {outcome}: {final.message}")
        _print_sim_objects(arm)
    return 0 if final.outcome == pb.SUCCEEDED else 1


def _print_sim_objects(arm):
    """In sim mode, where the twin's movable objects ended up (ground truth)."""
    try:
        truth = arm.sim_truth(events_after=2**63)  # objects only
    except ArmplanError as e:
        if e.code == "FAILED_PRECONDITION":
            return  # real devices: no ground truth
        raise
    for o in truth.objects:
        if o.is_static:
            continue
        upright = "upright" if o.tilt_rad < 0.1 else ("TIPPED" if o.tipped else "tilted")
        print(f"sim: {o.name} at ({o.position.x_m:.3f}, {o.position.y_m:.3f}, "
              f"{o.position.z_m:.3f}) m, tilt {o.tilt_rad:.3f} rad ({upright})"
              f"{', grasped' if o.grasped else ''}", flush=True)


def _run_truth(arm, args):
    t = arm.sim_truth(events_after=args.since)
    if args.json:
        print(json.dumps({
            "time_s": t.time_s, "joints_rad": list(t.joints_rad), "last_seq": t.last_seq,
            "objects": [{"name": o.name, "static": o.is_static, "x_m": o.position.x_m,
                         "y_m": o.position.y_m, "z_m": o.position.z_m, "tilt_rad": o.tilt_rad,
                         "grasped": o.grasped, "tipped": o.tipped} for o in t.objects],
            "events": [{"seq": e.seq, "time_s": e.time_s, "kind": e.kind, "object": e.object,
                        "detail": e.detail} for e in t.events],
            "unsafe_commands": t.unsafe_commands}))
        return 0
    print(f"sim time {t.time_s:.3f} s, joints " + " ".join(f"{q:.3f}" for q in t.joints_rad)
          + f", unsafe commands {t.unsafe_commands}")
    for e in t.events:
        print(f"event {e.seq} t={e.time_s:.3f} s {e.kind} {e.object} {e.detail}".rstrip())
    _print_sim_objects(arm)
    return 0


def main(argv=None):
    args = _parser().parse_args(argv)
    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        print(f"armctl: --timeout: expected a positive number of seconds, got {args.timeout}",
              file=sys.stderr)
        return 2
    try:
        token = read_token_file(args.token_file) if args.token_file else None
    except OSError as e:
        print(f"armctl: --token-file: expected a readable file, got {e.strerror}", file=sys.stderr)
        return 2
    if (args.tls_cert is None) != (args.tls_key is None) or (args.tls_cert and not args.tls_ca):
        print("armctl: --tls-cert and --tls-key: expected both, with --tls-ca", file=sys.stderr)
        return 2
    try:
        with ArmPlannerClient(args.server, timeout_s=args.timeout, token=token, tls_ca=args.tls_ca,
                              tls_cert=args.tls_cert, tls_key=args.tls_key,
                              tls_server_name=args.tls_server_name) as arm:
            if args.command == "health":
                status = arm.health()
                print(json.dumps({"status": status}) if args.json else status)
                return 0 if status == "SERVING" else 1
            if args.command == "services":
                names = arm.services()
                print(json.dumps(names) if args.json else "\n".join(names))
                return 0
            if args.command == "model":
                m = arm.model()
                print(json.dumps(_to_json(m), indent=2)) if args.json else _print_model(m)
                return 0
            if args.command == "fk":
                r = arm.fk(args.joints, jaw_opening_m=args.jaw)
                print(json.dumps(_to_json(r), indent=2)) if args.json else _print_fk(r)
                return 0
            if args.command == "ik":
                refinement = {"disabled": args.analytic_only, "exact_height": args.exact_height}
                for key, value in (("tilt_tolerance_rad", args.tilt_tol),
                                   ("position_tolerance_m", args.pos_tol),
                                   ("objective", args.objective), ("seed_joints_rad", args.seed),
                                   ("time_cap_s", args.time_cap)):
                    if value is not None:
                        refinement[key] = value
                if args.approximate is not None:
                    refinement.update(allow_approximate=True, max_deviation_m=args.approximate)
                r = arm.ik(args.x, args.y, args.z, model=args.model, jaw_opening_m=args.jaw,
                           target_width_m=args.width,
                           height_window_m=tuple(args.height) if args.height else None,
                           wrist_roll_rad=args.roll, front_only=args.front_only,
                           refinement=refinement)
                print(json.dumps(_to_json(r), indent=2)) if args.json else _print_ik(r)
                return 0
            if args.command in ("detect", "scan"):
                scan = None
                if args.command == "detect":
                    from armplan.client import scan_from_json
                    try:
                        with open(args.scan) as f:
                            scan = scan_from_json(json.load(f))
                    except OSError as e:
                        print(f"armctl: {args.scan}: {e.strerror}", file=sys.stderr)
                        return 2
                    except (ValueError, TypeError) as e:
                        print(f"armctl: {args.scan}: {e}", file=sys.stderr)
                        return 2
                r = arm.detect(scan, method=args.method)
                if scan is None:
                    scan = r.live_scan
                if args.plot:
                    from armplan.plot import plot_detection
                    plot_detection(scan, r, arm.model(), args.plot)
                if args.json:
                    print(json.dumps(_to_json(r), indent=2))
                else:
                    _print_detection(r)
                    if args.plot:
                        print(f"wrote {args.plot}")
                return 0
            if args.command in ("plan", "check"):
                scene = None
                if args.scene:
                    try:
                        with open(args.scene) as f:
                            doc = json.load(f)
                        scene = arm.scene(doc.get("cylinders", ()), doc.get("boxes", ()),
                                          doc.get("held_object"))
                    except OSError as e:
                        print(f"armctl: {args.scene}: {e.strerror}", file=sys.stderr)
                        return 2
                    except (ValueError, TypeError, KeyError, AttributeError) as e:
                        print(f"armctl: {args.scene}: {e}", file=sys.stderr)
                        return 2
                if args.command == "check":
                    r = arm.check_state(args.joints, scene=scene)
                    print(json.dumps(_to_json(r), indent=2) if args.json else
                          f"{'valid' if r.valid else 'INVALID'}: {r.message}; clearance "
                          f"{r.clearance_m * 1000:.1f} mm ({r.closest_pair})")
                    return 0 if r.valid else 1
                start = args.start
                if start is None:
                    start = [j.neutral_rad for j in arm.model().joints][:4]
                options = {"planner_id": args.planner, "append_approach": args.approach}
                if args.grasp_cylinder is not None:
                    options["grasp_cylinder_index"] = args.grasp_cylinder
                if args.seed is not None:
                    options["seed"] = args.seed
                if args.budget is not None:
                    options["time_budget_s"] = args.budget
                r = arm.plan(start, joints_rad=args.joints, position_m=args.position,
                             level_grasp_xy_m=args.grasp, scene=scene, **options)
                if args.plot and r.trajectory.points:
                    from armplan.plot import plot_trajectory
                    plot_trajectory(r, arm.model(), args.plot)
                if args.json:
                    print(json.dumps(_to_json(r), indent=2))
                else:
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
                    if args.plot and r.trajectory.points:
                        print(f"wrote {args.plot}")
                return 0 if r.code == pb.PLAN_CODE_SUCCESS else 1
            if args.command == "grab":
                return _run_grab(arm, args)
            if args.command == "truth":
                return _run_truth(arm, args)
            if args.command == "fault":
                arm.inject_sim_fault(args.kind, servo_id=args.servo, count=args.count,
                                     alarm_bits=args.alarm_bits)
                print(f"injected {args.kind}")
                return 0
            if args.command == "place":
                arm.place(args.xyz)
                print("place position sent")
                return 0
            if args.command == "stop":
                r = arm.stop(args.mode)
                print("stopped" + (" the running motion" if r.motion_was_running else
                                   " (no motion was running)"))
                return 0
            if args.command == "home":
                r = arm.home()
                print(r.message)
                return 0
            if args.command == "watch":
                n = 0
                for s in arm.watch(args.rate):
                    print(json.dumps(_to_json(s)), flush=True) if args.json else _print_state(s)
                    n += 1
                    if args.count and n >= args.count:
                        break
                return 0
            if args.command == "calibrate":
                try:
                    with open(args.samples) as f:
                        text = f.read()
                except OSError as e:
                    print(f"armctl: {args.samples}: {e.strerror}", file=sys.stderr)
                    return 2
                r = arm.calibrate(text, hold_link_lengths=args.hold_lengths,
                                  fit_palm_reach=args.fit_palm_reach,
                                  hold_shoulder_elevation=args.hold_alpha,
                                  hold_joint_offsets=args.hold_offsets,
                                  hold_lidar_mount=args.hold_lidar)
                with open(args.out, "w") as f:
                    f.write(r.calibrated_config_yaml)
                if args.json:
                    print(json.dumps(_to_json(r), indent=2))
                else:
                    print(r.summary)
                    print(f"wrote {args.out}; restart armplan-server with --config {args.out}")
                return 0
    except ArmplanError as e:
        if args.json:
            print(json.dumps({"error": e.code, "message": e.details}))
        print(f"armctl: {e.code}: {e.details}", file=sys.stderr)
        return 1
    return 2


if __name__ == "__main__":
    sys.exit(main())

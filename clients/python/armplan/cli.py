"""armctl: command line for an armplan-server.

    armctl [--server HOST:PORT] [--timeout S] [--json] [--token-file PATH]
           [--tls-ca PEM [--tls-cert PEM --tls-key PEM] [--tls-server-name NAME]] COMMAND ...
      health                      serving status (exit 1 unless SERVING)
      services                    services listed by server reflection
      model                       geometry, joint limits and servo map
      urdf                        the arm's URDF (armctl urdf > arm.urdf; docs/VIEW.md)
      fk J0 J1 J2 J3 [--jaw M]    joints [rad] -> gripper centre, frames, ticks
      ik X Y [Z] [--model four|three] [--jaw M | --width M] [--height MIN MAX] [--front-only]
         [--exact-height] [--tilt-tol RAD] [--objective ...] [--approximate M] [--analytic-only]
      calibrate SAMPLES.csv --out FILE.yaml [--hold-lengths] [--hold-offsets] [--hold-lidar]
      calibrate auto [--poses N] [--held-out N] [--scans N] [--max-tilt R] [--keep-holding]
                [--out FILE.yaml]   self-calibration from the LIDAR, the jaws around a tall tube
      detect --scan FILE.json [--method fit|seed] [--plot PNG]
      scan [--method fit|seed] [--fuse N] [--plot PNG]   the server's live LIDAR (--lidar-port)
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
      grip open [--jaw M] | close [--threshold N]   the gripper alone (hand-off)
      grip tune [--runs N] [--air-only|--object-only] [--yes] [--save-runs F] [--load-runs F]
                [--write BUS.yaml] [--plot PNG]   measure the load threshold (docs/GRAB.md)
      watch [--rate HZ] [--count N]   joints, servo status, state and target
      move joints Q1 Q2 Q3 Q4 [--jaw W] | move to X Y Z [--tilt-max R]
      execute PLAN.json           run the trajectory `armctl --json plan ...` wrote
      jog [--step M]              keyboard teleop; q or Ctrl-C stops the arm (move_commands.py)
      record start PATH.mcap | stop | status   the server's flight recorder (docs/VIEW.md)
      replay FILE.mcap            a recording's grab timeline: calls, states, outcomes (no
                                  server needed)

Errors print the gRPC status name and the server's message, and exit 1; usage errors exit 2.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from collections.abc import Callable
from typing import Any

from armplan import grip_cli, printers
from armplan._generated import pb
from armplan.client import (SIM_FAULTS, ArmPlannerClient, ArmplanError, read_token_file,
                            scan_from_json)

# A subcommand's handler: runs it against a connected client and returns the exit code.
Handler = Callable[[ArmPlannerClient, argparse.Namespace], int]


class UsageError(Exception):
    """A bad input file or argument found by a handler: armctl prints it and exits 2."""


@dataclasses.dataclass(frozen=True)
class _Command:
    help_text: str
    arguments: Callable[[argparse.ArgumentParser], None]
    run: Handler
    needs_server: bool = True  # False: runs offline (replay); its handler gets no client


# Every subcommand, in the order `armctl --help` lists them (the order they are defined below).
_COMMANDS: dict[str, _Command] = {}


def _no_arguments(parser: argparse.ArgumentParser) -> None:
    del parser


def command(name: str, help_text: str,
            arguments: Callable[[argparse.ArgumentParser], None] = _no_arguments,
            needs_server: bool = True) -> Callable[[Handler], Handler]:
    """Registers the decorated handler as `armctl NAME`; arguments adds its flags."""
    def register(run: Handler) -> Handler:
        _COMMANDS[name] = _Command(help_text, arguments, run, needs_server)
        return run
    return register


def _finite(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text}")
    return v


def _print_message(args: argparse.Namespace, msg: Any, text: Callable[[Any], None]) -> None:
    """--json: the message as indented JSON; otherwise its text printer."""
    if args.json:
        print(json.dumps(printers.to_json(msg), indent=2))
    else:
        text(msg)


def _load_json(path: str) -> Any:
    """The parsed JSON file at path; a missing or malformed file is a UsageError."""
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        raise UsageError(f"{path}: {e.strerror}") from None
    except ValueError as e:
        raise UsageError(f"{path}: {e}") from None


@command("health", "serving status")
def _health(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    status = arm.health()
    print(json.dumps({"status": status}) if args.json else status)
    return 0 if status == "SERVING" else 1


@command("services", "services listed by reflection")
def _services(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    names = arm.services()
    print(json.dumps(names) if args.json else "\n".join(names))
    return 0


@command("model", "geometry, limits and servo map")
def _model(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    _print_message(args, arm.model(), printers.print_model)
    return 0


@command("urdf", "the arm's URDF on stdout (--json: with the joint names)")
def _urdf(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    d = arm.robot_description()
    if args.json:
        print(json.dumps({"urdf": d.urdf, "joint_names": list(d.joint_names)}))
    else:
        sys.stdout.write(d.urdf)
    return 0


def _fk_arguments(fk: argparse.ArgumentParser) -> None:
    # Joints are parsed as plain floats so that 'nan' reaches the server, which says what is wrong.
    fk.add_argument("joints", type=float, nargs="*", metavar="J",
                    help="base_yaw shoulder elbow wrist_roll [rad]")
    fk.add_argument("--jaw", type=float, metavar="M", help="jaw opening [m]")


@command("fk", "forward kinematics", _fk_arguments)
def _fk(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    _print_message(args, arm.fk(args.joints, jaw_opening_m=args.jaw), printers.print_fk)
    return 0


def _ik_arguments(ik: argparse.ArgumentParser) -> None:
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


@command("ik", "analytic inverse kinematics", _ik_arguments)
def _ik(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    refinement: dict[str, Any] = {"disabled": args.analytic_only,
                                  "exact_height": args.exact_height}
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
               wrist_roll_rad=args.roll, front_only=args.front_only, refinement=refinement)
    _print_message(args, r, printers.print_ik)
    return 0


def _detect_arguments(det: argparse.ArgumentParser) -> None:
    det.add_argument("--scan", required=True, metavar="FILE.json",
                     help="LaserScan as JSON (docs/LIDAR.md)")
    det.add_argument("--method", choices=["fit", "seed"], default="fit",
                     help="fit: ours (default); seed: the seed paper's method")
    det.add_argument("--plot", metavar="PNG", help="draw the scan, targets and reach")


def _run_detection(arm: ArmPlannerClient, args: argparse.Namespace,
                   scan: pb.LaserScan | None) -> int:
    """DetectTargets on scan (None: the server's live LIDAR), printed and optionally plotted."""
    r = arm.detect(scan, method=args.method, fuse_scans=getattr(args, "fuse", 0))
    if scan is None:
        scan = r.live_scan
    if args.plot:
        from armplan.plot import plot_detection
        plot_detection(scan, r, arm.model(), args.plot)
    if args.json:
        print(json.dumps(printers.to_json(r), indent=2))
    else:
        printers.print_detection(r)
        if args.plot:
            print(f"wrote {args.plot}")
    return 0


@command("detect", "targets in a LIDAR scan", _detect_arguments)
def _detect(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    doc = _load_json(args.scan)
    try:
        scan = scan_from_json(doc)
    except (ValueError, TypeError) as e:
        raise UsageError(f"{args.scan}: {e}") from None
    return _run_detection(arm, args, scan)


def _scan_arguments(live: argparse.ArgumentParser) -> None:
    live.add_argument("--method", choices=["fit", "seed"], default="fit")
    live.add_argument("--fuse", type=int, default=8, metavar="N",
                      help="fuse N consecutive scans through the tracker (default 8; 1 = one)")
    live.add_argument("--plot", metavar="PNG", help="draw the scan, targets and reach")


@command("scan", "targets in a scan from the server's live LIDAR", _scan_arguments)
def _scan(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    return _run_detection(arm, args, None)


def _load_scene(arm: ArmPlannerClient, path: str | None) -> pb.Scene | None:
    """The Scene in a JSON file (see `plan --scene`), or None without one."""
    if not path:
        return None
    doc = _load_json(path)
    try:
        return arm.scene(doc.get("cylinders", ()), doc.get("boxes", ()), doc.get("held_object"))
    except (ValueError, TypeError, KeyError, AttributeError) as e:
        raise UsageError(f"{path}: {e}") from None


def _plan_arguments(plan: argparse.ArgumentParser) -> None:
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
    plan.add_argument("--no-optimize", action="store_true",
                      help="return the sampled path without the trajectory optimiser")
    plan.add_argument("--optimize-budget", type=float, metavar="S",
                      help="the optimiser's time budget [s] (default 0.1)")
    plan.add_argument("--min-clearance", type=float, metavar="M",
                      help="clearance the optimised trajectory keeps [m] (default 0)")


@command("plan", "plan a collision-free trajectory", _plan_arguments)
def _plan(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    scene = _load_scene(arm, args.scene)
    start = args.start
    if start is None:
        start = [j.neutral_rad for j in arm.model().joints][:4]
    options: dict[str, Any] = {"planner_id": args.planner, "append_approach": args.approach}
    if args.grasp_cylinder is not None:
        options["grasp_cylinder_index"] = args.grasp_cylinder
    if args.seed is not None:
        options["seed"] = args.seed
    if args.budget is not None:
        options["time_budget_s"] = args.budget
    if args.no_optimize:
        options["optimize"] = False
    if args.optimize_budget is not None:
        options["optimize_time_budget_s"] = args.optimize_budget
    if args.min_clearance is not None:
        options["min_clearance_m"] = args.min_clearance
    r = arm.plan(start, joints_rad=args.joints, position_m=args.position,
                 level_grasp_xy_m=args.grasp, scene=scene, **options)
    plotted = bool(args.plot and r.trajectory.points)
    if plotted:
        from armplan.plot import plot_trajectory
        plot_trajectory(r, arm.model(), args.plot)
    if args.json:
        print(json.dumps(printers.to_json(r), indent=2))
    else:
        printers.print_plan(r)
        if plotted:
            print(f"wrote {args.plot}")
    return 0 if r.code == pb.PLAN_CODE_SUCCESS else 1


def _check_arguments(chk: argparse.ArgumentParser) -> None:
    chk.add_argument("joints", type=float, nargs=4, metavar="J")
    chk.add_argument("--scene", metavar="FILE.json")


@command("check", "validity and clearance of one state", _check_arguments)
def _check(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    r = arm.check_state(args.joints, scene=_load_scene(arm, args.scene))
    _print_message(args, r, printers.print_check)
    return 0 if r.valid else 1


def _calibrate_arguments(cal: argparse.ArgumentParser) -> None:
    cal.add_argument("samples", help="CSV of samples (docs/CALIBRATION.md), or 'auto': "
                     "self-calibration with the jaws around a tall tube")
    cal.add_argument("--out", metavar="FILE.yaml",
                     help="where to write the calibrated config (required with a CSV)")
    cal.add_argument("--poses", type=int, default=0, help="auto: fitted poses (default 24)")
    cal.add_argument("--held-out", type=int, default=None,
                     help="auto: more poses measured but not fitted (default 4)")
    cal.add_argument("--scans", type=int, default=0, help="auto: scans per pose (default 3)")
    cal.add_argument("--max-tilt", type=_finite, default=None, metavar="RAD",
                     help="auto: gripper tilt of the poses (default 0.35; 0: level only)")
    cal.add_argument("--keep-holding", action="store_true",
                     help="auto: keep the tube in the jaws at the end")
    cal.add_argument("--hold-lengths", action="store_true", help="keep |A|, |B|, |C_new|")
    cal.add_argument("--fit-palm-reach", action="store_true", help="also fit D0")
    cal.add_argument("--hold-alpha", action="store_true", help="keep the shoulder elevation")
    cal.add_argument("--hold-offsets", action="store_true", help="keep the servo zero offsets")
    cal.add_argument("--hold-lidar", action="store_true", help="keep the LIDAR mount")


def _calibrate_auto(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    """Streams the calibration's progress; writes the config when there is a fit."""
    final = None
    for e in arm.calibrate_auto(poses=args.poses, held_out_poses=args.held_out,
                                scans_per_pose=args.scans, max_tilt_rad=args.max_tilt,
                                keep_holding=args.keep_holding):
        if args.json:
            print(json.dumps(printers.to_json(e)), flush=True)
        elif e.phase == pb.CALIBRATE_AUTO_PHASE_SAMPLE or e.phase == pb.CALIBRATE_AUTO_PHASE_SKIPPED:
            kind = "held-out" if e.held_out else "pose"
            print(f"{kind} {e.pose_index + 1}/{e.num_poses}: "
                  f"{pb.CalibrateAutoPhase.Name(e.phase)[len('CALIBRATE_AUTO_PHASE_'):]} "
                  f"{e.message}", flush=True)
        elif not e.final:
            print(f"{pb.CalibrateAutoPhase.Name(e.phase)[len('CALIBRATE_AUTO_PHASE_'):]}: "
                  f"{e.message}", flush=True)
        if e.final:
            final = e
    if final is None:
        print("armctl: calibrate auto: the stream ended without a final event", file=sys.stderr)
        return 1
    if not args.json:
        print(final.message)
    if not final.HasField("report"):
        return 1
    if not args.json:
        print(final.report.summary)
    if args.out:
        with open(args.out, "w") as f:
            f.write(final.report.calibrated_config_yaml)
        if not args.json:
            print(f"wrote {args.out}; restart armplan-server with --config {args.out}")
    return 0


@command("calibrate", "fit the arm model to measured samples", _calibrate_arguments)
def _calibrate(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    if args.samples == "auto":
        return _calibrate_auto(arm, args)
    if not args.out:
        raise UsageError("calibrate SAMPLES.csv: expected --out FILE.yaml")
    try:
        with open(args.samples) as f:
            text = f.read()
    except OSError as e:
        raise UsageError(f"{args.samples}: {e.strerror}") from None
    r = arm.calibrate(text, hold_link_lengths=args.hold_lengths,
                      fit_palm_reach=args.fit_palm_reach,
                      hold_shoulder_elevation=args.hold_alpha,
                      hold_joint_offsets=args.hold_offsets, hold_lidar_mount=args.hold_lidar)
    with open(args.out, "w") as f:
        f.write(r.calibrated_config_yaml)
    if args.json:
        print(json.dumps(printers.to_json(r), indent=2))
    else:
        print(r.summary)
        print(f"wrote {args.out}; restart armplan-server with --config {args.out}")
    return 0


def _grab_arguments(grab: argparse.ArgumentParser) -> None:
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


def _print_sim_objects(arm: ArmPlannerClient) -> None:
    """In sim mode, where the twin's movable objects ended up (ground truth)."""
    try:
        truth = arm.sim_truth(events_after=2**63)  # objects only
    except ArmplanError as e:
        if e.code == "FAILED_PRECONDITION":
            return  # real devices: no ground truth
        raise
    printers.print_sim_objects(truth)


@command("grab", "grab a cylinder: prints each state as it happens", _grab_arguments)
def _grab(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    stream = None
    if args.watch:
        import threading
        stream = arm.watch(args.rate)

        def watch() -> None:
            try:
                for s in stream:
                    print("   watch  ", end="")
                    printers.print_state(s)
            except ArmplanError:
                pass  # cancelled at the end of the grab
        threading.Thread(target=watch, daemon=True).start()
    final = None
    try:
        for e in arm.grab(nearest=args.nearest, point_m=args.point, place_m=args.place,
                          max_grip_attempts=args.attempts):
            if args.json:
                print(json.dumps(printers.to_json(e)), flush=True)
            else:
                printers.print_event(e)
            if e.final:
                final = e
    finally:
        if stream is not None:
            stream.cancel()
    if final is None:
        print("armctl: the grab stream ended without a final event", file=sys.stderr)
        return 1
    if not args.json:
        outcome = pb.GrabOutcome.Name(final.outcome).removeprefix("GRAB_OUTCOME_")
        print(f"outcome: {outcome}: {final.message}")
        _print_sim_objects(arm)
    return 0 if final.outcome == pb.GRAB_OUTCOME_SUCCEEDED else 1


def _place_arguments(pl: argparse.ArgumentParser) -> None:
    pl.add_argument("xyz", type=_finite, nargs=3, metavar="X")


@command("place", "the place position for a grab waiting in PLACE", _place_arguments)
def _place(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    arm.place(args.xyz)
    print("place position sent")
    return 0


def _stop_arguments(st: argparse.ArgumentParser) -> None:
    st.add_argument("--mode", choices=("default", "hold", "disable-torque"), default="default")


@command("stop", "stop the arm now", _stop_arguments)
def _stop(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    r = arm.stop(args.mode)
    print("stopped" + (" the running motion" if r.motion_was_running else
                       " (no motion was running)"))
    return 0


@command("home", "move to the neutral pose")
def _home(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    print(arm.home().message)
    return 0


def _truth_arguments(tr: argparse.ArgumentParser) -> None:
    tr.add_argument("--since", type=int, default=0, metavar="SEQ",
                    help="only events after this sequence number")


@command("truth", "the twin's ground truth and events (--sim servers)", _truth_arguments)
def _truth(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    t = arm.sim_truth(events_after=args.since)
    if args.json:
        print(json.dumps(printers.sim_truth_json(t)))
        return 0
    printers.print_sim_truth(t)
    printers.print_sim_objects(t)
    return 0


def _fault_arguments(fa: argparse.ArgumentParser) -> None:
    fa.add_argument("kind", choices=sorted(SIM_FAULTS))
    fa.add_argument("--servo", type=int, default=0, metavar="ID", help="servo ID (servo kinds)")
    fa.add_argument("--count", type=int, default=1, metavar="N",
                    help="replies affected (drop-replies, corrupt-checksums, lidar-garble; 0 "
                         "clears what is left)")
    fa.add_argument("--alarm-bits", type=lambda s: int(s, 0), default=0, metavar="B",
                    help="alarm: 0x04 overheating, 0x20 overload, 0x01 input voltage, 0 clears")


@command("fault", "inject a device fault into the twin (--sim servers)", _fault_arguments)
def _fault(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    arm.inject_sim_fault(args.kind, servo_id=args.servo, count=args.count,
                         alarm_bits=args.alarm_bits)
    print(f"injected {args.kind}")
    return 0


def _watch_arguments(w: argparse.ArgumentParser) -> None:
    w.add_argument("--rate", type=_finite, default=5.0, metavar="HZ")
    w.add_argument("--count", type=int, default=0, metavar="N", help="stop after N (0: never)")


@command("watch", "joints, servo status and state as they change", _watch_arguments)
def _watch(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    n = 0
    for s in arm.watch(args.rate):
        if args.json:
            print(json.dumps(printers.to_json(s)), flush=True)
        else:
            printers.print_state(s)
        n += 1
        if args.count and n >= args.count:
            break
    return 0


grip_cli.register(command, UsageError)  # armctl grip open|close|tune
# move, execute and jog live in their own module; importing it registers them.
from armplan import move_commands  # noqa: E402,F401
def _record_arguments(rec: argparse.ArgumentParser) -> None:
    rec.add_argument("action", choices=("start", "stop", "status"))
    rec.add_argument("path", nargs="?", default="",
                     help="start: a new .mcap file on the server (never overwritten)")


@command("record", "start or stop the server's flight recorder", _record_arguments)
def _record(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    if args.action == "start" and not args.path:
        raise UsageError("record start: expected a PATH.mcap on the server")
    r = arm.record(args.action, args.path)
    if args.json:
        print(json.dumps(printers.to_json(r)))
        return 0
    verb = "recording" if r.recording else ("recorded" if r.path else "not recording")
    print(f"{verb} {r.path}".rstrip() + (f": {r.messages} messages, {r.bytes} bytes in "
                                         f"{r.duration_s:.1f} s, {r.dropped} dropped"
                                         if r.path else ""))
    for c in r.channels:
        print(f"  {c.topic:<20} {c.messages}")
    return 0


def _replay_arguments(rp: argparse.ArgumentParser) -> None:
    rp.add_argument("file", metavar="FILE.mcap")


@command("replay", "the grab timeline of a flight recording (offline)", _replay_arguments,
         needs_server=False)
def _replay(arm: ArmPlannerClient | None, args: argparse.Namespace) -> int:
    del arm
    from armplan import mcap, replay  # noqa: PLC0415 - only this command reads MCAP
    try:
        f = mcap.read(args.file)
    except OSError as e:
        raise UsageError(f"replay {args.file}: expected a readable file, got {e.strerror}") from e
    except mcap.McapError as e:
        raise UsageError(f"replay {args.file}: {e}") from e
    t = replay.timeline(f, args.file)
    if args.json:
        print(json.dumps(t))
    else:
        replay.print_timeline(t)
    return 0


def _parser() -> argparse.ArgumentParser:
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
    for name, cmd in _COMMANDS.items():
        cmd.arguments(sub.add_parser(name, help=cmd.help_text))
    return p


def main(argv: list[str] | None = None) -> int:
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
        if not _COMMANDS[args.command].needs_server:
            return _COMMANDS[args.command].run(None, args)  # type: ignore[arg-type]
        with ArmPlannerClient(args.server, timeout_s=args.timeout, token=token, tls_ca=args.tls_ca,
                              tls_cert=args.tls_cert, tls_key=args.tls_key,
                              tls_server_name=args.tls_server_name) as arm:
            return _COMMANDS[args.command].run(arm, args)
    except UsageError as e:
        print(f"armctl: {e}", file=sys.stderr)
        return 2
    except ArmplanError as e:
        if args.json:
            print(json.dumps({"error": e.code, "message": e.details}))
        print(f"armctl: {e.code}: {e.details}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())

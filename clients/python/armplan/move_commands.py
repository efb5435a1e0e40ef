"""armctl move, execute and jog (docs/MOTION.md "Moving the arm"), registered into armctl.

    move joints Q1 Q2 Q3 Q4 [--jaw W] [--scene FILE.json]
    move to X Y Z [--tilt-max R] [--jaw W] [--roll R] [--allow-back] [--scene FILE.json]
    execute PLAN.json [--jaw W] [--scene FILE.json]   the JSON `armctl plan --json` writes
    jog [--step M] [--roll-step R] [--jaw-step M] [--tilt-max R] [--home]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from google.protobuf import json_format

from armplan import printers
from armplan._generated import pb
from armplan.cli import UsageError, _finite, _load_json, _load_scene, command
from armplan.client import ArmPlannerClient, _Stream

# MOVING events come every control cycle (50 Hz); the text output shows a few per second.
_PRINT_PERIOD_S = 0.25


def _follow(args: argparse.Namespace, stream: _Stream[pb.MoveEvent]) -> int:
    """Prints a move's events (all of them with --json) and returns 0 on SUCCEEDED."""
    final = None
    last_print = 0.0
    for e in stream:
        if args.json:
            print(json.dumps(printers.to_json(e)), flush=True)
        elif e.state != pb.MOVE_STATE_MOVING or time.monotonic() - last_print >= _PRINT_PERIOD_S:
            printers.print_move_event(e)
            last_print = time.monotonic()
        if e.final:
            final = e
    if final is None:
        print("armctl: the move's stream ended without a final event", file=sys.stderr)
        return 1
    return 0 if final.outcome == pb.MOVE_OUTCOME_SUCCEEDED else 1


def _move_arguments(mv: argparse.ArgumentParser) -> None:
    kinds = mv.add_subparsers(dest="kind", required=True)
    j = kinds.add_parser("joints", help="the arm joints (and jaws) to a goal, planned")
    j.add_argument("joints", type=_finite, nargs=4, metavar="Q",
                   help="base_yaw shoulder elbow wrist_roll [rad]")
    j.add_argument("--jaw", type=_finite, metavar="W", help="jaw opening [m] (default: as is)")
    j.add_argument("--scene", metavar="FILE.json", help="extra obstacles (as plan --scene)")
    to = kinds.add_parser("to", help="the gripper centre to a point, level or within a tilt")
    to.add_argument("xyz", type=_finite, nargs=3, metavar="X", help="arm base frame [m]")
    to.add_argument("--tilt-max", type=_finite, metavar="R",
                    help="allowed |tilt| of the gripper [rad] (default: level)")
    to.add_argument("--jaw", type=_finite, metavar="W", help="jaw opening [m] (default: as is)")
    to.add_argument("--roll", type=_finite, metavar="R", help="wrist roll [rad] (default: as is)")
    to.add_argument("--allow-back", action="store_true", help="also reach over the back")
    to.add_argument("--scene", metavar="FILE.json", help="extra obstacles (as plan --scene)")


@command("move", "move the arm to joints or the gripper to a point", _move_arguments)
def _move(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    scene = _load_scene(arm, args.scene)
    if args.kind == "joints":
        return _follow(args, arm.move_to_joints(args.joints, jaw_opening_m=args.jaw, scene=scene))
    return _follow(args, arm.move_to_point(args.xyz, max_tilt_rad=args.tilt_max,
                                           jaw_opening_m=args.jaw, wrist_roll_rad=args.roll,
                                           allow_back=args.allow_back, scene=scene))


def trajectory_from_json(doc: Any, path: str = "plan") -> pb.JointTrajectory:
    """The trajectory of `armctl plan --json` output (a MotionPlanResponse), or of a bare
    JointTrajectory {"points": [...]}; a UsageError says what the file lacks."""
    if not isinstance(doc, dict):
        raise UsageError(f"{path}: expected a JSON object, got {type(doc).__name__}")
    try:
        if "trajectory" in doc:
            plan = json_format.ParseDict(doc, pb.MotionPlanResponse(), ignore_unknown_fields=True)
            if plan.code not in (pb.PLAN_CODE_SUCCESS, pb.PLAN_CODE_UNSPECIFIED):
                raise UsageError(f"{path}: expected a successful plan, got "
                                 f"{pb.PlanCode.Name(plan.code)}: {plan.message}")
            t = plan.trajectory
        else:
            t = json_format.ParseDict(doc, pb.JointTrajectory())
    except json_format.ParseError as e:
        raise UsageError(f"{path}: {e}") from None
    if not t.points:
        raise UsageError(f"{path}: expected a trajectory with points, got none")
    return t


def _execute_arguments(ex: argparse.ArgumentParser) -> None:
    ex.add_argument("plan", metavar="PLAN.json", help="what `armctl --json plan ...` printed")
    ex.add_argument("--jaw", type=_finite, metavar="W", help="jaw opening [m] (default: as is)")
    ex.add_argument("--scene", metavar="FILE.json", help="extra obstacles (as plan --scene)")


@command("execute", "run a planned trajectory (armctl plan --json output)", _execute_arguments)
def _execute(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    trajectory = trajectory_from_json(_load_json(args.plan), args.plan)
    return _follow(args, arm.execute_trajectory(trajectory, jaw_opening_m=args.jaw,
                                                scene=_load_scene(arm, args.scene)))


def _jog_arguments(jg: argparse.ArgumentParser) -> None:
    jg.add_argument("--step", type=_finite, default=0.01, metavar="M",
                    help="gripper step per key [m] (default %(default)s)")
    jg.add_argument("--roll-step", type=_finite, default=0.1, metavar="R",
                    help="wrist roll step per key [rad] (default %(default)s)")
    jg.add_argument("--jaw-step", type=_finite, default=0.005, metavar="M",
                    help="jaw opening step per key [m] (default %(default)s)")
    jg.add_argument("--tilt-max", type=_finite, default=0.35, metavar="R",
                    help="allowed |tilt| of the gripper [rad] (default %(default)s: a level "
                         "gripper reaches one height per reach, so z steps need some tilt)")
    jg.add_argument("--home", action="store_true", help="Home first when the arm is not homed")


@command("jog", "teleoperate from the keyboard (q or Ctrl-C stops the arm)", _jog_arguments)
def _jog(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    from armplan.jog import run_jog
    return run_jog(arm, args)

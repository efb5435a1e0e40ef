"""`armctl grip open|close|tune`: the gripper alone, for the hand-off, and the tuning of its load
threshold (docs/GRAB.md "Tuning the grip").

    armctl grip open [--jaw M]                 open (default: the neutral pose's opening)
    armctl grip close [--threshold N]          close until the load passes N (default: the config's)
    armctl grip tune [--runs N] [--air-only | --object-only] [--yes] [--save-runs F.json]
                     [--load-runs F.json ...] [--write BUS.yaml] [--plot F.png]

tune closes on air and on the object --runs times each (without a threshold: GRIP_ACTION_MEASURE),
records the gripper servo's load against its angle, prints both distributions and, when they are
apart, the threshold midway between them with its margins; --write puts it into the bus config.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable
from typing import Any

from armplan._generated import pb
from armplan.client import ArmPlannerClient

THRESHOLD_KEY = "gripper_load_threshold"
THRESHOLD_PATH = ["grab", "executor"]


def _outcome(r: pb.GripResult) -> str:
    return pb.GripOutcome.Name(r.outcome).removeprefix("GRIP_OUTCOME_")


def _arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="grip_action", required=True)
    op = sub.add_parser("open", help="open the jaws (hand-off: take the object)")
    op.add_argument("--jaw", type=float, metavar="M",
                    help="jaw opening [m] (default: the neutral pose's)")
    op.add_argument("--samples", action="store_true", help="print every cycle's sample")
    cl = sub.add_parser("close", help="close until the load passes the threshold (hand-off: "
                                      "give the arm a cylinder)")
    cl.add_argument("--threshold", type=int, metavar="N",
                    help="load threshold 1..1023 (0.1 %% of stall; default: the bus config's)")
    cl.add_argument("--samples", action="store_true", help="print every cycle's sample")
    tu = sub.add_parser("tune", help="measure closes on air and on the object; suggest a threshold")
    tu.add_argument("--runs", type=int, default=5, metavar="N",
                    help="closes on air and on the object, each (default %(default)s)")
    only = tu.add_mutually_exclusive_group()
    only.add_argument("--air-only", action="store_true", help="only the closes on air")
    only.add_argument("--object-only", action="store_true", help="only the closes on the object")
    tu.add_argument("--yes", action="store_true",
                    help="do not wait for Enter between runs (tests; sim, where the scene "
                         "places the object)")
    tu.add_argument("--save-runs", metavar="FILE.json", help="write the measured runs here")
    tu.add_argument("--load-runs", metavar="FILE.json", action="append", default=[],
                    help="add the runs of an earlier --save-runs (repeatable)")
    tu.add_argument("--write", metavar="BUS.yaml",
                    help="store the suggested threshold in this bus config (grab.executor."
                         "gripper_load_threshold; the rest of the file is kept)")
    tu.add_argument("--plot", metavar="FILE.png", help="load against gripper angle, both sets")


def _print_samples(samples: list[pb.GripSample]) -> None:
    for s in samples:
        print(f"  t {s.time_s:6.3f} s  gripper {s.gripper_rad:+.3f} rad  jaw "
              f"{s.jaw_opening_m * 1e3:5.1f} mm  load {s.load:+5d}  toward goal "
              f"{s.load_toward_goal:+5d}")


def _run_simple(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    if args.grip_action == "open":
        samples, r = arm.grip_run("open", jaw_opening_m=args.jaw)
        ok = r.outcome == pb.GRIP_OUTCOME_OPENED
    else:
        samples, r = arm.grip_run("close", load_threshold=args.threshold)
        ok = r.outcome == pb.GRIP_OUTCOME_HOLDING
    if args.json:
        from armplan import printers
        print(json.dumps({"samples": [printers.to_json(s) for s in samples],
                          "result": printers.to_json(r)}))
    else:
        if args.samples:
            _print_samples(samples)
        print(f"{_outcome(r)}: {r.message}")
    return 0 if ok else 1


def _run_json(kind: str, samples: list[pb.GripSample], r: pb.GripResult) -> dict[str, Any]:
    """One tuning run as --save-runs stores it: its value and its load-vs-angle curve."""
    value = r.peak_load if kind == "air" else r.load_toward_goal
    return {"kind": kind, "outcome": _outcome(r), "value": value, "gripper_rad": r.gripper_rad,
            "samples": [[s.time_s, s.gripper_rad, s.load_toward_goal] for s in samples]}


def _say(args: argparse.Namespace, text: str) -> None:
    """Progress and notes: stdout, or stderr under --json (stdout then holds only the JSON)."""
    print(text, file=sys.stderr if args.json else sys.stdout, flush=True)


def _measure(arm: ArmPlannerClient, kind: str, index: int, n: int,
             ask: Callable[[], None], say: Callable[[str], None]) -> dict[str, Any]:
    """Opens, asks, then closes without a threshold; the run, or TuneError for a run that cannot
    be measured."""
    _, opened = arm.grip_run("open")
    if opened.outcome != pb.GRIP_OUTCOME_OPENED:
        raise TuneError(f"opening before {kind} run {index}: {_outcome(opened)}: {opened.message}")
    ask()
    samples, r = arm.grip_run("measure")
    if r.outcome in (pb.GRIP_OUTCOME_STOPPED, pb.GRIP_OUTCOME_FAULTED):
        raise TuneError(f"{kind} run {index}: {_outcome(r)}: {r.message}")
    run = _run_json(kind, samples, r)
    if kind == "air" and r.outcome != pb.GRIP_OUTCOME_CLOSED_ON_AIR:
        run["excluded"] = (f"the jaws stopped at {r.gripper_rad:.3f} rad short of the closed "
                           "limit: something was between them")
    if kind == "object" and r.outcome != pb.GRIP_OUTCOME_CONTACT:
        run["excluded"] = "the jaws closed fully: no object between them"
    note = f"  EXCLUDED: {run['excluded']}" if "excluded" in run else ""
    what = "peak load" if kind == "air" else "load at contact"
    say(f"  {kind} run {index}/{n}: {_outcome(r)} at {r.gripper_rad:+.3f} rad, {what} "
        f"{run['value']}{note}")
    return run


class TuneError(Exception):
    """A run that could not be measured (stopped, faulted): the tune ends with exit 1."""


def _ask(args: argparse.Namespace, text: str) -> None:
    if args.yes:
        _say(args, text + " (--yes: not waiting)")
        return
    input(text + " Press Enter when ready. ")


def _measure_all(arm: ArmPlannerClient, args: argparse.Namespace) -> list[dict[str, Any]]:
    runs: list[dict[str, Any]] = []
    if not args.object_only:
        for i in range(1, args.runs + 1):
            def ask_air(first: bool = i == 1) -> None:
                if first:
                    _ask(args, f"Closing on air {args.runs} times: take everything out of the jaws.")
            runs.append(_measure(arm, "air", i, args.runs, ask_air, lambda t: _say(args, t)))
    if not args.air_only:
        for i in range(1, args.runs + 1):
            text = ("Hand the object in between the open jaws." if i == 1 else
                    "Take the object out and hand it in again.")
            runs.append(_measure(arm, "object", i, args.runs, lambda t=text: _ask(args, t),
                                 lambda t: _say(args, t)))
        arm.grip_run("open")  # let go of it
    return runs


def _load_runs(paths: list[str], usage_error: type[Exception]) -> list[dict[str, Any]]:
    runs: list[dict[str, Any]] = []
    for path in paths:
        try:
            with open(path) as f:
                doc = json.load(f)
            for r in doc["runs"]:
                if r["kind"] not in ("air", "object") or not isinstance(r["value"], int):
                    raise ValueError(f"run {r!r}: expected kind air|object and an integer value")
                runs.append(r)
        except OSError as e:
            raise usage_error(f"--load-runs {path}: {e.strerror}") from None
        except (ValueError, KeyError, TypeError) as e:
            raise usage_error(f"--load-runs {path}: expected the JSON of --save-runs, got {e}") from None
    return runs


def _print_distribution(name: str, d: pb.LoadDistribution, values: list[int]) -> None:
    print(f"{name}: {d.count} run(s), min {d.min}, median {d.median:g}, max {d.max}   "
          f"({', '.join(str(v) for v in values)})")


def write_threshold(path: str, threshold: int) -> tuple[str, str]:
    """Replaces the value of grab.executor.gripper_load_threshold in the YAML at path, keeping
    every other line (comments included) as it was. Returns (old line, new line)."""
    with open(path) as f:
        lines = f.read().splitlines(keepends=True)
    stack: list[tuple[int, str]] = []  # (indent, key) of the mappings above the current line
    hits = []
    key_re = re.compile(r"^(\s*)([A-Za-z_][\w]*):(.*)$")
    for i, line in enumerate(lines):
        m = key_re.match(line.rstrip("\n"))
        if not m or line.lstrip().startswith("#"):
            continue
        indent, key, rest = len(m.group(1)), m.group(2), m.group(3)
        while stack and stack[-1][0] >= indent:
            stack.pop()
        if key == THRESHOLD_KEY and [k for _, k in stack] == THRESHOLD_PATH:
            hits.append(i)
        if rest.split("#", 1)[0].strip() == "":
            stack.append((indent, key))
    if len(hits) != 1:
        raise ValueError(f"{path}: expected one grab.executor.{THRESHOLD_KEY} line, found "
                         f"{len(hits)}")
    i = hits[0]
    old = lines[i]
    m = re.match(r"^(\s*" + THRESHOLD_KEY + r":\s*)(\S+)(\s*)(#.*)?(\n?)$", old)
    if not m:
        raise ValueError(f"{path}:{i + 1}: expected '{THRESHOLD_KEY}: N  # comment', got {old!r}")
    value = str(threshold)
    pad = m.group(3)
    if m.group(4):  # keep the comment's column where the new value allows it
        pad = " " * max(1, len(m.group(2)) + len(pad) - len(value))
    new = m.group(1) + value + pad + (m.group(4) or "") + m.group(5)
    lines[i] = new
    text = "".join(lines)
    import yaml
    doc = yaml.safe_load(text)
    if doc["grab"]["executor"][THRESHOLD_KEY] != threshold:
        raise ValueError(f"{path}: the edited file does not read back {threshold}")
    with open(path, "w") as f:
        f.write(text)
    return old.rstrip("\n"), new.rstrip("\n")


def _run_tune(arm: ArmPlannerClient, args: argparse.Namespace,
              usage_error: type[Exception]) -> int:
    if args.runs < 1:
        raise usage_error(f"--runs: expected at least 1, got {args.runs}")
    loaded = _load_runs(args.load_runs, usage_error)
    try:
        measured = _measure_all(arm, args)
    except TuneError as e:
        print(f"armctl: grip tune: {e}", file=sys.stderr)
        return 1
    runs = loaded + measured
    if args.save_runs:
        with open(args.save_runs, "w") as f:
            json.dump({"runs": measured}, f)
        _say(args, f"wrote {len(measured)} run(s) to {args.save_runs}")
    if args.plot:
        from armplan.plot import plot_grip_tuning
        plot_grip_tuning(runs, args.plot)
        _say(args, f"wrote {args.plot}")
    air = [r["value"] for r in runs if r["kind"] == "air" and "excluded" not in r]
    obj = [r["value"] for r in runs if r["kind"] == "object" and "excluded" not in r]
    if not air or not obj:
        missing = "air" if not air else "object"
        _say(args, f"no threshold: no counted {missing} runs (measure them, or --load-runs a "
                   "file that has them)")
        for name, values in (("air (peak load)", air), ("object (load at contact)", obj)):
            if values:
                _say(args, f"{name}: {len(values)} run(s), min {min(values)}, max "
                           f"{max(values)}   ({', '.join(str(v) for v in values)})")
        if args.write:
            print(f"armctl: grip tune: --write {args.write}: expected both distributions, got "
                  f"no {missing} runs", file=sys.stderr)
            return 1
        return 0
    s = arm.suggest_grip_threshold(air, obj)
    if args.json:
        from armplan import printers
        print(json.dumps({"suggestion": printers.to_json(s), "runs": runs}))
    else:
        _print_distribution("air (peak load over the closing range)", s.air, air)
        _print_distribution("object (load at contact)", s.object, obj)
    if not s.separated:
        print(f"armctl: grip tune: {s.message}", file=sys.stderr)
        return 1
    if not args.json:
        print(f"suggested threshold {s.load_threshold}: margin {s.air_margin} "
              f"({s.air_margin_fraction:.0%}) above air, {s.object_margin} "
              f"({s.object_margin_fraction:.0%}) below the object")
    if args.write:
        try:
            old, new = write_threshold(args.write, s.load_threshold)
        except OSError as e:
            raise usage_error(f"--write {args.write}: {e.strerror}") from None
        except (ValueError, KeyError, TypeError) as e:
            raise usage_error(f"--write: {e}") from None
        _say(args, f"wrote {args.write}:\n  - {old.strip()}\n  + {new.strip()}\n"
                   f"restart armplan-server with --bus-config {args.write}")
    return 0


def register(command: Callable[..., Any], usage_error: type[Exception]) -> None:
    """Adds `armctl grip` to cli.py's registry."""
    @command("grip", "the gripper alone: open, close, tune the load threshold", _arguments)
    def _grip(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
        if args.grip_action == "tune":
            return _run_tune(arm, args, usage_error)
        return _run_simple(arm, args)

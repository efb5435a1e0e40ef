"""armctl jog: keyboard teleoperation in a raw terminal (docs/MOTION.md "Moving the arm").

Every key press becomes one small checked motion: the gripper centre steps along the arm base
frame's x, y or z (MoveToPoint from where the last step aimed, so steps add up exactly and the
servos' sag does not accumulate), the wrist roll or the jaws step (MoveToJoints). Moves run one
after another on a worker thread while the keyboard stays live: `q` or Ctrl-C calls Stop at
once, which preempts a running move within one control cycle, and exits with the terminal
restored. A refused step (out of reach, a collision) changes nothing and says why.
"""
from __future__ import annotations

import argparse
import math
import os
import queue
import select
import sys
import termios
import threading
import tty
from typing import Any

from armplan._generated import pb
from armplan.client import ArmPlannerClient, ArmplanError

HELP = ("keys: w/s +x/-x  a/d +y/-y  r/f +z/-z  [/] wrist roll -/+  o/c jaws open/close  "
        "q quit (stops the arm)")

# Key -> (kind, axis or joint, sign).
KEYS: dict[str, tuple[str, int, int]] = {
    "w": ("point", 0, +1), "s": ("point", 0, -1),
    "a": ("point", 1, +1), "d": ("point", 1, -1),
    "r": ("point", 2, +1), "f": ("point", 2, -1),
    "]": ("roll", 3, +1), "[": ("roll", 3, -1),
    "o": ("jaw", 0, +1), "c": ("jaw", 0, -1),
}
QUIT = {"q", "Q", "\x03"}  # \x03: Ctrl-C, which raw mode delivers as a byte


class _Status:
    """One line at the bottom of the terminal, rewritten in place."""

    def __init__(self) -> None:
        self._lock = threading.Lock()

    def show(self, text: str) -> None:
        with self._lock:
            sys.stdout.write("\r\x1b[2K" + text)
            sys.stdout.flush()

    def log(self, text: str) -> None:
        with self._lock:
            sys.stdout.write("\r\x1b[2K" + text + "\r\n")
            sys.stdout.flush()


class Jogger:
    def __init__(self, arm: ArmPlannerClient, args: argparse.Namespace, status: _Status) -> None:
        self.arm = arm
        self.args = args
        self.status = status
        self.model = arm.model()
        watch = arm.watch(20.0)
        state = next(iter(watch))
        watch.cancel()
        self.ready(state)
        if len(state.joints_rad) < 5:
            raise ArmplanError("UNAVAILABLE", "no joint feedback from the servos")
        self.joints = list(state.joints_rad[:4])  # where the last step aimed
        self.gripper_rad = state.joints_rad[4]
        fk = arm.fk(self.joints)
        # Seed Fig. 6: each finger centre sits L sin(angle) beyond the pivot offset e.
        self.jaw_m = 2 * (self.model.pivot_offset_m +
                          self.model.finger_length_m * math.sin(self.gripper_rad))
        self.target = [fk.gripper_center.x_m, fk.gripper_center.y_m, fk.gripper_center.z_m]
        self.tilt_max = args.tilt_max
        self.pose = self.target[:]
        self.last = "ready"
        self.work: queue.Queue[str | None] = queue.Queue()
        self.moving = False
        self.steps = 0  # key presses handled, shown in the status line

    def line(self) -> str:
        x, y, z = self.pose
        return (f"gripper ({x:+.3f}, {y:+.3f}, {z:+.3f}) m  roll {self.joints[3]:+.3f} rad  "
                f"jaw {self.jaw_m:.3f} m  [{self.last}]  q quits")

    def ready(self, state: pb.ArmState) -> None:
        """Says at once what the server would refuse every step for (rather than at the first
        key): not homed, or a motion running. No motion of its own: re-commanding the measured
        joints would let the servos sag by their compliance once more."""
        if state.busy:
            raise ArmplanError("FAILED_PRECONDITION", "a motion is running: expected it to end "
                               "(or armctl stop) before jog")
        if not state.homed:
            raise ArmplanError("FAILED_PRECONDITION", "the arm is not homed: expected Home first "
                               "(armctl home, or armctl jog --home)")

    def _run(self, stream: Any) -> pb.MoveEvent | None:
        final = None
        for e in stream:
            if len(e.joints_rad) >= 5:
                self.gripper_rad = e.joints_rad[4]
            self.jaw_m = e.jaw_opening_m
            self.pose = [e.gripper_center.x_m, e.gripper_center.y_m, e.gripper_center.z_m]
            if e.state == pb.MOVE_STATE_ACCEPTED and e.trajectory.points:
                self.joints = list(e.trajectory.points[-1].positions_rad)
            if e.final:
                final = e
            self.status.show(self.line())
        return final

    def step(self, key: str) -> None:
        kind, axis, sign = KEYS[key]
        self.steps += 1
        tag = f"#{self.steps} {key}"
        try:
            if kind == "point":
                target = self.target[:]
                target[axis] += sign * self.args.step
                final = self._run(self.arm.move_to_point(target, max_tilt_rad=self.tilt_max,
                                                         wrist_roll_rad=self.joints[3]))
                if final is not None and final.outcome == pb.MOVE_OUTCOME_SUCCEEDED:
                    self.target = target
            elif kind == "roll":
                goal = self.joints[:]
                goal[3] += sign * self.args.roll_step
                final = self._run(self.arm.move_to_joints(goal))
            else:
                jaw = self.jaw_m + sign * self.args.jaw_step
                jaw = min(max(jaw, self.model.min_jaw_opening_m), self.model.max_jaw_opening_m)
                final = self._run(self.arm.move_to_joints(self.joints, jaw_opening_m=jaw))
            if final is None:
                self.last = f"{tag}: no final event"
            else:
                self.last = f"{tag}: " + pb.MoveOutcome.Name(final.outcome).removeprefix(
                    "MOVE_OUTCOME_")
                if final.outcome != pb.MOVE_OUTCOME_SUCCEEDED:
                    self.status.log(f"{tag}: {final.message}")
        except ArmplanError as e:
            self.last = f"{tag}: refused {e.code}"
            self.status.log(f"{tag} refused: {e.code}: {e.details}")
        self.status.show(self.line())

    def worker(self) -> None:
        while True:
            key = self.work.get()
            if key is None:
                return
            self.moving = True
            self.step(key)
            self.moving = False


def run_jog(arm: ArmPlannerClient, args: argparse.Namespace) -> int:
    if not (args.step > 0 and args.roll_step > 0 and args.jaw_step > 0):
        print("armctl: jog: expected positive --step, --roll-step and --jaw-step", file=sys.stderr)
        return 2
    fd = sys.stdin.fileno()
    if not os.isatty(fd):
        print("armctl: jog: expected a terminal on stdin, got a pipe or file", file=sys.stderr)
        return 2
    if args.home:
        watch = arm.watch(20.0)
        state = next(iter(watch))
        watch.cancel()
        if not state.homed:
            print("homing ...", flush=True)
            arm.home()
    status = _Status()
    jogger = Jogger(arm, args, status)
    saved = termios.tcgetattr(fd)
    worker = threading.Thread(target=jogger.worker, daemon=True)
    code = 0
    try:
        tty.setraw(fd)
        status.log(HELP)
        status.show(jogger.line())
        worker.start()
        while True:
            ready, _, _ = select.select([fd], [], [], 0.2)
            if not ready:
                continue
            key = os.read(fd, 1).decode("latin-1")
            if key in QUIT:
                break
            if key in KEYS:
                jogger.work.put(key)
    except KeyboardInterrupt:
        pass
    finally:
        # Stop first (it preempts a running step), then give the terminal back.
        try:
            arm.stop()
        except ArmplanError as e:
            code = 1
            status.log(f"stop failed: {e.code}: {e.details}")
        jogger.work.put(None)
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
    worker.join(timeout=5.0)
    x, y, z = jogger.pose
    print(f"\nstopped; gripper at ({x:.3f}, {y:.3f}, {z:.3f}) m")
    return code

"""armctl replay: the grab timeline of a flight recording (docs/VIEW.md "Record and replay").

    t = replay.timeline(mcap.read("run.mcap"))
    for e in t["timeline"]:
        print(e["time_s"], e["kind"], e.get("state") or e.get("method"))

The timeline comes from the recorder's own channels: /rpc (each call, placed at its start, with
its status and duration) and /rpc/stream (each GrabEvent a Grab sent: its state, and the outcome
of the final one). Times are seconds after the recording's first message.
"""
from __future__ import annotations

import datetime
import json
from typing import Any

from armplan.mcap import McapFile

RPC_TOPIC = "/rpc"
RPC_STREAM_TOPIC = "/rpc/stream"


def _ns(stamp: dict[str, int]) -> int:
    return int(stamp["sec"]) * 1_000_000_000 + int(stamp["nsec"])


def _entries(f: McapFile) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    for m in f.messages:
        if m.channel.topic not in (RPC_TOPIC, RPC_STREAM_TOPIC):
            continue
        d = json.loads(m.data)
        t_ns = _ns(d["timestamp"])
        if m.channel.topic == RPC_TOPIC:
            out.append({"time_ns": t_ns, "kind": "rpc", "call_id": d["call_id"],
                        "method": d["method"], "status": d["status"],
                        "status_message": d["status_message"], "duration_s": d["duration_s"],
                        "request": d["request"]})
            continue
        if d["method"] != "Grab":
            continue
        e = d["message"]
        out.append({"time_ns": t_ns, "kind": "state", "call_id": d["call_id"],
                    "state": e["state"].removeprefix("GRAB_STATE_"),
                    "condition": e["condition"], "message": e["message"],
                    "grab_time_s": e["time_s"]})
        if e["final"]:
            out.append({"time_ns": t_ns, "kind": "outcome", "call_id": d["call_id"],
                        "outcome": e["outcome"].removeprefix("GRAB_OUTCOME_"),
                        "message": e["message"], "grip_attempts": e["grip_attempts"],
                        "replans": e["replans"]})
    # By time; a call's record (written when it ended) sorts to where it started.
    out.sort(key=lambda e: e["time_ns"])
    return out


def timeline(f: McapFile, path: str = "") -> dict[str, Any]:
    """The recording's summary and timeline as plain data (what `armctl --json replay` prints)."""
    entries = _entries(f)
    times = [m.log_time_ns for m in f.messages] + [e["time_ns"] for e in entries]
    start_ns = min(times) if times else 0
    end_ns = max(times) if times else 0
    for e in entries:
        e["time_s"] = (e.pop("time_ns") - start_ns) / 1e9
    return {"file": path, "complete": f.complete, "truncated_at": f.truncated_at,
            "library": f.library, "messages": len(f.messages), "start_time_ns": start_ns,
            "duration_s": (end_ns - start_ns) / 1e9, "channels": f.topics(),
            "timeline": entries}


def print_timeline(t: dict[str, Any]) -> None:
    state = "complete" if t["complete"] else f"cut short at byte {t['truncated_at']}"
    started = datetime.datetime.fromtimestamp(t["start_time_ns"] / 1e9, datetime.timezone.utc)
    print(f"recording {t['file']} ({state}): {t['messages']} messages over "
          f"{t['duration_s']:.3f} s from {started:%Y-%m-%d %H:%M:%S} UTC")
    print("channels: " + ", ".join(f"{topic} {n}" for topic, n in t["channels"].items()))
    for e in t["timeline"]:
        at = f"{e['time_s']:+9.3f} s"
        if e["kind"] == "rpc":
            message = f": {e['status_message']}" if e["status_message"] else ""
            print(f"{at}  rpc      {e['method']} -> {e['status']} in {e['duration_s']:.3f} s"
                  f"{message}")
        elif e["kind"] == "state":
            print(f"{at}  state    {e['state']:<8} {e['condition']}: {e['message']}")
        else:
            print(f"{at}  outcome  {e['outcome']} ({e['grip_attempts']} grip attempt(s), "
                  f"{e['replans']} re-plan(s))")

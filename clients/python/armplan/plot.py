"""Plots for armctl (matplotlib, no display needed): the seed's Fig. 10 done well."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

if TYPE_CHECKING:
    from armplan._generated import pb


def plot_detection(scan: pb.LaserScan, detection: pb.DetectTargetsResponse, model: pb.ArmModel,
                   path: str) -> None:
    """Scan points in the arm base frame, each object's segment, fitted circles, the chosen
    target highlighted and the arm's reach drawn."""
    mount = model.lidar_mount
    yaw = 2 * math.atan2(mount.orientation.z, mount.orientation.w)
    ox, oy = mount.position.x_m, mount.position.y_m
    def to_arm(r: float, a: float) -> tuple[float, float]:
        x, y = r * math.cos(a), r * math.sin(a)
        return ox + x * math.cos(yaw) - y * math.sin(yaw), oy + x * math.sin(yaw) + y * math.cos(yaw)
    pts = []
    for i, r in enumerate(scan.ranges_m):
        if math.isfinite(r) and scan.range_min_m <= r <= scan.range_max_m:
            pts.append((i, *to_arm(r, scan.angle_min_rad + i * scan.angle_increment_rad)))
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.scatter([p[1] for p in pts], [p[2] for p in pts], s=2, c="0.6", label="scan")
    for k, t in enumerate(detection.targets):
        seg = [p for p in pts if t.first_ray <= p[0] <= t.last_ray]
        chosen = k == detection.chosen_index
        color = "red" if chosen else ("tab:blue" if t.graspable else "tab:orange")
        ax.scatter([p[1] for p in seg], [p[2] for p in seg], s=4, c=color)
        c = t.center_arm
        if t.shape == "circle":
            ax.add_patch(plt.Circle((c.x_m, c.y_m), t.radius_m, fill=False, color=color,
                                    lw=2 if chosen else 1))
        ax.plot(c.x_m, c.y_m, "+", color=color, ms=10 if chosen else 6)
        if chosen or not t.graspable:
            ax.annotate(("chosen: " if chosen else "") + t.verdict, (c.x_m, c.y_m),
                        textcoords="offset points", xytext=(6, 6), fontsize=8, color=color)
    reach = model.max_reach_from_shoulder_m + model.shoulder_offset_m * math.cos(
        model.shoulder_elevation_rad)
    ax.add_patch(plt.Circle((0, 0), reach, fill=False, ls="--", color="green",
                            label=f"reach {reach:.2f} m"))
    ax.plot(0, 0, "k^", label="arm base")
    ax.plot(ox, oy, "ks", ms=5, label="LIDAR")
    ax.set_aspect("equal")
    lim = max([reach * 1.3] + [math.hypot(p[1], p[2]) for p in pts if math.hypot(p[1], p[2]) < 2])
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("x [m] (forward)")
    ax.set_ylabel("y [m] (left)")
    name = {1: "ours (fit)", 2: "seed"}.get(detection.method, "")
    ax.set_title(f"targets in the arm base frame, method {name}")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(True, lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_trajectory(response: pb.MotionPlanResponse, model: pb.ArmModel, path: str) -> None:
    """Joint positions and velocities against time for every segment of a plan, with the
    configured velocity limits, and the joint-space path: when the trajectory optimiser
    replaced the sampled path, both (the sampled one dashed)."""
    segments = [("transfer", response.trajectory), ("approach", response.approach),
                ("lift", response.lift), ("retreat", response.retreat)]
    names = ["base_yaw", "shoulder", "elbow", "wrist_roll"]
    fig, (ax_q, ax_v, ax_p) = plt.subplots(3, 1, figsize=(8, 9),
                                           gridspec_kw={"height_ratios": [1, 1, 1]})
    t0 = 0.0
    for label, traj in segments:
        if not traj.points:
            continue
        t = [t0 + p.time_from_start_s for p in traj.points]
        for j in range(4):
            ax_q.plot(t, [p.positions_rad[j] for p in traj.points], color=f"C{j}",
                      label=names[j] if label == "transfer" else None)
            ax_v.plot(t, [p.velocities_rad_per_s[j] for p in traj.points], color=f"C{j}")
        ax_q.axvline(t0, color="0.8", lw=0.8)
        ax_q.annotate(label, (t0, ax_q.get_ylim()[1]), fontsize=8, va="top")
        t0 = t[-1]
    ax_v.set_xlabel("time [s]")
    for j, jinfo in enumerate(list(model.joints)[:4]):
        ax_v.axhline(jinfo.max_velocity_rad_per_s, color=f"C{j}", ls=":", lw=0.8)
        ax_v.axhline(-jinfo.max_velocity_rad_per_s, color=f"C{j}", ls=":", lw=0.8)
    # The joint-space path: the returned one, and the sampled one the optimiser replaced.
    def along(waypoints):
        pts = [list(w.joints_rad) for w in waypoints]
        s_ = [0.0]
        for a, b in zip(pts, pts[1:]):
            s_.append(s_[-1] + math.dist(a, b))
        return [x / (s_[-1] or 1) for x in s_], pts
    optimised = bool(response.sampled_path)
    for label, waypoints, ls in (("optimised" if optimised else "returned", response.path, "-"),
                                 ("sampled", response.sampled_path, "--")):
        if not waypoints:
            continue
        s_, pts = along(waypoints)
        for j in range(4):
            ax_p.plot(s_, [p[j] for p in pts], color=f"C{j}", ls=ls, marker=".", ms=3,
                      label=f"{label} path" if j == 0 else None)
    ax_p.set_xlabel("fraction of the joint-space path length")
    ax_p.set_ylabel("joint path [rad]")
    ax_p.legend(fontsize=8, loc="best")
    ax_p.grid(True, lw=0.3)
    ax_q.set_ylabel("position [rad]")
    ax_v.set_ylabel("velocity [rad/s]")
    ax_q.legend(fontsize=8, loc="best")
    kind = (f"optimised (sampled path {len(response.sampled_path)} waypoints dashed)"
            if optimised else "sampled")
    ax_q.set_title(f"plan: {response.stats.planner_id}, {len(response.path)} waypoints, "
                   f"planning {response.stats.total_s * 1e3:.2f} ms, {kind}")
    for ax in (ax_q, ax_v):
        ax.grid(True, lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_grip_tuning(runs: list[dict], path: str) -> None:
    """Gripper load toward closed against the finger angle for every tuning run (armctl grip
    tune): closes on air in blue, on the object in red, each run's counted value marked."""
    fig, ax = plt.subplots(figsize=(8, 5))
    labelled = set()
    for r in runs:
        color = "tab:blue" if r["kind"] == "air" else "tab:red"
        label = None if r["kind"] in labelled else (
            "on air (peak marked)" if r["kind"] == "air" else "on the object (contact marked)")
        labelled.add(r["kind"])
        angles = [s[1] for s in r.get("samples", [])]
        loads = [s[2] for s in r.get("samples", [])]
        ls = ":" if "excluded" in r else "-"
        ax.plot(angles, loads, ls, color=color, lw=1, label=label)
        if angles and "excluded" not in r:
            k = loads.index(max(loads)) if r["kind"] == "air" else len(loads) - 1
            ax.plot(angles[k], r["value"], "o", color=color, ms=4)
    ax.invert_xaxis()  # closing runs left to right
    ax.set_xlabel("gripper angle [rad] (closing to the right)")
    ax.set_ylabel("load toward closed [0.1 % of stall]")
    ax.set_title("grip tuning: gripper load against angle")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

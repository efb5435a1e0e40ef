#!/usr/bin/env python3
"""Writes the RPC fuzzers' seed requests (tests/fuzz/corpus/rpc_*/) from the Python stubs.

    # from the repository root, after a build (the stubs are in the build tree)
    PYTHONPATH=clients/python:build/clients/python /usr/bin/python3 tests/fuzz/make_rpc_seeds.py
"""
import math, pathlib
from armplan import ArmPlannerClient
from armplan._generated import pb
C = pathlib.Path("tests/fuzz/corpus")
def put(rpc, name, msg):
    d = C / f"rpc_{rpc}"; d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(msg.SerializeToString())
ik = ArmPlannerClient.ik_request
put("ComputeFk", "neutral", pb.ComputeFkRequest(joints_rad=[0, 0.5, 0.5, 0]))
put("ComputeFk", "jaw", pb.ComputeFkRequest(joints_rad=[0.3, 1.0, -0.5, 0.2], jaw_opening_m=0.03))
put("ComputeIk", "four", ik(0.25, 0.0, 0.05))
put("ComputeIk", "three_width", ik(0.2, 0.1, 0.1, model="three", target_width_m=0.03))
put("ComputeIk", "refine", ik(0.3, 0.0, 0.2, refinement={"exact_height": True, "objective": "least-tilt"}))
put("ComputeIkBatch", "two", pb.ComputeIkBatchRequest(requests=[ik(0.25, 0, 0.05), ik(0.1, 0.2, 0.0)]))
put("ComputeIkPacked", "three", pb.ComputeIkPackedRequest(options=ik(0, 0, 0), targets_m=[0.25, 0, 0.05, 0.2, 0.1, 0, 0.5, 0.5, 0.5]))
put("Calibrate", "csv", pb.CalibrateRequest(samples_csv="frame,base_yaw_ticks,shoulder_ticks,elbow_ticks,gripper_ticks,x_m,y_m,z_m\nbase,512,600,760,610,0.262,0.004,0.118\nbase,380,540,900,700,0.171,-0.120,0.061\nlidar,450,620,700,640,0.352,-0.095,\n"))
scan = pb.LaserScan(angle_min_rad=-1.0, angle_increment_rad=0.02, range_min_m=0.02, range_max_m=30, ranges_m=[1.0 + 0.3 * math.sin(i / 5) for i in range(100)])
put("DetectTargets", "scan", pb.DetectTargetsRequest(scan=scan, method=pb.DETECTION_METHOD_FIT))
put("DetectTargets", "seed", pb.DetectTargetsRequest(scan=scan, method=pb.DETECTION_METHOD_SEED))
post = ArmPlannerClient.scene([{"name": "post", "x_m": 0.25, "y_m": 0.0, "z_min_m": -0.13, "z_max_m": 0.5, "radius_m": 0.03}], boxes=[{"name": "table", "center": (0.2, 0, -0.2), "size_m": (0.5, 0.5, 0.1)}])
r = pb.MotionPlanRequest(start_joints_rad=[0, 0, 1.57, 0], time_budget_s=0.005); r.goal.joints.joints_rad.extend([-1.0, 0.5, 0.8, 0.0]); put("PlanMotion", "joints", r)
r = pb.MotionPlanRequest(start_joints_rad=[0, 0, 1.57, 0]); r.goal.position.x_m = 0.2; r.goal.position.z_m = 0.1; r.scene.CopyFrom(post); put("PlanMotion", "position_scene", r)
r = pb.MotionPlanRequest(start_joints_rad=[0, 0, 1.57, 0], append_approach=True); r.goal.level_grasp.x_m = 0.25; r.scene.CopyFrom(post); r.grasp_cylinder_index = 0; put("PlanMotion", "grasp", r)
put("CheckState", "free", pb.CheckStateRequest(joints_rad=[0, 0.5, 0.5, 0]))
put("CheckState", "scene", pb.CheckStateRequest(joints_rad=[0, 0.5, 0.5, 0], scene=post))
# Moves: what is read and checked before anything moves.
put("MoveToJoints", "goal", pb.MoveToJointsRequest(joints_rad=[0.5, 0.1, 1.3, 0.2], jaw_opening_m=0.05))
put("MoveToJoints", "scene", pb.MoveToJointsRequest(joints_rad=[-0.5, 0.0, 1.57, 0], scene=post))
put("MoveToPoint", "level", pb.MoveToPointRequest(target=pb.Point3(x_m=0.24, y_m=0.05, z_m=0.17)))
put("MoveToPoint", "tilt", pb.MoveToPointRequest(target=pb.Point3(x_m=0.2, y_m=-0.08, z_m=0.2), max_tilt_rad=0.35, wrist_roll_rad=1.0, jaw_opening_m=0.06, scene=post))
t = pb.JointTrajectory(duration_s=0.04)
for i in range(3): t.points.add(time_from_start_s=0.02 * i, positions_rad=[0.01 * i, 0, 1.5707963, 0], velocities_rad_per_s=[0.5 if i == 1 else 0, 0, 0, 0])
put("ExecuteTrajectory", "short", pb.ExecuteTrajectoryRequest(trajectory=t))
put("ExecuteTrajectory", "scene", pb.ExecuteTrajectoryRequest(trajectory=t, jaw_opening_m=0.04, scene=post))

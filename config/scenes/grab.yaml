# Grab scene (docs/GRAB.md): one cylinder thin enough for a level grasp with the reference
# gripper (level grasps fit up to 33.7 mm radius, docs/MOTION.md), a second one farther
# out and a back wall. LIDAR frame [m]; the LIDAR is 0.10 m behind the arm's yaw axis, so the
# target at x = 0.35 is 0.25 m in front of the arm. Pair with
# `armplan-dxl-emulator --gripper-object-ticks 524` (the servo stalls at the target's 30 mm width).
frame: lidar
noise: {sigma_m: 0.005, bias_m: 0.0, seed: 42, max_range_m: 30.0}
cylinders:
  - {x_m: 0.35, y_m: 0.0, radius_m: 0.015}
  - {x_m: 0.45, y_m: -0.25, radius_m: 0.04}
boxes: []
walls:
  - {x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}

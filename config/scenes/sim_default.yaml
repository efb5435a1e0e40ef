# Default scene of `armplan-server --sim` (docs/TWIN.md, docs/GRAB.md): one cylinder thin enough
# for a level grasp (radius <= 33.7 mm, docs/MOTION.md), 20 deg left of straight ahead so the upper
# arm at neutral (which shadows about +-11 deg ahead of the LIDAR) does not hide it, and a back
# wall. LIDAR frame [m]; the LIDAR is 0.10 m behind the arm's yaw axis, so the cylinder stands at
# (0.22, 0.12) m in the arm base frame. `armctl grab --nearest --place 0.22 -0.12 0` moves it to
# the mirror position.
frame: lidar
noise: {sigma_m: 0.005, bias_m: 0.0, seed: 42, max_range_m: 30.0}
cylinders:
  - {x_m: 0.32, y_m: 0.12, radius_m: 0.015}
boxes: []
walls:
  - {x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}

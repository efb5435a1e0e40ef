# A moving target for `armplan-server --sim` (docs/TWIN.md "Scene files"): the cylinder is carried
# at 5 mm/s across the reach, from 0.18 m left of the arm's axis toward its right, until the arm
# first touches it. LIDAR frame [m] (0.10 m behind the arm's yaw axis): it starts at (0.21, 0.18)
# in the arm base frame.
frame: lidar
noise: {sigma_m: 0.005, bias_m: 0.0, seed: 42, max_range_m: 30.0}
cylinders:
  - {x_m: 0.31, y_m: 0.18, radius_m: 0.015, velocity_m_per_s: [0.0, -0.005]}
boxes: []
walls:
  - {x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}

# Default emulator scene (docs/LIDAR.md): two tall cylinders in front of the arm and a back wall.
# Coordinates are in the LIDAR frame (x forward, y left) [m]; the LIDAR sits 0.10 m behind the
# arm's yaw axis (config/crustcrawler_ax18a.yaml lidar_mount), so x = 0.35 is 0.25 m from the arm.
frame: lidar
noise: {sigma_m: 0.01, bias_m: 0.0, seed: 42, max_range_m: 30.0}
cylinders:
  - {x_m: 0.35, y_m: 0.06, radius_m: 0.03}
  - {x_m: 0.42, y_m: -0.12, radius_m: 0.04}
boxes:
  - {x_m: 0.9, y_m: 0.6, size_x_m: 0.3, size_y_m: 0.2, yaw_rad: 0.3}
walls:
  - {x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}

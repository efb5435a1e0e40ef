# The calibration test bed of `armctl calibrate auto` in sim mode (docs/CALIBRATION.md): one tall,
# light tube (0.6 m, 15 mm radius, 60 g: a thin-walled plastic tube; the twin's default 150 g,
# held near its bottom, turns in the jaws when the gripper tilts). Standing far enough out that the
# level grasp takes it low, so that carried around it still crosses the scan plane (0.38 m above
# the ground) with its bottom clear of the ground. LIDAR frame [m]; in the arm base frame it
# stands at (0.24, 0.16) m, 25 deg left of ahead. tests/integration/perturbed_arms.py's
# hand_off_scene moves it between the jaws of the twin's start pose instead.
frame: lidar
noise: {sigma_m: 0.005, bias_m: 0.0, seed: 42, max_range_m: 30.0}
cylinders:
  - {x_m: 0.34, y_m: 0.16, radius_m: 0.015, height_m: 0.6, mass_kg: 0.06}
boxes: []
walls:
  - {x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}

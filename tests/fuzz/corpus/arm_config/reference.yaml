# CrustCrawler 4-DOF arm with seven Dynamixel AX-18A servos on the UGV (the seed paper's arm).
#
# SI units throughout; the unit is in every key. Joint angles are measured from the zero pose:
# upper arm straight up, forearm pointing forward, gripper pointing up (docs/KINEMATICS.md).
# Dimensions are estimates from CrustCrawler's published AX-18A Smart Arm drawings and photos
# (bracket pitch, ~0.37 m reach) and the seed's Fig. 3; run `armctl calibrate` on a real arm and
# load the config it writes.
name: crustcrawler_ax18a

geometry:
  shoulder_offset_m: 0.055        # |A|: turntable centre to shoulder axis ("a few cm above the base")
  shoulder_elevation_rad: 1.3963  # alpha = 80 deg: A leans slightly forward, fixed by the bracket
  upper_arm_m: 0.22               # |B|: shoulder axis to elbow axis (two long brackets + servo body)
  forearm_m: 0.08                 # |C_new|: elbow axis to wrist centre
  # The gripper, once: the kinematics (seed Fig. 6: fingers turn on circles about their pivots)
  # and the solid extents from which the planner's collision boxes, the twin's MJCF geoms and
  # the URDF are all generated (planner/model/arm_model.h GripperBodiesOf, docs/KINEMATICS.md
  # "The gripper's bodies"). Extents: the CrustCrawler AX-18A gripper, whose palm carries the
  # wrist servo and the gripper servo (an AX-18A case is 32 x 50 x 40 mm, Robotis e-manual) in
  # brackets, its horn and the finger gears inside the palm's outline; the paddles are flat
  # plates on geared fingers. The numbers are the twin's (the 40 x 40 mm palm box that ends at
  # the pivot line, 6 x 30 mm paddles) and are estimates until measured on the real gripper.
  gripper:
    palm_reach_m: 0.075           # D0: wrist centre to the finger pivot line (the palm's front face)
    finger_length_m: 0.05         # L: finger pivot to finger-centre (paddle centre)
    pivot_offset_m: 0.012         # e: lateral offset of each pivot from the gripper axis
    finger_width_m: 0.006         # paddle thickness, across the jaws (tool x)
    paddle_depth_m: 0.03          # paddle extent along the pivot axes (tool y)
    finger_tip_beyond_center_m: 0.015  # paddle beyond its centre, along the finger
    palm_half_width_m: 0.02       # palm box: 40 mm across the jaws (tool x) ...
    palm_half_depth_m: 0.02       # ... and 40 mm along the pivot axes (tool y)

servo:
  model: AX-18A
  min_ticks: 0
  max_ticks: 1023
  center_ticks: 512
  range_rad: 5.235987755982989    # 300 deg over 0..1023 (0.293 deg per tick)

joints:
  # max_velocity: AX-18A no-load speed is 97 rpm (10.2 rad/s) at 12 V; 4 rad/s keeps torque in
  # hand under load. Mirrored pairs: the second servo of a pair faces the other way.
  base_yaw:
    min_rad: -2.53
    max_rad: 2.53
    max_velocity_rad_per_s: 4.0
    max_acceleration_rad_per_s2: 8.0
    servos: [{id: 1, direction: 1, zero_offset_ticks: 0}]
  shoulder:
    min_rad: -1.75
    max_rad: 1.75
    max_velocity_rad_per_s: 3.0
    max_acceleration_rad_per_s2: 6.0
    servos: [{id: 2, direction: 1, zero_offset_ticks: 0}, {id: 3, direction: -1, zero_offset_ticks: 0}]
  elbow:
    min_rad: -2.2
    max_rad: 2.2
    max_velocity_rad_per_s: 3.5
    max_acceleration_rad_per_s2: 7.0
    servos: [{id: 4, direction: 1, zero_offset_ticks: 0}, {id: 5, direction: -1, zero_offset_ticks: 0}]
  wrist_roll:
    min_rad: -2.5
    max_rad: 2.5
    max_velocity_rad_per_s: 4.0
    max_acceleration_rad_per_s2: 8.0
    servos: [{id: 6, direction: 1, zero_offset_ticks: 0}]
  gripper:                        # finger angle phi: 0 = fingers parallel, positive opens
    min_rad: -0.2                 # jaw opening 4 mm
    max_rad: 1.2                  # jaw opening 117 mm
    max_velocity_rad_per_s: 3.0
    max_acceleration_rad_per_s2: 6.0
    servos: [{id: 7, direction: 1, zero_offset_ticks: 0}]

# Home pose: forearm down, gripper level and forward, jaws half open.
neutral_rad: {base_yaw: 0.0, shoulder: 0.0, elbow: 1.5707963267948966, wrist_roll: 0.0, gripper: 0.5}

# Pose of the LIDAR scan frame in the arm base frame (seed §3.4: above and behind the arm).
lidar_mount: {x_m: -0.10, y_m: 0.0, z_m: 0.25, yaw_rad: 0.0}

# Collision model (docs/MOTION.md). The upper arm and forearm are capsules about their kinematic
# axis; the palm and the paddles are the boxes of geometry.gripper; padding is added when checking and should be at least half the workspace resolution, so that the real
# arm stays clear between two checked states. Boxes are in the arm base frame.
collision:
  links:
    upper_arm: {radius_m: 0.022, padding_m: 0.005}   # AX-18A body is 32 x 50 mm in brackets
    forearm: {radius_m: 0.022, padding_m: 0.005}
    palm_padding_m: 0.005          # on every face of the palm box (geometry.gripper)
    finger_padding_m: 0.004        # on every face of each paddle box
  ground_z_m: -0.13                # the arm base sits on the vehicle deck, 13 cm above ground
  chassis: {x_min_m: -0.32, x_max_m: 0.06, y_min_m: -0.16, y_max_m: 0.16, z_min_m: -0.12, z_max_m: -0.01, padding_m: 0.005}
  lidar_housing: {x_min_m: -0.135, x_max_m: -0.065, y_min_m: -0.035, y_max_m: 0.035, z_min_m: -0.01, z_max_m: 0.285, padding_m: 0.005}   # mast and Hokuyo head
  workspace_resolution_m: 0.01     # no arm point moves more than 1 cm between checked states

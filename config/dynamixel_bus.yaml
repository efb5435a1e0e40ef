# Dynamixel bus settings for the CrustCrawler's AX-18A servos (drivers/dynamixel/bus_config.h).
# Servo IDs, directions and zero offsets live in crustcrawler_ax18a.yaml; this file is the wire.
baud_bps: 1000000            # AX-18A factory rate (baud register 1)
max_attempts: 3              # tries per transaction before an error
latency_allowance_s: 0.004   # added to each reply timeout (FTDI latency timer at 1 ms)
reopen_interval_s: 0.5       # a port that failed (adapter unplugged) is reopened at most this often
return_delay_code: 0         # written at start: 2 us units, factory 250 = 500 us
status_return_level: 2       # written at start: 0 ping only, 1 + read, 2 all
gripper_alarm_shutdown: 4    # written at start (gripper servo, register 18): 4 = overheating only, so an overload
                             # while the jaws hold an object does not drop it; factory 36 = overheating + overload
grab:                        # the executor's and the grab state machine's numbers (server/grab/grab_config.h);
                             # docs/GRAB.md "Thresholds" says why each is what it is
  executor:
    control_period_s: 0.02               # one SYNC_WRITE + read-back per cycle
    max_tracking_error_rad: 0.25         # abort when a joint lags its last command by more
    settle_tolerance_rad: 0.06           # after the last point; a loaded shoulder sags 0.035
    settle_timeout_s: 1.0
    min_moving_speed_rad_per_s: 0.2      # floor on commanded speeds (a lagging servo catches up)
    settle_speed_rad_per_s: 0.5
    stop_poll_period_s: 0.002            # Stop lands within this
    gripper_load_threshold: 300          # present load (0.1 % units) that counts as holding; seed §3.1: tune on the arm
    gripper_moving_speed_units: 100      # closing speed (0.111 rpm units)
    gripper_close_timeout_s: 4.0
    gripper_closed_tolerance_rad: 0.03   # this near the closed limit: closed on nothing
    gripper_squeeze_rad: 0.1             # held past the contact so the paddles press
  approach_distance_m: 0.05              # pre-grasp this far short of the target
  min_approach_distance_m: 0.02          # ... or shorter, to this, where that far short collides
  jaw_clearance_m: 0.02                  # jaws open to the target's width + this
  replan_threshold_m: 0.01               # the target moved farther: re-plan ...
  replan_chi2: 13.82                     # ... and significantly (99.9 %, 2 dof; docs/GRAB.md)
  max_replans: 5
  max_grip_attempts: 2
  target_association_m: 0.05             # a point target takes the cylinder detected this near
  target_reacquire_m: 0.15               # a track farther from the target is not it
  default_target_radius_m: 0.015         # a point target with nothing detected there
  target_padding_sigmas: 2.0             # before the grip the target is an obstacle: radius + 2 sigma of its centre
  max_target_padding_m: 0.01             # ... padded by no more than this
  target_top_z_m: 0.30                   # detected cylinders are obstacles up to this height
  grasp_tilt_tolerance_rad: 0.2          # beyond the level grasp: the refinement may tilt the gripper this far (measured in the twin, docs/GRAB.md)
  grasp_min_above_ground_m: 0.03         # grasp height window: the gripper centre this far above the ground ...
  grasp_max_below_scan_m: 0.015          # ... and this far below the scan plane
  held_object_height_m: 0.08             # the held cylinder in the planner's model
  held_object_padding_m: 0.002
  placed_min_radius_m: 0.002             # floor of the back-out's thinned copy of the placed cylinder
  placed_obstacle_margin_m: 0.02         # after the release: the placed cylinder, radius + this, on the way to neutral
  placed_top_z_m: 0.5                    # ... up to this height (the object may stand taller than target_top_z_m)
  max_obstacle_padding_m: 0.02           # scan obstacles (docs/GRAB.md "Obstacles"): a cylinder grows by 2 sigma of its centre, up to this
  face_box_min_depth_m: 0.05             # a flat face is a box as deep as the face is long, within these
  face_box_max_depth_m: 0.15
  obstacle_top_z_m: 0.5                  # scan obstacles stand this tall (one plane says nothing of height)
  shadow_move: true                      # look again from out of the arm's own view first when it may hide a nearer target (docs/GRAB.md "The shadow move")
  shadow_grid_m: 0.015                   # the shadow move's hidden places this far apart
  placement:                             # the looks after RELEASE that decide SUCCEEDED (docs/GRAB.md "Checking the placement")
    scans: 5
    place_tolerance_m: 0.02              # place accuracy 15 mm (p95) + ~3 sigma of the looks' median axis; for every bias within range_bias_bound_m
    range_bias_bound_m: 0.0              # off: at 0.01 it judged real placements off target (docs/GRAB.md "Checking the placement")
    radius_fit_bound_m: 0.01             # the radius is fitted at the place point within this of the pick's estimate (docs/GRAB.md "Checking the placement")
    search_radius_m: 0.08                # segments farther from the place point are something else
    upright_extent_margin_m: 0.02        # a segment longer than 2 r + this is a cylinder lying in the plane
    min_upright_fraction: 0.5            # upright in at least half the looks
    settle_timeout_s: 1.5                # the looks wait this long at most for the object to come to rest (docs/GRAB.md "Checking the placement")
    settle_sigmas: 3.0                   # at rest: two groups of looks agree within this many sigma of the looks' own scatter
    settle_min_motion_m: 0.002           # ... and within at least this
    settle_hold_s: 0.25                  # ... at every look for this long (a rocking cylinder agrees for a moment at its turning point)
  unconfigured_ground_z_m: -0.2          # obstacles' bottom when the arm config has no ground
  plan_time_budget_s: 1.0
  velocity_scaling: 1.0                  # of the configured joint limits (docs/GRAB.md "The cycle")
  acceleration_scaling: 1.0
  low_grasp_carry_scaling: 0.25          # carry a grasp below half the scan plane's height gently (docs/GRAB.md)
  approach_velocity_scaling: 0.5         # the approach, lift and retreats at this of velocity_scaling
  lift_height_m: 0.02                    # the held object's bottom off the ground
  lift_retreat_m: 0.02                   # then back radially, clear of what stood beside it
  place_drop_m: 0.0                      # a level place lower than the grasp: set down from this above the grasp's height ...
  place_pitch_tolerance_rad: 0.03        # ... the pitch within this of the grasp's, else nearer on the bearing (docs/GRAB.md)
  place_tip_fraction: 0.6                # ... or this of the angle an object this wide and ...
  place_object_height_m: 0.5             # ... this tall tips past, if more (docs/GRAB.md)
  self_filter_margin_m: 0.02             # scan segments this near an arm link are the arm
  target_fuse_scans: 8                   # the target is chosen from this many scans (fused)
  known_radius_sigma_m: 0.002            # the fused radius's 1-sigma, when the arm hides part of the target
  target_unseen_timeout_s: 1.0           # a target hidden this long is lost
  place_poll_period_s: 0.02              # waiting in PLACE: Place and Stop checked this often

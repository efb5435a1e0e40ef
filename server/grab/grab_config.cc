// Strict reading of the bus config's `grab:` section: the key table, with the accepted ranges.
#include "server/grab/grab_config.h"

namespace armplan::grab {
namespace {

// The ranges refuse what cannot be meant (a negative tolerance, a scaling above 1, a period the
// executor refuses), not what is merely unusual: the tuned values and their reasons are in
// docs/GRAB.md.
void ReadExecutorSection(dynamixel::ConfigSection& s, ExecutorOptions* o) {
  s.Number("control_period_s", 0.001, 0.5, o->control_period_s);
  s.Number("max_tracking_error_rad", 0.01, 3.14, o->max_tracking_error_rad);
  s.Number("settle_tolerance_rad", 0.001, 0.5, o->settle_tolerance_rad);
  s.Number("settle_timeout_s", 0.01, 60.0, o->settle_timeout_s);
  s.Number("min_moving_speed_rad_per_s", 0.0, 10.0, o->min_moving_speed_rad_per_s);
  s.Number("settle_speed_rad_per_s", 0.01, 10.0, o->settle_speed_rad_per_s);
  s.Number("stop_poll_period_s", 0.0, 0.5, o->stop_poll_period_s);
  s.Number("gripper_load_threshold", 1, 1023, o->gripper_load_threshold);
  s.Number("gripper_moving_speed_units", 0, 1023, o->gripper_moving_speed_units);
  s.Number("gripper_close_timeout_s", 0.01, 60.0, o->gripper_close_timeout_s);
  s.Number("gripper_closed_tolerance_rad", 0.001, 0.5, o->gripper_closed_tolerance_rad);
  s.Number("gripper_squeeze_rad", 0.0, 0.5, o->gripper_squeeze_rad);
  s.RejectUnknownKeys();
}

void ReadPlacementSection(dynamixel::ConfigSection& s, PlacementCheckOptions* o) {
  s.Number("scans", 1, 40, o->scans);
  s.Number("place_tolerance_m", 0.001, 0.2, o->place_tolerance_m);
  s.Number("range_bias_bound_m", 0.0, 0.1, o->range_bias_bound_m);
  s.Number("radius_fit_bound_m", 0.0, 0.05, o->radius_fit_bound_m);
  s.Number("search_radius_m", 0.01, 0.5, o->search_radius_m);
  s.Number("upright_extent_margin_m", 0.0, 0.2, o->upright_extent_margin_m);
  s.Number("min_upright_fraction", 0.0, 1.0, o->min_upright_fraction);
  s.Number("settle_timeout_s", 0.0, 10.0, o->settle_timeout_s);
  s.Number("settle_sigmas", 0.0, 10.0, o->settle_sigmas);
  s.Number("settle_min_motion_m", 0.0, 0.05, o->settle_min_motion_m);
  s.Number("settle_hold_s", 0.0, 5.0, o->settle_hold_s);
  s.RejectUnknownKeys();
}

}  // namespace

void ReadGrabSection(dynamixel::ConfigSection& s, GrabOptions* o) {
  dynamixel::ConfigSection executor = s.Map("executor");
  ReadExecutorSection(executor, &o->executor);
  s.Number("approach_distance_m", 0.0, 0.2, o->approach_distance_m);
  s.Number("min_approach_distance_m", 0.0, 0.2, o->min_approach_distance_m);
  s.Number("jaw_clearance_m", 0.0, 0.1, o->jaw_clearance_m);
  s.Number("replan_threshold_m", 0.001, 0.2, o->replan_threshold_m);
  s.Number("replan_chi2", 0.0, 100.0, o->replan_chi2);
  s.Number("max_replans", 0, 100, o->max_replans);
  s.Number("max_grip_attempts", 1, 20, o->max_grip_attempts);
  s.Number("target_association_m", 0.001, 0.5, o->target_association_m);
  s.Number("target_reacquire_m", 0.001, 1.0, o->target_reacquire_m);
  s.Number("default_target_radius_m", 0.001, 0.1, o->default_target_radius_m);
  s.Number("target_padding_sigmas", 0.0, 10.0, o->target_padding_sigmas);
  s.Number("max_target_padding_m", 0.0, 0.1, o->max_target_padding_m);
  s.Number("target_top_z_m", 0.0, 2.0, o->target_top_z_m);
  s.Number("grasp_tilt_tolerance_rad", 0.0, 0.9, o->grasp_tilt_tolerance_rad);
  s.Number("grasp_min_above_ground_m", 0.0, 0.5, o->grasp_min_above_ground_m);
  s.Number("grasp_max_below_scan_m", 0.0, 0.5, o->grasp_max_below_scan_m);
  s.Number("held_object_height_m", 0.0, 1.0, o->held_object_height_m);
  s.Number("held_object_padding_m", 0.0, 0.05, o->held_object_padding_m);
  s.Number("placed_min_radius_m", 0.0, 0.05, o->placed_min_radius_m);
  s.Number("placed_obstacle_margin_m", 0.0, 0.1, o->placed_obstacle_margin_m);
  s.Number("placed_top_z_m", 0.0, 2.0, o->placed_top_z_m);
  s.Number("max_obstacle_padding_m", 0.0, 0.1, o->max_obstacle_padding_m);
  s.Number("face_box_max_depth_m", 0.0, 1.0, o->face_box_max_depth_m);
  // No deeper than the largest (std::clamp's bounds must be ordered).
  s.Number("face_box_min_depth_m", 0.0, o->face_box_max_depth_m, o->face_box_min_depth_m);
  s.Number("obstacle_top_z_m", 0.0, 2.0, o->obstacle_top_z_m);
  s.Bool("shadow_move", o->shadow_move);
  s.Number("shadow_grid_m", 0.001, 0.1, o->shadow_grid_m);
  dynamixel::ConfigSection placement = s.Map("placement");
  ReadPlacementSection(placement, &o->placement);
  s.Number("unconfigured_ground_z_m", -2.0, 0.0, o->unconfigured_ground_z_m);
  s.Number("plan_time_budget_s", 0.01, 60.0, o->plan_time_budget_s);
  s.Number("velocity_scaling", 0.01, 1.0, o->velocity_scaling);
  s.Number("acceleration_scaling", 0.01, 1.0, o->acceleration_scaling);
  s.Number("low_grasp_carry_scaling", 0.01, 1.0, o->low_grasp_carry_scaling);
  s.Number("approach_velocity_scaling", 0.01, 1.0, o->approach_velocity_scaling);
  s.Number("lift_height_m", 0.0, 0.3, o->lift_height_m);
  s.Number("lift_retreat_m", 0.0, 0.3, o->lift_retreat_m);
  s.Number("place_drop_m", 0.0, 0.05, o->place_drop_m);
  s.Number("place_pitch_tolerance_rad", 0.0, 0.5, o->place_pitch_tolerance_rad);
  s.Number("place_tip_fraction", 0.0, 1.0, o->place_tip_fraction);
  s.Number("place_object_height_m", 0.05, 5.0, o->place_object_height_m);
  s.Number("self_filter_margin_m", 0.0, 0.2, o->self_filter_margin_m);
  s.Number("target_fuse_scans", 1, 40, o->target_fuse_scans);
  s.Number("known_radius_sigma_m", 0.0, 0.02, o->known_radius_sigma_m);
  s.Number("target_unseen_timeout_s", 0.0, 60.0, o->target_unseen_timeout_s);
  s.Number("place_poll_period_s", 0.001, 1.0, o->place_poll_period_s);
}

StatusOr<dynamixel::DynamixelConfig> LoadBusAndGrabConfig(const std::string& path,
                                                          GrabOptions* grab) {
  GrabOptions read = *grab;
  StatusOr<dynamixel::DynamixelConfig> c = dynamixel::LoadDynamixelConfig(
      path, [&read](dynamixel::ConfigSection& s) { ReadGrabSection(s, &read); });
  if (c.ok()) *grab = read;  // all or nothing
  return c;
}

StatusOr<dynamixel::DynamixelConfig> ParseBusAndGrabConfig(std::string_view yaml_text,
                                                           std::string_view source_name,
                                                           GrabOptions* grab) {
  GrabOptions read = *grab;
  StatusOr<dynamixel::DynamixelConfig> c = dynamixel::ParseDynamixelConfig(
      yaml_text, source_name, [&read](dynamixel::ConfigSection& s) { ReadGrabSection(s, &read); });
  if (c.ok()) *grab = read;
  return c;
}

}  // namespace armplan::grab

// The bus config's `grab:` section: both shipped files give exactly the built-in GrabOptions
// (so a server with or without --bus-config grabs the same), and bad values name the key.
#include "server/grab/grab_config.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

namespace armplan::grab {
namespace {

// Field by field: a key missing from the table, or a shipped value that drifted from the
// default, shows up as its own failure.
void ExpectSameOptions(const GrabOptions& a, const GrabOptions& b) {
  const ExecutorOptions &x = a.executor, &y = b.executor;
  EXPECT_EQ(x.control_period_s, y.control_period_s);
  EXPECT_EQ(x.max_tracking_error_rad, y.max_tracking_error_rad);
  EXPECT_EQ(x.settle_tolerance_rad, y.settle_tolerance_rad);
  EXPECT_EQ(x.settle_timeout_s, y.settle_timeout_s);
  EXPECT_EQ(x.min_moving_speed_rad_per_s, y.min_moving_speed_rad_per_s);
  EXPECT_EQ(x.settle_speed_rad_per_s, y.settle_speed_rad_per_s);
  EXPECT_EQ(x.stop_poll_period_s, y.stop_poll_period_s);
  EXPECT_EQ(x.gripper_load_threshold, y.gripper_load_threshold);
  EXPECT_EQ(x.gripper_moving_speed_units, y.gripper_moving_speed_units);
  EXPECT_EQ(x.gripper_close_timeout_s, y.gripper_close_timeout_s);
  EXPECT_EQ(x.gripper_closed_tolerance_rad, y.gripper_closed_tolerance_rad);
  EXPECT_EQ(x.gripper_squeeze_rad, y.gripper_squeeze_rad);
  EXPECT_EQ(a.approach_distance_m, b.approach_distance_m);
  EXPECT_EQ(a.min_approach_distance_m, b.min_approach_distance_m);
  EXPECT_EQ(a.jaw_clearance_m, b.jaw_clearance_m);
  EXPECT_EQ(a.replan_threshold_m, b.replan_threshold_m);
  EXPECT_EQ(a.max_replans, b.max_replans);
  EXPECT_EQ(a.max_grip_attempts, b.max_grip_attempts);
  EXPECT_EQ(a.target_association_m, b.target_association_m);
  EXPECT_EQ(a.target_reacquire_m, b.target_reacquire_m);
  EXPECT_EQ(a.default_target_radius_m, b.default_target_radius_m);
  EXPECT_EQ(a.target_top_z_m, b.target_top_z_m);
  EXPECT_EQ(a.held_object_height_m, b.held_object_height_m);
  EXPECT_EQ(a.held_object_padding_m, b.held_object_padding_m);
  EXPECT_EQ(a.placed_min_radius_m, b.placed_min_radius_m);
  EXPECT_EQ(a.placed_obstacle_margin_m, b.placed_obstacle_margin_m);
  EXPECT_EQ(a.placed_top_z_m, b.placed_top_z_m);
  EXPECT_EQ(a.target_padding_sigmas, b.target_padding_sigmas);
  EXPECT_EQ(a.max_target_padding_m, b.max_target_padding_m);
  EXPECT_EQ(a.placement.scans, b.placement.scans);
  EXPECT_EQ(a.placement.place_tolerance_m, b.placement.place_tolerance_m);
  EXPECT_EQ(a.placement.range_bias_bound_m, b.placement.range_bias_bound_m);
  EXPECT_EQ(a.placement.radius_fit_bound_m, b.placement.radius_fit_bound_m);
  EXPECT_EQ(a.placement.search_radius_m, b.placement.search_radius_m);
  EXPECT_EQ(a.placement.upright_extent_margin_m, b.placement.upright_extent_margin_m);
  EXPECT_EQ(a.placement.min_upright_fraction, b.placement.min_upright_fraction);
  EXPECT_EQ(a.placement.settle_timeout_s, b.placement.settle_timeout_s);
  EXPECT_EQ(a.placement.settle_sigmas, b.placement.settle_sigmas);
  EXPECT_EQ(a.placement.settle_min_motion_m, b.placement.settle_min_motion_m);
  EXPECT_EQ(a.placement.settle_hold_s, b.placement.settle_hold_s);
  EXPECT_EQ(a.unconfigured_ground_z_m, b.unconfigured_ground_z_m);
  EXPECT_EQ(a.plan_time_budget_s, b.plan_time_budget_s);
  EXPECT_EQ(a.velocity_scaling, b.velocity_scaling);
  EXPECT_EQ(a.acceleration_scaling, b.acceleration_scaling);
  EXPECT_EQ(a.lift_height_m, b.lift_height_m);
  EXPECT_EQ(a.low_grasp_carry_scaling, b.low_grasp_carry_scaling);
  EXPECT_EQ(a.place_drop_m, b.place_drop_m);
  EXPECT_EQ(a.place_pitch_tolerance_rad, b.place_pitch_tolerance_rad);
  EXPECT_EQ(a.place_tip_fraction, b.place_tip_fraction);
  EXPECT_EQ(a.place_object_height_m, b.place_object_height_m);
  EXPECT_EQ(a.approach_velocity_scaling, b.approach_velocity_scaling);
  EXPECT_EQ(a.lift_retreat_m, b.lift_retreat_m);
  EXPECT_EQ(a.self_filter_margin_m, b.self_filter_margin_m);
  EXPECT_EQ(a.target_unseen_timeout_s, b.target_unseen_timeout_s);
  EXPECT_EQ(a.place_poll_period_s, b.place_poll_period_s);
  EXPECT_EQ(a.replan_chi2, b.replan_chi2);
  EXPECT_EQ(a.grasp_tilt_tolerance_rad, b.grasp_tilt_tolerance_rad);
  EXPECT_EQ(a.grasp_min_above_ground_m, b.grasp_min_above_ground_m);
  EXPECT_EQ(a.grasp_max_below_scan_m, b.grasp_max_below_scan_m);
  EXPECT_EQ(a.max_obstacle_padding_m, b.max_obstacle_padding_m);
  EXPECT_EQ(a.face_box_max_depth_m, b.face_box_max_depth_m);
  EXPECT_EQ(a.face_box_min_depth_m, b.face_box_min_depth_m);
  EXPECT_EQ(a.obstacle_top_z_m, b.obstacle_top_z_m);
  EXPECT_EQ(a.shadow_move, b.shadow_move);
  EXPECT_EQ(a.shadow_grid_m, b.shadow_grid_m);
  EXPECT_EQ(a.known_radius_sigma_m, b.known_radius_sigma_m);
  EXPECT_EQ(a.target_fuse_scans, b.target_fuse_scans);
}

// Every option moved off its default, so a key that is read into the wrong field shows.
GrabOptions Poisoned() {
  GrabOptions o;
  ExecutorOptions& x = o.executor;
  for (double* d : {&x.control_period_s,
                    &x.max_tracking_error_rad,
                    &x.settle_tolerance_rad,
                    &x.settle_timeout_s,
                    &x.min_moving_speed_rad_per_s,
                    &x.settle_speed_rad_per_s,
                    &x.stop_poll_period_s,
                    &x.gripper_close_timeout_s,
                    &x.gripper_closed_tolerance_rad,
                    &x.gripper_squeeze_rad,
                    &o.approach_distance_m,
                    &o.min_approach_distance_m,
                    &o.jaw_clearance_m,
                    &o.replan_threshold_m,
                    &o.target_association_m,
                    &o.target_reacquire_m,
                    &o.default_target_radius_m,
                    &o.target_top_z_m,
                    &o.held_object_height_m,
                    &o.held_object_padding_m,
                    &o.placed_min_radius_m,
                    &o.placed_obstacle_margin_m,
                    &o.placed_top_z_m,
                    &o.target_padding_sigmas,
                    &o.max_target_padding_m,
                    &o.placement.place_tolerance_m,
                    &o.placement.range_bias_bound_m,
                    &o.placement.radius_fit_bound_m,
                    &o.placement.search_radius_m,
                    &o.placement.upright_extent_margin_m,
                    &o.placement.min_upright_fraction,
                    &o.placement.settle_timeout_s,
                    &o.placement.settle_sigmas,
                    &o.placement.settle_min_motion_m,
                    &o.placement.settle_hold_s,
                    &o.unconfigured_ground_z_m,
                    &o.plan_time_budget_s,
                    &o.velocity_scaling,
                    &o.acceleration_scaling,
                    &o.lift_height_m,
                    &o.low_grasp_carry_scaling,
                    &o.place_drop_m,
                    &o.place_pitch_tolerance_rad,
                    &o.place_tip_fraction,
                    &o.place_object_height_m,
                    &o.approach_velocity_scaling,
                    &o.lift_retreat_m,
                    &o.self_filter_margin_m,
                    &o.target_unseen_timeout_s,
                    &o.place_poll_period_s,
                    &o.replan_chi2,
                    &o.grasp_tilt_tolerance_rad,
                    &o.grasp_min_above_ground_m,
                    &o.grasp_max_below_scan_m,
                    &o.max_obstacle_padding_m,
                    &o.face_box_max_depth_m,
                    &o.face_box_min_depth_m,
                    &o.obstacle_top_z_m,
                    &o.shadow_grid_m,
                    &o.known_radius_sigma_m}) {
    *d = -99;
  }
  o.shadow_move = !o.shadow_move;
  for (int* i : {&x.gripper_load_threshold, &x.gripper_moving_speed_units, &o.max_replans,
                 &o.max_grip_attempts, &o.placement.scans, &o.target_fuse_scans}) {
    *i = -99;
  }
  return o;
}

class ShippedFile : public ::testing::TestWithParam<const char*> {};

TEST_P(ShippedFile, GivesTheBuiltInOptions) {
  GrabOptions read = Poisoned();
  StatusOr<dynamixel::DynamixelConfig> c =
      LoadBusAndGrabConfig(std::string(ARMPLAN_SOURCE_DIR "/config/") + GetParam(), &read);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ExpectSameOptions(read, GrabOptions{});
}

INSTANTIATE_TEST_SUITE_P(Config, ShippedFile,
                         ::testing::Values("dynamixel_bus.yaml", "dynamixel_bus_sim.yaml"));

std::string Shipped() {
  std::ifstream in(ARMPLAN_SOURCE_DIR "/config/dynamixel_bus.yaml");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string Refusal(const std::string& text, GrabOptions* options) {
  return ParseBusAndGrabConfig(text, "bus.yaml", options).status().message();
}

TEST(GrabConfig, BadValuesNameTheKeyAndChangeNothing) {
  GrabOptions o;
  o.lift_height_m = 0.07;
  EXPECT_EQ(
      Refusal(Replace(Shipped(), "settle_tolerance_rad: 0.06", "settle_tolerance_rad: 2"), &o),
      "bus.yaml: grab.executor.settle_tolerance_rad: expected a value in [0.001, 0.5], got 2");
  EXPECT_EQ(Refusal(Replace(Shipped(), "velocity_scaling: 1.0 ", "velocity_scaling: 1.5 "), &o),
            "bus.yaml: grab.velocity_scaling: expected a value in [0.01, 1], got 1.5");
  EXPECT_EQ(
      Refusal(Replace(Shipped(), "face_box_min_depth_m: 0.05", "face_box_min_depth_m: 0.2"), &o),
      "bus.yaml: grab.face_box_min_depth_m: expected a value in [0, 0.15], got 0.2");
  EXPECT_EQ(Refusal(Replace(Shipped(), "max_grip_attempts: 2", "max_grip_attempts: 0"), &o),
            "bus.yaml: grab.max_grip_attempts: expected a value in [1, 20], got 0");
  EXPECT_EQ(Refusal(Replace(Shipped(), "lift_height_m: 0.02", "lift_height_m: high"), &o),
            "bus.yaml: grab.lift_height_m: expected a number, got 'high'");
  EXPECT_EQ(
      Refusal(Replace(Shipped(), "  max_replans: 5", "  max_replans: 5\n  max_replan: 5"), &o),
      "bus.yaml: grab.max_replan: unknown key");
  EXPECT_EQ(Refusal(Replace(Shipped(), "  target_top_z_m: 0.30", "  top_z_m: 0.30"), &o),
            "bus.yaml: grab.target_top_z_m: missing key");
  EXPECT_EQ(Refusal(Replace(Shipped(), "shadow_move: true", "shadow_move: maybe"), &o),
            "bus.yaml: grab.shadow_move: expected true or false, got 'maybe'");
  EXPECT_EQ(o.lift_height_m, 0.07);  // a refused file leaves the options as they were
}

}  // namespace
}  // namespace armplan::grab

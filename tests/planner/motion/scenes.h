// Planning problems generated in code with a fixed seed, shared by the tests and
// tests/perf/plan_bench.cc. Families: empty, one_target, cluttered (10-20 cylinders),
// narrow_passage (a slot just wider than the forearm in a wall), place_front (holding an
// object, a cylinder standing in front of the place position). Goals are level pre-grasp poses
// of random targets.
#pragma once

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "planner/motion/motion_planner.h"

namespace armplan::testing {

struct PlanProblem {
  std::string family;
  motion::PlanRequest request;
};

inline const std::vector<std::string>& PlanFamilies() {
  static const std::vector<std::string> f = {"empty", "one_target", "cluttered", "narrow_passage",
                                             "place_front"};
  return f;
}

//! A random target (axis x, y; grasp height z from four-vector IK) in front of the vehicle.
struct Target {
  double x, y, grasp_z, radius;
};

class ProblemGenerator {
 public:
  //! The planner's CheckState keeps generated start states collision-free.
  ProblemGenerator(motion::MotionPlanner* planner, std::uint64_t seed)
      : planner_(planner), model_(planner->model()), kin_(model_), rng_(seed) {}

  PlanProblem Make(const std::string& family) {
    for (;;) {
      PlanProblem p = MakeOnce(family);
      const motion::PlanRequest& r = p.request;
      if (planner_->CheckState(r.start_rad, r.jaw_opening_m, r.scene).valid) return p;
    }
  }

  double U(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }

 private:
  PlanProblem MakeOnce(const std::string& family) {
    PlanProblem p;
    p.family = family;
    motion::PlanRequest& r = p.request;
    r.jaw_opening_m = 0.07;
    // Half start at home (random yaw), half where a previous grasp left the arm: extended, level.
    r.start_rad = {U(-1.5, 1.5), 0.0, std::numbers::pi / 2, 0.0};
    if (U(0, 1) < 0.5) {
      const Target before = RandomTarget(0.15, 0.33);
      kinematics::IkResult ik = kin_.SolveFourVector(
          {before.x, before.y},
          {.jaw_opening_m = 0.07, .wrist_roll_rad = std::numbers::pi / 2, .allow_back = false});
      if (ik.ok()) r.start_rad = ik.solutions()[0].joints_rad;
    }
    r.goal.kind = motion::PlanGoal::Kind::kLevelGrasp;
    r.goal.approach_distance_m = 0.06;
    r.seed = static_cast<std::uint32_t>(rng_());
    const Target t = RandomTarget(family == "place_front" ? 0.2 : 0.19, 0.32);
    r.goal.grasp_xy_m = {t.x, t.y};
    const double ground = model_.collision.ground_z_m;
    if (family == "empty") return p;
    if (family == "place_front") {
      // Holding the object: place it at the target point; another cylinder stands in front.
      r.scene.attached = collision::AttachedCylinder{t.radius, 0.1, 0.002};
      r.goal.approach_distance_m = 0.0;
      const double yaw = std::atan2(t.y, t.x), rr = std::hypot(t.x, t.y) - U(0.1, 0.14);
      const double side = U(0.07, 0.1) * (U(0, 1) < 0.5 ? -1 : 1);
      r.scene.cylinders.push_back({"front", rr * std::cos(yaw) - side * std::sin(yaw),
                                   rr * std::sin(yaw) + side * std::cos(yaw), ground,
                                   t.grasp_z + U(0.0, 0.08), U(0.015, 0.025), 0.002});
      return p;
    }
    r.scene.cylinders.push_back(
        {"target", t.x, t.y, ground, t.grasp_z + U(0.02, 0.05), t.radius, 0.002});
    r.grasp_cylinder_index = 0;
    if (family == "cluttered") {
      const int n = 10 + static_cast<int>(rng_() % 11);
      for (int i = 0; i < n; ++i) {
        for (int attempt = 0; attempt < 20; ++attempt) {
          const double rr = U(0.12, 0.42), a = U(-std::numbers::pi, std::numbers::pi);
          const double x = rr * std::cos(a), y = rr * std::sin(a);
          if (std::hypot(x - t.x, y - t.y) < 0.1) continue;
          if (x < 0.08 && std::abs(y) < 0.18) continue;  // on the deck
          std::string name = "c";
          name += std::to_string(i);
          r.scene.cylinders.push_back({name, x, y, ground, U(-0.05, 0.25), U(0.012, 0.03), 0.002});
          break;
        }
      }
    } else if (family == "narrow_passage") {
      // A wall across the radial line to the target with a slot for the forearm and palm.
      const double yaw = std::atan2(t.y, t.x), rr = std::hypot(t.x, t.y) - 0.1;
      const double gap =
          2 * (model_.collision.forearm.radius_m + model_.collision.forearm.padding_m) + 0.02;
      for (double side : {-1.0, 1.0}) {
        const double off = side * (0.5 * gap + 0.08);
        r.scene.boxes.push_back({side < 0 ? "wall_right" : "wall_left",
                                 {rr * std::cos(yaw) - off * std::sin(yaw),
                                  rr * std::sin(yaw) + off * std::cos(yaw), 0.5 * (ground + 0.14)},
                                 {0.02, 0.16, 0.14 - ground},
                                 yaw,
                                 0.002});
      }
    }
    return p;
  }

  Target RandomTarget(double r_min, double r_max) {
    for (;;) {
      const double yaw = U(-1.2, 1.2), r = U(r_min, r_max);
      const Eigen::Vector2d xy(r * std::cos(yaw), r * std::sin(yaw));
      kinematics::IkResult ik =
          kin_.SolveFourVector(xy, {.jaw_opening_m = 0.07, .allow_back = false});
      if (!ik.ok()) continue;
      // Radius: thin targets, as the families were drawn when the palm's capsule stopped level
      // grasps at 16 mm (MotionPlannerTest.LevelGraspFitsEveryCylinderTheJawsSpan covers wider).
      return {xy.x(), xy.y(), ik.solutions()[0].gripper_center_m.z(), U(0.01, 0.016)};
    }
  }

  motion::MotionPlanner* planner_;
  ArmModel model_;
  kinematics::ArmKinematics kin_;
  std::mt19937_64 rng_;
};

}  // namespace armplan::testing
